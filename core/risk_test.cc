#include "core/risk.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace a3p::core {
namespace {

// Independent references: the mixture's density and CDF from std::erfc, the quantile by
// bisection, the tail mean by Simpson integration.
double Pdf(const std::vector<Component>& mix, double t) {
  double s = 0;
  for (const Component& c : mix) {
    const double z = (t - c.mean) / c.sd;
    s += c.weight * std::exp(-0.5 * z * z) / (c.sd * std::sqrt(2 * M_PI));
  }
  return s;
}
double Cdf(const std::vector<Component>& mix, double t) {
  double s = 0;
  for (const Component& c : mix) s += c.weight * 0.5 * std::erfc(-(t - c.mean) / (c.sd * M_SQRT2));
  return s;
}
double Quantile(const std::vector<Component>& mix, double p) {
  double lo = -1e4, hi = 1e4;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (Cdf(mix, mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}
double NumericCvar(const std::vector<Component>& mix, double r) {
  const double v = Quantile(mix, 1 - r);
  double top = v;
  for (const Component& c : mix) top = std::max(top, c.mean + 40 * c.sd);
  const int n = 200000;
  const double h = (top - v) / n;
  double s = v * Pdf(mix, v) + top * Pdf(mix, top);
  for (int i = 1; i < n; ++i) {
    const double t = v + i * h;
    s += (i % 2 ? 4 : 2) * t * Pdf(mix, t);
  }
  return s * h / 3 / r;
}

TEST(RiskTest, SingleGaussianMatchesClosedForm) {
  const std::vector<Component> g{{1.0, 152.0, 2.87, false}};
  for (double r : {0.5, 0.2, 0.05, 0.01, 1e-3}) {
    const RiskFigures f = Figures(g, r);
    // z = Phi^-1(1 - r) via the reference quantile of N(0, 1).
    const double z = Quantile({{1.0, 0.0, 1.0, false}}, 1 - r);
    EXPECT_NEAR(f.var, 152.0 + 2.87 * z, 1e-8);
    EXPECT_NEAR(f.cvar, 152.0 + 2.87 * std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI) / r, 1e-7);
    EXPECT_NEAR(f.cvar, NumericCvar(g, r), 1e-6);
  }
}

// Quantiles deep in either tail, of mixtures whose modes are far apart or nearly atoms, hold the
// defining property to nearly full precision: the mass beyond the root (a long double sum, from
// the side of the tail) is the target p - 1e-12 to 1e-9 of itself (near p = 1, to what the
// double p - 1e-12 carries), or the root is at a jump the target falls inside.
TEST(RiskTest, QuantilesHoldInBothTailsOfHardMixtures) {
  const std::vector<std::vector<Component>> mixtures = {
      {{1.0, 1.0, 1.0, false}},
      {{0.95, 100.0, 3.0, false}, {0.05, 280.0, 4.0, true}},    // a distant failure mode
      {{0.5, 29.18, 1e-10, false}, {0.5, 31.3, 1e-10, false}},  // two near-atoms
      {{0.6, 10.0, 0.5, false}, {0.3, 10.4, 2.0, false}, {0.1, 60.0, 20.0, true}},
  };
  const auto beyond = [](const std::vector<Component>& mix, double t, bool upper) {
    long double m = 0;
    for (const Component& c : mix) {
      const long double z = (static_cast<long double>(t) - c.mean) / std::max(c.sd, 1e-300);
      m += c.weight * 0.5L * std::erfc((upper ? z : -z) / std::sqrt(2.0L));
    }
    return m;
  };
  for (const auto& mix : mixtures) {
    for (double p : {1e-9, 1e-4, 0.02, 0.3, 0.5, 0.7, 0.98, 1 - 1e-4, 1 - 1e-9}) {
      const double q = MixtureQuantile(mix, p);
      const bool upper = p >= 0.5;
      // (One component's quantile is its own closed form, at p itself.)
      const long double target = mix.size() == 1 ? p : p - 1e-12L;
      const long double goal = upper ? 1.0L - target : target;
      const long double at = beyond(mix, q, upper);
      // p - 1e-12 is a double: near 1 it carries 1e-16 of rounding, all of the tail's precision.
      const long double gap =
          std::fabs(at - goal) / goal - (upper ? 0x1p-52L / goal : 0.0L);  // less an ulp of 1
      const double step = 1e-12 * std::max(1.0, std::fabs(q));
      // Either close to the goal, or at a jump (a near-atom) that the goal falls inside.
      const long double lower = beyond(mix, q - step, upper);
      const long double higher = beyond(mix, q + step, upper);
      const bool straddles =
          upper ? (lower >= goal && higher <= goal) : (lower <= goal && higher >= goal);
      EXPECT_TRUE(gap < 1e-9L || straddles)
          << "p " << p << " q " << q << " mass " << static_cast<double>(at) << " goal "
          << static_cast<double>(goal) << " of " << mix.size() << " components";
    }
  }
}

TEST(RiskTest, MixtureCvarMatchesNumericIntegration) {
  const std::vector<std::vector<Component>> mixes{
      {{0.95, 110.0, 3.46, false}, {0.05, 290.0, 3.46, true}},
      {{0.425, 170.0, 10.4, false}, {0.5, 290.0, 10.4, false}, {0.075, 530.0, 10.4, true}},
      {{0.5, 10.0, 1.0, false}, {0.5, 10.5, 4.0, false}},  // overlapping, unequal sds
  };
  for (const auto& mix : mixes) {
    for (double r : {0.9, 0.5, 0.215, 0.05, 0.01, 1e-4}) {
      const RiskFigures f = Figures(mix, r);
      // Where the CDF is flat (between far apart components) every point of the flat is the
      // quantile; what must hold is F(var) = 1 - r.
      EXPECT_NEAR(Cdf(mix, f.var), 1 - r, 1e-9) << r;
      EXPECT_NEAR(f.cvar, NumericCvar(mix, r), 1e-6 * f.cvar) << r;
      EXPECT_GE(f.cvar, f.var);
    }
  }
}

TEST(RiskTest, RiskOneIsRiskNeutralAndZeroIsClamped) {
  const std::vector<Component> mix{{0.95, 110.0, 3.46, false}, {0.05, 290.0, 3.46, true}};
  EXPECT_DOUBLE_EQ(Figures(mix, 1.0).cvar, 0.95 * 110.0 + 0.05 * 290.0);
  EXPECT_DOUBLE_EQ(Figures(mix, 0.0).cvar, Figures(mix, kMinRisk).cvar);
  EXPECT_NEAR(Figures(mix, 0.0).cvar, NumericCvar(mix, kMinRisk), 1e-6 * 290);
}

TEST(RiskTest, DeadlineAndOutlierProbabilities) {
  const std::vector<Component> mix{{0.95, 110.0, 3.46, false}, {0.05, 290.0, 3.46, true}};
  const RiskFigures f = Figures(mix, 0.5, 200.0);
  ASSERT_TRUE(f.deadline_probability.has_value());
  EXPECT_NEAR(*f.deadline_probability, 0.95, 1e-12);
  EXPECT_DOUBLE_EQ(f.outlier_probability, 0.05);
  EXPECT_NEAR(MixtureVariance(mix), 3.46 * 3.46 + 0.95 * 0.05 * 180.0 * 180.0, 1e-9);
}

}  // namespace
}  // namespace a3p::core
