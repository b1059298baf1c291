// The intervals of core/uncertainty.h: the cases a thin tail breaks (few samples, r down to the
// clamp, one duration), their structure (ordered, monotone in r, never below 0, every figure
// inside), and coverage where the truth is a closed form.
#include "core/uncertainty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <boost/math/distributions/normal.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "a3p/random.h"
#include "a3p/testing/statistics.h"
#include "core/policy.h"
#include "core/table.h"

namespace a3p::core {
namespace {

TaskModel OneStep(const std::vector<double>& xs, Profile profile = Profile::kRobust) {
  Table t(profile);
  for (double x : xs) t.Apply({"S", "a", x, std::nullopt, true});
  return ModelFromTable(t).value();
}

std::vector<double> Gaussian(int n, std::uint64_t seed, double mean = 30, double sd = 2) {
  Rng rng(seed);
  std::vector<double> xs;
  for (int i = 0; i < n; ++i) xs.push_back(rng.Normal(mean, sd));
  return xs;
}

// One of the shapes real logs have, drawn n times.
std::vector<double> Durations(Rng& rng, int n) {
  const int shape = static_cast<int>(rng.Uniform() * 4);
  const double mean = rng.Uniform(5, 300), sd = mean * rng.Uniform(0.01, 0.3);
  std::vector<double> xs;
  for (int i = 0; i < n; ++i) {
    double x = rng.Normal(mean, sd);
    if (shape == 1 && rng.Uniform() < 0.05) x = rng.Normal(mean * 4, sd * 2);  // failures
    if (shape == 2) x = mean * std::exp(0.4 * rng.Normal());                   // skewed
    if (shape == 3) x = std::round(x);                                         // rounded
    xs.push_back(std::max(x, 0.01));
  }
  return xs;
}

// A random task: a chain of 1-4 states, 1-2 approaches each, sometimes a retry loop; n from 2
// to 2000 per pair.
TaskModel RandomTask(Rng& rng) {
  Table t(rng.Uniform() < 0.2 ? Profile::kPaper : Profile::kRobust);
  const int states = 1 + static_cast<int>(rng.Uniform() * 4);
  for (int s = 0; s < states; ++s) {
    const std::string name = "S" + std::to_string(s);
    const std::string next = s + 1 < states ? "S" + std::to_string(s + 1) : "";
    const int approaches = 1 + static_cast<int>(rng.Uniform() * 2);
    for (int a = 0; a < approaches; ++a) {
      const int n = 2 + static_cast<int>(std::pow(rng.Uniform(), 2) * 2000);
      const bool loops = s > 0 && rng.Uniform() < 0.2;
      for (double x : Durations(rng, n)) {
        std::optional<std::string> to;
        if (!next.empty()) to = next;
        if (loops && rng.Uniform() < 0.1) to = "S" + std::to_string(s - 1);
        t.Apply({name, "a" + std::to_string(a), x, to, !to.has_value()});
      }
    }
  }
  return ModelFromTable(t, "S0").value();
}

// Descending, on and between the grid the CVaR envelope is built on.
constexpr double kRisks[] = {1.0,   0.7,   0.5,  0.3,   0.2,    0.13,  0.1,   0.07,
                             0.05,  0.035, 0.02, 0.015, 0.01,   0.007, 0.005, 0.003,
                             0.002, 0.001, 7e-4, 3e-4,  1.5e-4, 1e-4};

TEST(UncertaintyTest, EveryIntervalHoldsItsFigureIsOrderedAndMonotoneInR) {
  Rng rng(2024);
  int tables = 0, thin = 0;
  for (int k = 0; k < 300; ++k) {
    const TaskModel m = RandomTask(rng);
    Policy policy(m.states.size(), -1);
    for (std::size_t s = 0; s < m.states.size(); ++s) {
      if (!m.states[s].approaches.empty()) {
        policy[s] =
            static_cast<int>(rng.Uniform() * static_cast<double>(m.states[s].approaches.size()));
      }
    }
    const Distribution d = RemainingTime(m, policy, m.start);
    if (d.mixture.empty()) continue;
    ++tables;
    FigureIntervals previous;
    for (std::size_t j = 0; j < std::size(kRisks); ++j) {
      const double r = kRisks[j];
      const RiskFigures f = Figures(d.mixture, r);
      const FigureIntervals i = Intervals(m, policy, m.start, d, f, r);
      SCOPED_TRACE("table " + std::to_string(k) + " r " + std::to_string(r));
      ASSERT_TRUE(i.unknown.empty());
      thin += r * i.effective_n < kTailSamples;
      for (const auto& [iv, x] : {std::pair{i.expected_time, f.expected_time},
                                  std::pair{i.var, f.var}, std::pair{i.cvar, f.cvar}}) {
        EXPECT_LE(iv.lo, x);
        EXPECT_GE(iv.hi, x);
        EXPECT_GE(iv.lo, 0.0);
        EXPECT_LT(iv.lo, iv.hi) << "no width 0";
      }
      EXPECT_GE(i.cvar.lo, i.expected_time.lo);
      EXPECT_GE(i.cvar.lo, i.var.lo);
      if (j > 0) {  // a smaller r: nothing may come down
        const double eps = 1e-9 * (1 + f.cvar);
        EXPECT_GE(i.var.lo, previous.var.lo - eps);
        EXPECT_GE(i.var.hi, previous.var.hi - eps);
        EXPECT_GE(i.cvar.lo, previous.cvar.lo - eps);
        EXPECT_GE(i.cvar.hi, previous.cvar.hi - eps);
      }
      previous = i;
    }
  }
  EXPECT_GT(tables, 250);
  EXPECT_GT(thin, 500) << "the thin tails were tried";
}

TEST(UncertaintyTest, OneDurationGivesNoTimeIntervalAndSaysWhy) {
  const TaskModel m = OneStep({61.2});
  const PolicyResult p = BestPolicy(m, m.start, 0.1);
  EXPECT_FALSE(p.intervals.expected_time.known());
  EXPECT_FALSE(p.intervals.cvar.known());
  EXPECT_EQ(p.intervals.unknown, "S: 1 duration, no spread seen yet");
  EXPECT_TRUE(p.intervals.extrapolated);
}

TEST(UncertaintyTest, AFewDurationsGiveWideIntervalsThatStayAboveZero) {
  const TaskModel m = OneStep({10, 14, 30});
  const PolicyResult p = BestPolicy(m, m.start, 0.0);
  EXPECT_EQ(p.intervals.expected_time.lo, 0.0);  // not -3.47
  EXPECT_GT(p.intervals.cvar.hi - p.intervals.cvar.lo, 30.0);
  // Equal durations are not certainty: the learner's prior spread (2 % of the mean) stands in.
  const TaskModel same = OneStep({40, 40, 40, 40, 40});
  const FigureIntervals i = BestPolicy(same, same.start, 0.01).intervals;
  EXPECT_GT(i.expected_time.hi - i.expected_time.lo, 0.5);
  EXPECT_GT(i.cvar.hi, 41.0);
}

TEST(UncertaintyTest, ExtrapolatedBeyondTheLongestSeenOrBelowOneTailSample) {
  const std::vector<double> xs = Gaussian(200, 3);
  const TaskModel m = OneStep(xs);
  const double longest = *std::max_element(xs.begin(), xs.end());
  const FigureIntervals at_01 = BestPolicy(m, m.start, 0.1).intervals;
  EXPECT_FALSE(at_01.extrapolated);
  EXPECT_DOUBLE_EQ(at_01.largest_observed, longest);
  const FigureIntervals at_0 = BestPolicy(m, m.start, 0.0).intervals;
  EXPECT_TRUE(at_0.extrapolated);  // 1e-4 of 200 samples: 0.02 of one
  // A path: the longest durations of its states add up.
  Table t(Profile::kRobust);
  for (int i = 0; i < 50; ++i) {
    t.Apply({"A", "a", 10.0 + i * 0.1, "B", false});
    t.Apply({"B", "b", 20.0 + i * 0.1, std::nullopt, true});
  }
  const TaskModel path = ModelFromTable(t, "A").value();
  EXPECT_NEAR(BestPolicy(path, path.start, 0.5).intervals.largest_observed, 14.9 + 24.9, 1e-9);
}

// Coverage of the truth, N(30, 2), where the tail is thin (r n < 10, down to the clamp): the
// closed form CVaR_r = 30 + 2 phi(z_(1-r)) / r against 400 seeded runs per cell. Seeded, so not
// flaky; the bound is the target 95 +- 3 % widened by the binomial sd of 400 runs at a failure
// budget of 1e-3 over the 9 cells (bench/fidelity measures the full table with more runs).
TEST(UncertaintyTest, ThinTailsOfAGaussianAreCoveredAtTheirLevel) {
  const boost::math::normal_distribution<double> n01;
  const int runs = 400;
  const double slack = 0.03 + testing::ZBound(1e-3, 9) * std::sqrt(0.95 * 0.05 / runs);
  for (int n : {20, 50, 200}) {
    for (double r : {0.01, 0.001, 1e-4}) {
      const double truth = 30 + 2 * boost::math::pdf(n01, boost::math::quantile(n01, 1 - r)) / r;
      int covered = 0;
      for (int run = 0; run < runs; ++run) {
        const TaskModel m = OneStep(Gaussian(n, 1000 + static_cast<std::uint64_t>(run)));
        const Interval i = BestPolicy(m, m.start, r).intervals.cvar;
        covered += i.lo <= truth && truth <= i.hi;
      }
      const double coverage = static_cast<double>(covered) / runs;
      std::printf("N = %4d r = %-6g CVaR %.2f covered in %.1f %% of %d runs\n", n, r, truth,
                  100 * coverage, runs);
      EXPECT_NEAR(coverage, 0.95, slack) << "N " << n << " r " << r;
    }
  }
}

}  // namespace
}  // namespace a3p::core
