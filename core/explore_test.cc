#include "core/explore.h"

#include <gtest/gtest.h>

#include <cmath>

#include "a3p/random.h"
#include "a3p/testing/statistics.h"

namespace a3p::core {
namespace {

Table WithSamples(int n_auto, int n_tele) {
  Table t(Profile::kRobust);
  for (int i = 0; i < n_auto; ++i)
    t.Apply({"S", "auto", 60.0 + 0.01 * (i % 13), std::nullopt, true});
  for (int i = 0; i < n_tele; ++i)
    t.Apply({"S", "tele", 120.0 + 0.1 * (i % 17), std::nullopt, true});
  return t;
}

TEST(ExploreTest, UrgencyFallsLinearlyWithTheLeastSampledMode) {
  const Table t = WithSamples(2000, 250);
  EXPECT_EQ(ExplorationUrgency(t, "S", "auto"), 0.0);
  EXPECT_DOUBLE_EQ(ExplorationUrgency(t, "S", "tele"), 0.75);
  EXPECT_EQ(ExplorationUrgency(t, "S", "shared"), 1.0);  // never tried
}

TEST(ExploreTest, WellSampledStateIsEpsilonGreedy) {
  const Table t = WithSamples(2000, 2000);
  const std::vector<std::string> as{"auto", "tele"};
  EXPECT_FALSE(Explore(t, "S", as, "auto", 0.1, 0.0).explored);  // u1 >= epsilon: greedy
  const ExploreChoice c = Explore(t, "S", as, "auto", 0.05, 0.75);
  EXPECT_TRUE(c.explored);
  EXPECT_EQ(c.approach, "tele");
}

TEST(ExploreTest, ExplorationFrequenciesFollowTheRule) {
  // 200,000 draws; each of the two frequencies is checked against the rule's probability,
  // P(explore) = 0.1 + 0.9 * 0.75, then tele with weight 0.05 + 0.9 * 0.75. Failure budget: a
  // right rule fails this by chance with probability 1e-6 (z = 5.03 for each check): a rule
  // off by 0.3 % of a frequency fails it.
  const Table t = WithSamples(2000, 250);
  const std::vector<std::string> as{"auto", "tele"};
  Rng rng(42);
  const int n = 200000;
  int explored = 0, tele = 0;
  for (int i = 0; i < n; ++i) {
    const double u1 = rng.Uniform();
    const ExploreChoice c = Explore(t, "S", as, "auto", u1, rng.Uniform());
    explored += c.explored;
    tele += c.approach == "tele";
  }
  const double p_explore = 0.1 + 0.9 * 0.75;
  const double w_tele = 0.05 + 0.9 * 0.75, w_auto = 0.05;
  const double p_tele = p_explore * w_tele / (w_tele + w_auto);
  auto se = [&](double p) { return std::sqrt(p * (1 - p) / n); };
  const double z = testing::ZBound(1e-6, 2);
  EXPECT_NEAR(explored / double(n), p_explore, z * se(p_explore));
  EXPECT_NEAR(tele / double(n), p_tele, z * se(p_tele));
}

}  // namespace
}  // namespace a3p::core
