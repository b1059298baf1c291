#include "core/explore.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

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
  // 200,000 draws with a fixed seed; each frequency must lie within 5 standard errors of the
  // rule's probability: P(explore) = 0.1 + 0.9 * 0.75, then tele with weight 0.05 + 0.9 * 0.75.
  const Table t = WithSamples(2000, 250);
  const std::vector<std::string> as{"auto", "tele"};
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 200000;
  int explored = 0, tele = 0;
  for (int i = 0; i < n; ++i) {
    const ExploreChoice c = Explore(t, "S", as, "auto", u(rng), u(rng));
    explored += c.explored;
    tele += c.approach == "tele";
  }
  const double p_explore = 0.1 + 0.9 * 0.75;
  const double w_tele = 0.05 + 0.9 * 0.75, w_auto = 0.05;
  const double p_tele = p_explore * w_tele / (w_tele + w_auto);
  auto se = [&](double p) { return std::sqrt(p * (1 - p) / n); };
  EXPECT_NEAR(explored / double(n), p_explore, 5 * se(p_explore));
  EXPECT_NEAR(tele / double(n), p_tele, 5 * se(p_tele));
}

}  // namespace
}  // namespace a3p::core
