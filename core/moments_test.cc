#include "core/moments.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "a3p/random.h"
#include "a3p/testing/statistics.h"

namespace a3p::core {
namespace {

struct TwoPass {
  double mean = 0, m2 = 0;
};

TwoPass Exact(const std::vector<double>& xs, std::size_t lo, std::size_t hi) {
  TwoPass t;
  for (std::size_t i = lo; i < hi; ++i) t.mean += xs[i];
  t.mean /= static_cast<double>(hi - lo);
  for (std::size_t i = lo; i < hi; ++i) t.m2 += (xs[i] - t.mean) * (xs[i] - t.mean);
  return t;
}

std::vector<double> Sample(std::size_t n, double mean, double sd, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<double> xs(n);
  for (double& x : xs) x = rng.Normal(mean, sd);
  return xs;
}

TEST(MomentsTest, WelfordMatchesTwoPassComputation) {
  // Large offset, small spread: where the naive sum-of-squares formula loses all its digits.
  const std::vector<double> xs = Sample(100000, 1e6, 0.5, 1);
  Moments m;
  for (double x : xs) m.Add(x);
  const TwoPass t = Exact(xs, 0, xs.size());
  EXPECT_EQ(m.n(), 100000);
  EXPECT_NEAR(m.mean(), t.mean, 1e-9 * 1e6);
  EXPECT_NEAR(m.m2(), t.m2, 1e-8 * t.m2);
  // The sample sd of 100,000 normals has a standard error of 0.5 / sqrt(2 n) = 0.0011; failure
  // budget 1e-6 (z = 4.9).
  EXPECT_NEAR(m.sd(), 0.5, testing::ZBound(1e-6, 1) * 0.5 / std::sqrt(2.0 * 100000));
}

TEST(MomentsTest, MergeOfTwoSamplesEqualsMomentsOfTheirUnion) {
  const std::vector<double> xs = Sample(5000, 240.0, 10.0, 2);
  for (std::size_t cut : {1u, 2u, 17u, 2500u, 4999u}) {
    Moments a, b;
    for (std::size_t i = 0; i < cut; ++i) a.Add(xs[i]);
    for (std::size_t i = cut; i < xs.size(); ++i) b.Add(xs[i]);
    const Moments ab = Moments::Merged(a, b);
    const TwoPass t = Exact(xs, 0, xs.size());
    EXPECT_EQ(ab.n(), 5000);
    EXPECT_NEAR(ab.mean(), t.mean, 1e-12 * 240.0) << cut;
    EXPECT_NEAR(ab.m2(), t.m2, 1e-10 * t.m2) << cut;
  }
}

TEST(MomentsTest, MergeWithEmptyIsIdentity) {
  Moments a;
  a.Add(3.0);
  a.Add(5.0);
  EXPECT_EQ(Moments::Merged(a, Moments()), a);
  EXPECT_EQ(Moments::Merged(Moments(), a), a);
}

TEST(MomentsTest, WithoutUndoesMerge) {
  const std::vector<double> xs{3.0, 5.5, 7.0, 11.0, 2.0, 8.5};
  Moments all, head, tail;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    all.Add(xs[i]);
    (i < 2 ? head : tail).Add(xs[i]);
  }
  const Moments rest = Moments::Without(all, head);
  EXPECT_EQ(rest.n(), tail.n());
  EXPECT_NEAR(rest.mean(), tail.mean(), 1e-12);
  EXPECT_NEAR(rest.m2(), tail.m2(), 1e-9);
  EXPECT_EQ(Moments::Without(all, all).n(), 0);
  EXPECT_EQ(Moments::Without(all, Moments()), all);
}

TEST(MomentsTest, VarianceIsZeroBelowTwoSamples) {
  Moments m;
  EXPECT_EQ(m.variance(), 0.0);
  m.Add(7.0);
  EXPECT_EQ(m.variance(), 0.0);
  EXPECT_EQ(m.population_variance(), 0.0);
  m.Add(9.0);
  EXPECT_DOUBLE_EQ(m.variance(), 2.0);
  EXPECT_DOUBLE_EQ(m.population_variance(), 1.0);
}

}  // namespace
}  // namespace a3p::core
