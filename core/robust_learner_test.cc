// The `robust` profile on streams drawn from known mixtures. Statistics abseil's way: fixed seeds,
// several of them, and each claim must hold for every one; estimates are checked within bounds
// derived from a stated failure budget (include/a3p/testing/statistics.h), mode counts exactly;
// plus one pinned stability test for silent numeric drift.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "a3p/testing/statistics.h"
#include "core/learner.h"

namespace a3p::core {
namespace {

struct TrueMode {
  double p, mean, sd;
};

// A deterministic stream of draws from a mixture (std::mt19937_64 is specified bit for bit; the
// normal is Box-Muller on it, so the stream does not depend on the standard library).
class Stream {
 public:
  Stream(std::vector<TrueMode> modes, std::uint64_t seed) : modes_(std::move(modes)), rng_(seed) {}
  double Next() {
    double u = Uniform();
    std::size_t k = modes_.size() - 1;
    for (std::size_t i = 0; i < modes_.size(); ++i) {
      if (u < modes_[i].p) {
        k = i;
        break;
      }
      u -= modes_[i].p;
    }
    last_mode_ = k;
    for (;;) {
      const double z = std::sqrt(-2 * std::log(1 - Uniform())) * std::cos(2 * M_PI * Uniform());
      const double x = modes_[k].mean + modes_[k].sd * z;
      if (x > 0) return x;
    }
  }
  std::size_t last_mode() const { return last_mode_; }

 private:
  double Uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  std::vector<TrueMode> modes_;
  std::mt19937_64 rng_;
  std::size_t last_mode_ = 0;
};

std::vector<ModeInfo> Counted(const ModeLearner& l) {
  std::vector<ModeInfo> out;
  for (const ModeInfo& m : l.Modes()) {
    if (!m.tentative) out.push_back(m);
  }
  return out;
}

// Feeds n draws and checks the counted modes against the truth: the count exactly; each mode's
// mean and probability within z standard errors of the truth, z from a failure budget of 1e-7
// per call shared by its checks (so each test of up to 15 calls fails by chance with probability
// below 2e-6 when the learner is right); sd within 10 %, the learner's fidelity target
// (docs/learning.md), not a sampling bound.
void ExpectRecovers(const std::vector<TrueMode>& truth, int n, std::uint64_t seed) {
  const double z = testing::ZBound(1e-7, 2 * static_cast<int>(truth.size()));
  auto l = MakeLearner(Profile::kRobust, {});
  Stream s(truth, seed);
  for (int i = 0; i < n; ++i) l->Add(s.Next());
  const auto m = Counted(*l);
  ASSERT_EQ(m.size(), truth.size()) << "seed " << seed;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const double nk = truth[k].p * n;
    EXPECT_NEAR(m[k].mean, truth[k].mean, z * truth[k].sd / std::sqrt(nk)) << "seed " << seed;
    EXPECT_NEAR(m[k].sd, truth[k].sd, 0.1 * truth[k].sd) << "seed " << seed;
    EXPECT_NEAR(m[k].probability, truth[k].p, z * std::sqrt(truth[k].p * (1 - truth[k].p) / n))
        << "seed " << seed;
  }
}

TEST(RobustLearnerTest, RecoversCorridorPairsExactly) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    ExpectRecovers({{0.95, 60, 2}, {0.05, 240, 2}}, 20000, seed);
    ExpectRecovers({{0.475, 75, 5}, {0.5, 150, 5}, {0.025, 300, 5}}, 40000, seed);
    ExpectRecovers({{0.425, 120, 10}, {0.5, 240, 10}, {0.075, 480, 10}}, 20000, seed);
  }
}

TEST(RobustLearnerTest, SeparatesCloseButSeparateModes) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    ExpectRecovers({{0.6, 50, 3}, {0.4, 70, 3}}, 20000, seed);
    ExpectRecovers({{0.5, 40, 1}, {0.3, 47, 1}, {0.2, 54, 1}}, 20000, seed);
  }
}

TEST(RobustLearnerTest, RecoversOnePercentFarOutlier) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    ExpectRecovers({{0.99, 12, 1.5}, {0.01, 95, 6}}, 50000, seed);
  }
}

TEST(RobustLearnerTest, RecoversVeryShortDurations) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    ExpectRecovers({{0.97, 0.004, 0.0003}, {0.03, 0.020, 0.001}}, 20000, seed);
    ExpectRecovers({{0.9, 5e-5, 4e-6}, {0.1, 8e-4, 5e-5}}, 20000, seed);
  }
}

TEST(RobustLearnerTest, WideModeStaysOneModeOverFiftyThousandSamples) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    auto l = MakeLearner(Profile::kRobust, {});
    Stream s({{1.0, 300, 90}}, seed);
    for (int i = 1; i <= 50000; ++i) {
      l->Add(s.Next());
      if (i >= 10 && i % 100 == 0) {
        ASSERT_EQ(Counted(*l).size(), 1u) << "seed " << seed << " at " << i;
      }
    }
  }
}

TEST(RobustLearnerTest, TailsOfLargeModeNeverBecomeModes) {
  // A million samples of N(60, 2) put ~60 beyond 4 sd: the paper's rule would make modes of them.
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    auto l = MakeLearner(Profile::kRobust, {});
    Stream s({{1.0, 60, 2}}, seed);
    for (int i = 1; i <= 1000000; ++i) {
      l->Add(s.Next());
      if (i % 1000 == 0) {
        ASSERT_EQ(Counted(*l).size(), 1u) << "seed " << seed << " at " << i;
      }
    }
  }
}

TEST(RobustLearnerTest, SplitsTwoClustersThatWereJoinedEarly) {
  // The first durations fall between two clusters and are grouped as one mode; later data show
  // two. A learner that can only merge would keep the one.
  auto l = MakeLearner(Profile::kRobust, {});
  for (double x : {58.0, 61.0, 59.0, 62.0, 60.0, 57.5, 62.5, 60.5, 59.5, 61.5, 58.5, 60.2})
    l->Add(x);
  ASSERT_EQ(Counted(*l).size(), 1u);
  Stream s({{0.5, 50, 2}, {0.5, 70, 2}}, 3);
  for (int i = 0; i < 5000; ++i) l->Add(s.Next());
  const auto m = Counted(*l);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NEAR(m[0].mean, 50.0, 0.5);
  EXPECT_NEAR(m[1].mean, 70.0, 0.5);
}

TEST(RobustLearnerTest, ModeStatisticsEqualTheOracleWhenModesAreSeparated) {
  // With well separated modes every duration lands in its true mode: the learned Moments are
  // exactly those of each true mode's own samples (what an oracle would compute).
  auto l = MakeLearner(Profile::kRobust, {});
  Stream s({{0.425, 120, 10}, {0.5, 240, 10}, {0.075, 480, 10}}, 11);
  std::vector<Moments> oracle(3);
  for (int i = 0; i < 30000; ++i) {
    const double x = s.Next();
    oracle[s.last_mode()].Add(x);
    l->Add(x);
  }
  const auto m = Counted(*l);
  ASSERT_EQ(m.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(m[k].n, oracle[k].n());
    EXPECT_NEAR(m[k].mean, oracle[k].mean(), 1e-9 * oracle[k].mean());
    EXPECT_NEAR(m[k].sd, oracle[k].sd(), 1e-9 * oracle[k].sd());
  }
}

TEST(RobustLearnerTest, YoungModesAreTentativeUntilConfirmed) {
  auto l = MakeLearner(Profile::kRobust, {});
  for (int i = 0; i < 200; ++i) l->Add(60.0 + 0.01 * (i % 7));
  l->Add(240.0);
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 2u);
  EXPECT_FALSE(m[0].tentative);
  EXPECT_TRUE(m[1].tentative);
  // Tentative is a label, not a filter: the young mode keeps its share of the mass.
  EXPECT_DOUBLE_EQ(m[1].probability, 1.0 / 201.0);
  EXPECT_DOUBLE_EQ(m[0].probability, 200.0 / 201.0);
}

TEST(RobustLearnerTest, SameStreamGivesBitIdenticalLearner) {
  auto a = MakeLearner(Profile::kRobust, {});
  auto b = MakeLearner(Profile::kRobust, {});
  Stream s1({{0.9, 30, 3}, {0.1, 90, 5}}, 5), s2({{0.9, 30, 3}, {0.1, 90, 5}}, 5);
  for (int i = 0; i < 10000; ++i) {
    a->Add(s1.Next());
    b->Add(s2.Next());
  }
  EXPECT_TRUE(a->Equals(*b));
  EXPECT_EQ(a->Modes(), b->Modes());
  b->Add(31.0);
  EXPECT_FALSE(a->Equals(*b));
}

// Pins the exact outputs for one fixed stream: a change in any floating-point step shows here.
// If a change to the learner is intended, update the figures (and say why in the commit).
TEST(RobustLearnerTest, PinnedOutputsForFixedStream) {
  auto l = MakeLearner(Profile::kRobust, {});
  Stream s({{0.425, 120, 10}, {0.5, 240, 10}, {0.075, 480, 10}}, 2024);
  for (int i = 0; i < 5000; ++i) l->Add(s.Next());
  std::string got;
  for (const ModeInfo& m : l->Modes()) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.17g %.17g %lld|", m.mean, m.sd, static_cast<long long>(m.n));
    got += buf;
  }
  EXPECT_EQ(got,
            "119.94319655841328 9.7569445392578018 2104|"
            "239.67706707368561 10.000765817661526 2524|"
            "480.06005701586736 10.10227141390334 372|");
}

}  // namespace
}  // namespace a3p::core
