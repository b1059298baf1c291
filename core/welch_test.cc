#include "core/welch.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace a3p::core {
namespace {

Moments Of(const std::vector<double>& xs) {
  Moments m;
  for (double x : xs) m.Add(x);
  return m;
}

// Two-sided p of Student's t by Simpson integration of its density, built from lgamma alone:
// independent of Boost.
double ReferenceP(double t, double df) {
  const double c = std::exp(std::lgamma((df + 1) / 2) - std::lgamma(df / 2)) / std::sqrt(df * M_PI);
  auto pdf = [&](double x) { return c * std::pow(1 + x * x / df, -(df + 1) / 2); };
  const double a = 0.0, b = std::fabs(t);
  const int n = 20000;
  const double h = (b - a) / n;
  double s = pdf(a) + pdf(b);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * pdf(a + i * h);
  return 1.0 - 2.0 * s * h / 3.0;
}

// The three worked examples of Welch's test in the literature (Wikipedia, "Welch's t-test").
TEST(WelchTest, MatchesPublishedExamples) {
  struct Case {
    std::vector<double> a, b;
    double t, df, p;
  };
  const Case cases[] = {
      {{27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4},
       {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4},
       -2.46,
       24.99,
       0.021},
      {{17.2, 20.9, 22.6, 18.1, 21.7, 21.4, 23.5, 24.2, 14.7, 21.8},
       {21.5, 22.8, 21.0, 23.0, 21.6, 23.6, 22.5, 20.7, 23.4, 21.8,
        20.7, 21.7, 21.5, 22.5, 23.6, 21.5, 22.5, 23.5, 21.5, 21.8},
       -1.57,
       9.91,
       0.149},
      {{19.8, 20.4, 19.6, 17.8, 18.5, 18.9, 18.3, 18.9, 19.5, 22.0},
       {28.2, 26.6, 20.1, 23.3, 25.2, 22.1, 17.7, 27.6, 20.6, 13.7,
        23.2, 17.5, 20.6, 18.0, 23.9, 21.6, 24.3, 20.4, 23.9, 13.3},
       -2.22,
       24.52,
       0.036},
  };
  for (const Case& c : cases) {
    const WelchResult r = WelchTTest(Of(c.a), Of(c.b));
    EXPECT_NEAR(r.t, c.t, 0.006);
    EXPECT_NEAR(r.df, c.df, 0.01);
    EXPECT_NEAR(r.p, c.p, 0.0006);
  }
}

TEST(WelchTest, PValueAgreesWithNumericIntegrationOfTheTDensity) {
  const Moments a = Moments::FromParts(5, 10.0, 4 * 2.0);
  for (double shift : {0.1, 0.7, 1.5, 3.0, 6.0}) {
    const Moments b = Moments::FromParts(40, 10.0 + shift, 39 * 9.0);
    const WelchResult r = WelchTTest(a, b);
    EXPECT_NEAR(r.p, ReferenceP(r.t, r.df), 1e-7) << shift;
  }
}

TEST(WelchTest, IsSymmetricAndOneForEqualMeans) {
  const Moments a = Moments::FromParts(10, 3.0, 9.0);
  const Moments b = Moments::FromParts(30, 3.0, 90.0);
  EXPECT_DOUBLE_EQ(WelchTTest(a, b).p, 1.0);
  const Moments c = Moments::FromParts(30, 4.0, 90.0);
  EXPECT_DOUBLE_EQ(WelchTTest(a, c).p, WelchTTest(c, a).p);
}

TEST(WelchTest, ZeroVarianceSamplesAreEqualOnlyWithEqualMeans) {
  const Moments a = Moments::FromParts(3, 5.0, 0.0);
  EXPECT_EQ(WelchTTest(a, Moments::FromParts(4, 5.0, 0.0)).p, 1.0);
  EXPECT_EQ(WelchTTest(a, Moments::FromParts(4, 5.5, 0.0)).p, 0.0);
}

}  // namespace
}  // namespace a3p::core
