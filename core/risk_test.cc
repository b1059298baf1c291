#include "core/risk.h"

#include <gtest/gtest.h>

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
