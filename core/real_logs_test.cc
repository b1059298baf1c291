// The robust profile on shapes real logs have (docs/learning.md, "On real logs"): rare failures
// from their first sample, skewed tails, rounded durations, heavy tails, drift. Seeded; each claim
// holds for every seed, within the fidelity targets docs/learning.md states (bounds of accuracy,
// not of sampling). bench/fidelity measures the same over the whole suite and larger N.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "a3p/random.h"

#include "core/drift.h"
#include "core/policy.h"
#include "core/resolution.h"
#include "core/table.h"

namespace a3p::core {
namespace {

// Uniform in (0, 1): the half step keeps 0 out (a log of it is taken).
double U01(Rng& rng) { return rng.Uniform() + 0x1.0p-54; }
double Normal(Rng& rng) { return rng.Normal(); }

Table Learn(const std::vector<double>& xs, std::vector<Event>* events = nullptr,
            TableOptions options = {}) {
  Table t(Profile::kRobust, options);
  for (double x : xs) t.Apply({"s", "a", x, std::nullopt, true}, events);
  return t;
}

PolicyResult At(const Table& t, double risk) {
  const TaskModel m = ModelFromTable(t).value();
  return BestPolicy(m, m.start, risk);
}

// Empirical CVaR_r = VaR + E[(X - VaR)+] / r, VaR the smallest x with F_n(x) >= 1 - r.
double EmpiricalCvar(std::vector<double> xs, double r) {
  std::sort(xs.begin(), xs.end());
  const auto n = static_cast<double>(xs.size());
  const double v = xs[static_cast<std::size_t>(std::ceil((1 - r) * n - 1e-9) - 1)];
  double excess = 0;
  for (double x : xs) excess += std::max(0.0, x - v);
  return v + excess / (r * n);
}

int Confirmed(const Table& t) {
  int k = 0;
  for (const ModeInfo& m : t.Find("s", "a")->modes()) k += m.tentative ? 0 : 1;
  return k;
}

TEST(RealLogsTest, AFailureSeenOnceIsInTheFiguresWithAWideInterval) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    std::vector<double> xs;
    for (int i = 0; i < 29; ++i) xs.push_back(30 + 2 * Normal(rng));
    xs.push_back(90.0);  // one failure in 30 runs
    const Table t = Learn(xs);
    const PolicyResult r1 = At(t, 1.0);
    EXPECT_NEAR(r1.figures.outlier_probability, 1.0 / 30, 1e-12) << seed;
    const Interval& iv = r1.intervals.outlier_probability;
    EXPECT_LT(iv.lo, 0.01) << seed;  // Jeffreys for 1 in 30: about [0.004, 0.15]
    EXPECT_GT(iv.hi, 0.12) << seed;
    // No duration is dropped: the mean is the sample mean, the 5 % tail holds the failure.
    double mean = 0;
    for (double x : xs) mean += x / 30;
    EXPECT_NEAR(r1.figures.expected_time, mean, 1e-9 * mean);
    EXPECT_NEAR(At(t, 0.05).figures.cvar, EmpiricalCvar(xs, 0.05), 0.03 * EmpiricalCvar(xs, 0.05));
  }
}

TEST(RealLogsTest, ARareFailureModeIsFlaggedAtItsFraction) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    std::vector<double> xs;
    for (int i = 0; i < 2000; ++i) {
      xs.push_back(U01(rng) < 0.03 ? 90 + 10 * Normal(rng) : 30 + 2 * Normal(rng));
    }
    const Table t = Learn(xs);
    const double p = At(t, 1.0).figures.outlier_probability;
    EXPECT_GT(p, 0.015) << seed;
    EXPECT_LT(p, 0.06) << seed;
    EXPECT_EQ(Confirmed(t), 2) << seed;
  }
}

TEST(RealLogsTest, SkewedAndHeavyTailsFollowTheDataWithNoFalseOutliers) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    Rng rng(seed);
    std::vector<double> lognormal, pareto;
    for (int i = 0; i < 2000; ++i) {
      lognormal.push_back(30 * std::exp(0.6 * Normal(rng)));
      pareto.push_back(30 + std::pow(U01(rng), -1 / 1.8));
    }
    for (const auto* xs : {&lognormal, &pareto}) {
      const Table t = Learn(*xs);
      for (double r : {0.2, 0.05, 0.01}) {
        const double e = EmpiricalCvar(*xs, r);
        EXPECT_NEAR(At(t, r).figures.cvar, e, (r == 0.01 ? 0.05 : 0.03) * e) << seed << " " << r;
      }
      EXPECT_LE(At(t, 1.0).figures.outlier_probability, 0.01) << seed;
      EXPECT_LE(Confirmed(t), 3) << seed;
    }
  }
}

TEST(RealLogsTest, RoundedDurationsMakeOneModeWithAnHonestSd) {
  for (double step : {1.0, 0.1}) {
    Rng rng(11);
    std::vector<double> xs;
    for (int i = 0; i < 2000; ++i) xs.push_back(std::round((30 + 0.3 * Normal(rng)) / step) * step);
    const Table t = Learn(xs);
    const auto modes = t.Find("s", "a")->modes();
    ASSERT_EQ(Confirmed(t), 1) << step;
    for (const ModeInfo& m : modes) EXPECT_GT(m.sd, 0.0) << step;
    EXPECT_NEAR(t.Find("s", "a")->learner().Resolution(), step, 1e-12);
    EXPECT_EQ(At(t, 1.0).figures.outlier_probability, 0.0) << step;
    // Sheppard's correction, floored at the bin's own sd: close to the true 0.3 either way.
    const auto main = *std::max_element(
        modes.begin(), modes.end(), [](const ModeInfo& a, const ModeInfo& b) { return a.n < b.n; });
    EXPECT_NEAR(main.sd, 0.3, 0.05) << step;
  }
}

TEST(RealLogsTest, ResolutionIsFoundFromDifferencesAndContinuousClocksHaveNone) {
  ResolutionDetector d;
  EXPECT_EQ(d.resolution(), 0.0);
  for (double x : {30.5, 30.5, 31.5, 29.5}) d.Add(x);  // offset by 0.5: steps of 1
  EXPECT_DOUBLE_EQ(d.resolution(), 1.0);
  d.Add(30.6);
  EXPECT_DOUBLE_EQ(d.resolution(), 0.1);
  ResolutionDetector c;
  Rng rng(3);
  for (int i = 0; i < 50; ++i) c.Add(30 + Normal(rng));
  EXPECT_EQ(c.resolution(), 0.0);
}

TEST(RealLogsTest, DriftIsFoundAndFollowedAndReplayIsBitIdentical) {
  Rng rng(7);
  std::vector<double> xs;
  for (int i = 0; i < 2000; ++i) xs.push_back(30 + 2 * Normal(rng));
  for (int i = 0; i < 200; ++i) xs.push_back(40 + 2 * Normal(rng));
  std::vector<Event> events;
  const Table t = Learn(xs, &events);
  const auto drift = std::find_if(events.begin(), events.end(),
                                  [](const Event& e) { return e.kind == EventKind::kDrift; });
  ASSERT_NE(drift, events.end());
  ASSERT_TRUE(drift->drift.has_value());
  EXPECT_EQ(drift->drift->direction, 1);
  EXPECT_NEAR(drift->drift->before.mean, 30, 0.5);
  EXPECT_GT(drift->drift->after.mean, 35);  // the replay may start a few samples early
  EXPECT_LE(drift->drift->at, 2000 + 60);
  EXPECT_NEAR(At(t, 1.0).figures.expected_time, 40, 1.0);  // the new regime only
  EXPECT_TRUE(Learn(xs).Equals(t));
  const StatusOr<Table> decoded = Table::Decode(t.Encode());
  ASSERT_TRUE(decoded.ok());
  EXPECT_TRUE(decoded->Equals(t));

  TableOptions detect;
  detect.learner.drift.mode = DriftMode::kDetect;
  std::vector<Event> ev2;
  const Table d = Learn(xs, &ev2, detect);
  EXPECT_TRUE(std::any_of(ev2.begin(), ev2.end(),
                          [](const Event& e) { return e.kind == EventKind::kDrift; }));
  EXPECT_LT(At(d, 1.0).figures.expected_time, 32);  // everything still counts
  TableOptions off;
  off.learner.drift.mode = DriftMode::kOff;
  std::vector<Event> ev3;
  Learn(xs, &ev3, off);
  EXPECT_TRUE(std::none_of(ev3.begin(), ev3.end(),
                           [](const Event& e) { return e.kind == EventKind::kDrift; }));
}

// The documented false-alarm rate: uniform scores (what a stationary pair produces) never alarm
// in 10^7 scores per seed (the in-control run length of k = 0.1, h = 10 is 3.6e11).
TEST(RealLogsTest, TheChangeTestIsQuietOnStationaryScores) {
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    Rng rng(seed);
    ChangeDetector d;
    const DriftOptions o;
    int alarms = 0;
    for (int i = 0; i < 10'000'000; ++i) alarms += d.Observe(U01(rng), o) != 0;
    EXPECT_EQ(alarms, 0) << seed;
  }
}

}  // namespace
}  // namespace a3p::core
