// The paper's corridor (docs/contract.md §6) end to end in process: the entry counts, long-run
// stability and Table II errors that docs/reproduction.md reports.
#include <gtest/gtest.h>

#include <cmath>

#include "bench/experiment.h"

namespace a3p {
namespace {

const sim::Domain& Corridor() {
  static const sim::Domain d = *sim::LoadDomain(sim::BundledDomainPath("corridor"));
  return d;
}

std::string PolicyString(const core::TaskModel& m, const core::Policy& p) {
  std::string s;
  // In task order: START, then the NAV state it leads to, then TASK.
  int state = m.start;
  while (state >= 0 && p[static_cast<std::size_t>(state)] >= 0) {
    const auto& a = m.states[static_cast<std::size_t>(state)]
                        .approaches[static_cast<std::size_t>(p[static_cast<std::size_t>(state)])];
    s += (s.empty() ? "" : " -> ") + a.name;
    state = a.next.front().first;
  }
  return s;
}

TEST(CorridorTest, RiskNeutralPolicyTucksAndRiskAversePolicyKeepsArms) {
  const core::TaskModel m = bench::TrueModel(Corridor());
  EXPECT_EQ(PolicyString(m, core::BestPolicy(m, m.start, 1.0).policy), "tuck -> auto -> auto");
  EXPECT_EQ(PolicyString(m, core::BestPolicy(m, m.start, 0.0).policy), "keep -> auto -> auto");
}

TEST(CorridorTest, SwitchPointNearPoint215MatchesBruteForce) {
  const core::TaskModel m = bench::TrueModel(Corridor());
  const core::RiskCurve curve = core::ComputeRiskCurve(m, 21);
  ASSERT_EQ(curve.switch_points.size(), 1u);
  // Brute force over every deterministic policy on a 1e-4 grid of r: the first r at which the
  // cvar-optimal policy is no longer the r = 0 one.
  const core::Policy averse = core::BestPolicy(m, m.start, 0.0).policy;
  std::vector<core::Policy> all;
  core::Policy p(m.states.size(), 0);
  std::function<void(std::size_t)> each = [&](std::size_t s) {
    if (s == p.size()) {
      all.push_back(p);
      return;
    }
    for (std::size_t a = 0; a < m.states[s].approaches.size(); ++a) {
      p[s] = static_cast<int>(a);
      each(s + 1);
    }
  };
  each(0);
  double crossing = -1;
  for (double r = 1e-4; r <= 1.0 && crossing < 0; r += 1e-4) {
    double best = INFINITY;
    const core::Policy* arg = nullptr;
    for (const core::Policy& q : all) {
      const double c = core::Figures(core::RemainingTime(m, q, m.start).mixture, r).cvar;
      if (c < best) {
        best = c;
        arg = &q;
      }
    }
    if (core::RemainingTime(m, *arg, m.start).mixture !=
        core::RemainingTime(m, averse, m.start).mixture) {
      crossing = r;
    }
  }
  EXPECT_NEAR(curve.switch_points[0].risk, crossing, 1e-3);
  EXPECT_NEAR(curve.switch_points[0].risk, 0.215, 0.01);
}

TEST(CorridorTest, LearnedTableGivesTheSamePoliciesAsTheTruth) {
  bench::ExperimentOptions o;
  o.episodes = 20000;
  const auto r = bench::RunExperiment(Corridor(), o);
  const core::TaskModel m = *core::ModelFromTable(*r.table);
  EXPECT_EQ(m.states[static_cast<std::size_t>(m.start)].name, "START");
  EXPECT_EQ(PolicyString(m, core::BestPolicy(m, m.start, 1.0).policy), "tuck -> auto -> auto");
  EXPECT_EQ(PolicyString(m, core::BestPolicy(m, m.start, 0.0).policy), "keep -> auto -> auto");
  const core::RiskCurve curve = core::ComputeRiskCurve(m, 21);
  ASSERT_EQ(curve.switch_points.size(), 1u);
  EXPECT_NEAR(curve.switch_points[0].risk, 0.215, 0.02);
}

// The paper's corridor (docs/reproduction.md): 10 of 10 seeds reach exactly 17 entries by 100,000
// episodes and stay at 17 through 1,000,000; every Table II row below the paper's; within 1.5x of
// the oracle, averaged over seeds.
TEST(CorridorTest, RobustReachesSeventeenEntriesAndStaysThereForAMillionEpisodes) {
  const struct {
    const char* state;
    const char* approach;
    double prob, mean, sd;
  } paper[] = {
      {"NAV_PACKED", "auto", 0.00015, 0.94, 0.10}, {"NAV_PACKED", "shared", 0.00043, 3.85, 0.69},
      {"NAV_PACKED", "tele", 0.00027, 9.73, 2.20}, {"NAV_UNPACKED", "auto", 0.0, 0.01, 0.00},
      {"NAV_UNPACKED", "shared", 0.0, 0.06, 0.07}, {"NAV_UNPACKED", "tele", 0.00039, 7.87, 1.79}};
  std::vector<sim::PairError> learned_sum, oracle_sum;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    bench::ExperimentOptions o;
    o.seed = seed;
    o.episodes = 1000000;
    const auto r = bench::RunExperiment(Corridor(), o);
    ASSERT_TRUE(r.episodes_to_converge.has_value()) << "seed " << seed;
    EXPECT_LE(*r.episodes_to_converge, 100000) << "seed " << seed;
    for (const auto& [episode, entries] : r.entries) {
      if (episode >= 100000) {
        ASSERT_EQ(entries, 17) << "seed " << seed << " at " << episode;
      }
    }
    if (learned_sum.empty()) {
      learned_sum = r.learned;
      oracle_sum = r.oracle;
    } else {
      for (std::size_t i = 0; i < r.learned.size(); ++i) {
        learned_sum[i].mse_prob += r.learned[i].mse_prob;
        learned_sum[i].mse_mean += r.learned[i].mse_mean;
        learned_sum[i].mse_sd += r.learned[i].mse_sd;
        oracle_sum[i].mse_prob += r.oracle[i].mse_prob;
        oracle_sum[i].mse_mean += r.oracle[i].mse_mean;
        oracle_sum[i].mse_sd += r.oracle[i].mse_sd;
      }
    }
  }
  int rows = 0;
  for (std::size_t i = 0; i < learned_sum.size(); ++i) {
    const auto& l = learned_sum[i];
    const auto& o = oracle_sum[i];
    // The ratio of averages equals the ratio of sums; the 1e-12 absorbs rows where both are 0.
    EXPECT_LE(l.mse_prob, 1.5 * o.mse_prob + 1e-12) << l.state << "/" << l.approach;
    EXPECT_LE(l.mse_mean, 1.5 * o.mse_mean + 1e-12) << l.state << "/" << l.approach;
    EXPECT_LE(l.mse_sd, 1.5 * o.mse_sd + 1e-12) << l.state << "/" << l.approach;
    for (const auto& p : paper) {
      if (l.state != p.state || l.approach != p.approach) continue;
      ++rows;
      // Below the paper's figure; where the paper prints zero (0.00 % or 0.00), ours must print
      // zero at the paper's precision too.
      const double lp = l.mse_prob / 10, lm = l.mse_mean / 10, ls = l.mse_sd / 10;
      if (p.prob > 0) {
        EXPECT_LT(lp, p.prob) << l.state << "/" << l.approach;
      }
      if (p.prob == 0) {
        EXPECT_LT(lp, 0.5e-4) << l.state << "/" << l.approach;
      }
      EXPECT_LT(lm, p.mean) << l.state << "/" << l.approach;
      if (p.sd > 0) {
        EXPECT_LT(ls, p.sd) << l.state << "/" << l.approach;
      }
      if (p.sd == 0) {
        EXPECT_LT(ls, 0.005) << l.state << "/" << l.approach;
      }
    }
  }
  EXPECT_EQ(rows, 6);
}

}  // namespace
}  // namespace a3p
