#include "core/policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace a3p::core {
namespace {

// A hand-made task: in A choose `fast` (usually 10 s, 10 % 100 s) or `safe` (always 30 s); then B.
TaskModel TwoWay() {
  TaskModel m;
  m.states = {
      {"A",
       {{"fast", {{0.9, 10.0, 1.0, false}, {0.1, 100.0, 1.0, true}}, {{1, 1.0}}},
        {"safe", {{1.0, 30.0, 1.0, false}}, {{1, 1.0}}}}},
      {"B", {{"go", {{1.0, 5.0, 0.5, false}}, {{-1, 1.0}}}}},
  };
  m.start = 0;
  return m;
}

TEST(PolicyTest, RiskNeutralPicksLowerMeanAndRiskAversePicksLowerTail) {
  const TaskModel m = TwoWay();
  const PolicyResult neutral = BestPolicy(m, 0, 1.0);
  EXPECT_EQ(neutral.policy[0], 0);  // fast: 19 s on average against 30
  EXPECT_NEAR(neutral.figures.expected_time, 0.9 * 15 + 0.1 * 105, 1e-9);
  EXPECT_EQ(neutral.method, "exhaustive");
  const PolicyResult averse = BestPolicy(m, 0, 0.0);
  EXPECT_EQ(averse.policy[0], 1);  // safe
  EXPECT_EQ(averse.policy[1], 0);
  EXPECT_NEAR(averse.figures.outlier_probability, 0.0, 1e-12);
}

TEST(PolicyTest, SwitchPointMatchesBruteForceCrossing) {
  const TaskModel m = TwoWay();
  const RiskCurve curve = ComputeRiskCurve(m, 11);
  ASSERT_EQ(curve.switch_points.size(), 1u);
  // Brute force: the r where cvar(fast) = cvar(safe), on a 1e-5 grid.
  Policy fast{0, 0}, safe{1, 0};
  double crossing = -1;
  for (double r = 1e-4; r <= 1.0; r += 1e-5) {
    const double cf = Figures(RemainingTime(m, fast, 0).mixture, r).cvar;
    const double cs = Figures(RemainingTime(m, safe, 0).mixture, r).cvar;
    if (cf <= cs) {
      crossing = r;
      break;
    }
  }
  EXPECT_NEAR(curve.switch_points[0].risk, crossing, 1e-3);
  EXPECT_EQ(curve.switch_points[0].from[0], 1);
  EXPECT_EQ(curve.switch_points[0].to[0], 0);
}

// The exhaustive search skips a candidate whose mean is past the best CVaR so far (a CVaR is
// never below its mean): it finds what ranking every candidate finds, on random chains with
// failure modes, at risk levels from the clamp to 1.
TEST(PolicyTest, ExhaustiveSearchFindsWhatRankingEveryCandidateFinds) {
  std::uint64_t x = 0x2545F4914F6CDD1DULL;
  const auto next = [&x] {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    return static_cast<double>(x >> 11) * 0x1.0p-53;
  };
  int compared = 0;
  for (int k = 0; k < 60; ++k) {
    TaskModel m;
    const int states = 2 + static_cast<int>(next() * 3);
    for (int s = 0; s < states; ++s) {
      StateModel sm{"S" + std::to_string(s), {}};
      const int approaches = 1 + static_cast<int>(next() * 3);
      for (int a = 0; a < approaches; ++a) {
        const double mean = 5 + 50 * next(), p = next() < 0.5 ? 0.0 : 0.2 * next();
        ApproachModel am{"a" + std::to_string(a), {}, {{s + 1 < states ? s + 1 : -1, 1.0}}};
        am.duration.push_back({1.0 - p, mean, 0.5 + 5 * next(), false});
        if (p > 0) am.duration.push_back({p, mean * (2 + 3 * next()), 1 + 10 * next(), true});
        sm.approaches.push_back(std::move(am));
      }
      m.states.push_back(std::move(sm));
    }
    m.start = 0;
    for (const double r : {1e-4, 0.01, 0.1, 0.5, 1.0}) {
      // Every policy (each state's approach), ranked as the search ranks (64 components).
      PropagationOptions ranking;
      ranking.max_components = 64;
      Policy p(static_cast<std::size_t>(states), 0), best;
      double best_cvar = 0, best_mean = 0;
      for (;;) {
        const Distribution d = RemainingTime(m, p, 0, ranking);
        const RiskFigures f = Figures(d.mixture, r);
        if (best.empty() || f.cvar < best_cvar ||
            (f.cvar == best_cvar &&
             (f.expected_time < best_mean || (f.expected_time == best_mean && p < best)))) {
          best = p, best_cvar = f.cvar, best_mean = f.expected_time;
        }
        std::size_t s = 0;
        while (s < p.size() && ++p[s] == static_cast<int>(m.states[s].approaches.size()))
          p[s++] = 0;
        if (s == p.size()) break;
      }
      const PolicyResult found = BestPolicy(m, 0, r);
      ASSERT_EQ(found.method, "exhaustive");
      EXPECT_EQ(found.policy, best) << "model " << k << " r " << r;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 300);
}

TEST(PolicyTest, DecisionReportsEveryAlternative) {
  const TaskModel m = TwoWay();
  const DecisionResult d = Decide(m, 0, 0.0);
  ASSERT_EQ(d.alternatives.size(), 2u);
  EXPECT_EQ(d.approach, 1);
  EXPECT_LT(d.alternatives[1].figures.cvar, d.alternatives[0].figures.cvar);
}

// A retry loop: `try` takes N(10, 1) and fails back to the same state with probability 0.5.
TaskModel RetryLoop() {
  TaskModel m;
  m.states = {{"TRY", {{"try", {{1.0, 10.0, 1.0, false}}, {{0, 0.5}, {-1, 0.5}}}}}};
  m.start = 0;
  return m;
}

TEST(PolicyTest, CyclesAreUnrolledUntilTheRemainingMassIsNegligible) {
  const TaskModel m = RetryLoop();
  const Distribution d = RemainingTime(m, {0}, 0);
  // The number of tries is geometric(1/2): E = 10 * 2; Var = 2 * 1 (within) + 100 * 2 (count).
  EXPECT_NEAR(MixtureMean(d.mixture), 20.0, 1e-6);
  // Pruning drops the paths of ~30 tries and more (mass 1e-9, but far out): 1e-3 of variance.
  EXPECT_NEAR(MixtureVariance(d.mixture), 2.0 + 200.0, 1e-3);
  EXPECT_LT(d.pruned + d.unfinished, 1e-8);
  const StatusOr<TimeMoments> exact = ExactMoments(m, {0}, 0);
  ASSERT_TRUE(exact.ok());
  EXPECT_NEAR(exact->mean, 20.0, 1e-12);
  EXPECT_NEAR(exact->variance, 202.0, 1e-9);
}

TEST(PolicyTest, LoopThatNeverEndsIsReportedNotHung) {
  TaskModel m;
  m.states = {{"SPIN", {{"spin", {{1.0, 1.0, 0.1, false}}, {{0, 1.0}}}}}};
  m.start = 0;
  PropagationOptions o;
  o.max_steps = 100;
  const Distribution d = RemainingTime(m, {0}, 0, o);
  EXPECT_TRUE(d.mixture.empty());
  EXPECT_NEAR(d.unfinished, 1.0, 1e-12);
  EXPECT_FALSE(ExactMoments(m, {0}, 0).ok());
}

TEST(PolicyTest, LargeGraphsFallBackToCoordinateDescent) {
  // 12 states of 3 approaches in a chain: 3^12 = 531441 policies, too many to enumerate.
  TaskModel m;
  for (int s = 0; s < 12; ++s) {
    StateModel st{"S" + std::to_string(100 + s), {}};
    const int next = s + 1 < 12 ? s + 1 : -1;
    st.approaches = {{"a", {{1.0, 10.0, 1.0, false}}, {{next, 1.0}}},
                     {"b", {{0.9, 5.0, 1.0, false}, {0.1, 60.0, 1.0, true}}, {{next, 1.0}}},
                     {"c", {{1.0, 12.0, 0.5, false}}, {{next, 1.0}}}};
    m.states.push_back(st);
  }
  m.start = 0;
  const PolicyResult neutral = BestPolicy(m, 0, 1.0);
  EXPECT_EQ(neutral.method, "coordinate-descent");
  // b averages 0.9 * 5 + 0.1 * 60 = 10.5 s, a 10 s: a everywhere.
  for (int s = 0; s < 12; ++s) EXPECT_EQ(neutral.policy[static_cast<std::size_t>(s)], 0);
  EXPECT_NEAR(neutral.figures.expected_time, 120.0, 1e-9);
}

}  // namespace
}  // namespace a3p::core

namespace a3p::core {
namespace {

// A long cyclic graph (docs/architecture.md, "What a policy search costs"): 200 states in a line,
// `a` forward (10 s), `b` back (5 s), the end after the last. Every policy that uses `b` somewhere
// loops; propagating each candidate's distribution was 5.5 s for one policy and over 120 s for the
// risk curve.
TaskModel Cycle(int n) {
  TaskModel m;
  for (int i = 0; i < n; ++i) {
    StateModel s;
    s.name = "G" + std::to_string(1000 + i);  // sorted by name = by index
    ApproachModel a{"a", {{1.0, 10.0, 1.0, false}}, {{i + 1 < n ? i + 1 : -1, 1.0}}};
    ApproachModel b{"b", {{1.0, 5.0, 1.0, false}}, {{std::max(0, i - 1), 1.0}}};
    a.n = b.n = 50;
    s.approaches = {a, b};
    m.states.push_back(s);
  }
  m.start = 0;
  return m;
}

TEST(PolicyTest, LargeCyclicGraphsAreSearchedByMomentsAndFindTheForwardPolicy) {
  const TaskModel m = Cycle(200);
  for (double r : {1.0, 0.1}) {
    const PolicyResult p = BestPolicy(m, 0, r);
    EXPECT_EQ(p.method, "moment-descent");
    for (int i = 0; i < 200; ++i) ASSERT_EQ(p.policy[static_cast<std::size_t>(i)], 0) << i;
    EXPECT_NEAR(p.figures.expected_time, 2000.0, 1e-6);
    EXPECT_GT(p.figures.cvar, 2000.0 - 1e-6);
  }
  const RiskCurve curve = ComputeRiskCurve(m, 5);
  EXPECT_EQ(curve.points.size(), 5u);
  EXPECT_TRUE(curve.switch_points.empty());
}

TEST(PolicyTest, ASearchStopsWhenCancelled) {
  const TaskModel m = Cycle(200);
  int asked = 0;
  PolicyOptions o;
  o.propagation.cancelled = [&asked] { return ++asked > 50; };
  const RiskCurve curve = ComputeRiskCurve(m, 1001, std::nullopt, o);
  EXPECT_LT(curve.points.size(), 1001u);  // stopped, not finished
  EXPECT_LT(asked, 100000);
}

}  // namespace
}  // namespace a3p::core

namespace a3p::core {
namespace {

// A search cancelled before it evaluated any policy (a query's budget already spent) answers
// an empty policy with infinite figures, which the caller discards; it used to read past an
// empty policy.
TEST(PolicyTest, ASearchCancelledAtOnceAnswersNothingAndDoesNotCrash) {
  const TaskModel m = TwoWay();
  PolicyOptions o;
  o.propagation.cancelled = [] { return true; };
  const PolicyResult r = BestPolicy(m, 0, 0.5, std::nullopt, -1, o);
  EXPECT_EQ(r.policy, Policy(m.states.size(), -1));
  EXPECT_TRUE(std::isinf(r.figures.expected_time));
  const DecisionResult d = Decide(m, 0, 0.5, std::nullopt, o);
  EXPECT_LE(d.alternatives.size(), m.states[0].approaches.size());
  const RiskCurve c = ComputeRiskCurve(m, 5, std::nullopt, o);
  EXPECT_LE(c.points.size(), 5u);
}

}  // namespace
}  // namespace a3p::core

namespace a3p::core {
namespace {

// The quadratic merge CompactMixture replaced: the closest neighbours (first from the left on a
// tie) merged one pair at a time. The heap must give the very same mixture.
std::vector<Component> NaiveCompact(std::vector<Component> mix, std::size_t cap) {
  bool unused = false;
  CompactMixture(mix, static_cast<int>(mix.size() + 1), &unused);  // sorted, duplicates merged
  while (mix.size() > cap) {
    std::size_t best = 0;
    double best_gap = INFINITY;
    for (std::size_t i = 0; i + 1 < mix.size(); ++i) {
      const double gap = (mix[i + 1].mean - mix[i].mean) /
                         std::max(mix[i].sd + mix[i + 1].sd, 1e-300) *
                         std::min(mix[i].weight, mix[i + 1].weight);
      if (gap < best_gap) best_gap = gap, best = i;
    }
    Component& a = mix[best];
    const Component b = mix[best + 1];
    const double w = a.weight + b.weight;
    const double m = (a.weight * a.mean + b.weight * b.mean) / w;
    const double v = (a.weight * (a.sd * a.sd + (a.mean - m) * (a.mean - m)) +
                      b.weight * (b.sd * b.sd + (b.mean - m) * (b.mean - m))) /
                     w;
    a = {w, m, std::sqrt(v), a.outlier || b.outlier};
    mix.erase(mix.begin() + static_cast<std::ptrdiff_t>(best + 1));
  }
  return mix;
}

TEST(CompactMixtureTest, TheHeapMergesExactlyAsTheQuadraticScan) {
  std::uint64_t seed = 42;
  const auto next = [&] {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<Component> mix;
    const int n = 2 + static_cast<int>(next() * 900);
    for (int i = 0; i < n; ++i) {
      // Rounded means and sds give ties, duplicates and equal gaps.
      mix.push_back({0.001 + next(), std::round(next() * 400) / 4, std::round(next() * 20) / 4,
                     next() < 0.05});
    }
    for (const std::size_t cap : {1u, 8u, 64u, 512u}) {
      std::vector<Component> fast = mix;
      bool approximated = false;
      CompactMixture(fast, static_cast<int>(cap), &approximated);
      const std::vector<Component> slow = NaiveCompact(mix, cap);
      ASSERT_EQ(fast.size(), slow.size()) << "trial " << trial << " cap " << cap;
      for (std::size_t i = 0; i < fast.size(); ++i) {
        ASSERT_EQ(fast[i].weight, slow[i].weight) << trial << "/" << cap << "/" << i;
        ASSERT_EQ(fast[i].mean, slow[i].mean);
        ASSERT_EQ(fast[i].sd, slow[i].sd);
        ASSERT_EQ(fast[i].outlier, slow[i].outlier);
      }
    }
  }
}

}  // namespace
}  // namespace a3p::core
