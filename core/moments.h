// Moments: the count, mean and sum of squared deviations (M2) of a stream of numbers.
//
// Add() is Welford's update (1962): numerically stable, one pass, O(1). Merge() is the exact
// pairwise combination of Chan, Golub and LeVeque (1979): merging the moments of two samples gives
// the moments of their union, up to rounding, so modes can be joined without keeping samples.
//
// Thread safety: a value type; not safe for concurrent mutation.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace a3p::core {

class Moments {
 public:
  Moments() = default;
  // REQUIRES: n >= 0, m2 >= 0; m2 == 0 when n <= 1.
  static Moments FromParts(std::int64_t n, double mean, double m2) {
    Moments m;
    m.n_ = n;
    m.mean_ = mean;
    m.m2_ = m2;
    return m;
  }
  static Moments Of(double x) { return FromParts(1, x, 0.0); }

  void Add(double x) {
    ++n_;
    const double delta = x - mean_;
    mean_ += delta / static_cast<double>(n_);
    m2_ += delta * (x - mean_);
  }

  void Merge(const Moments& o) {
    if (o.n_ == 0) return;
    if (n_ == 0) {
      *this = o;
      return;
    }
    const double na = static_cast<double>(n_);
    const double nb = static_cast<double>(o.n_);
    const double n = na + nb;
    const double delta = o.mean_ - mean_;
    mean_ += delta * (nb / n);
    m2_ += o.m2_ + delta * delta * (na * nb / n);
    n_ += o.n_;
  }

  // The moments of a sample with a sub-sample removed (Chan's merge, reversed).
  static Moments Without(const Moments& all, const Moments& part) {
    const std::int64_t n = all.n() - part.n();
    if (part.n() == 0 || n <= 0) return n <= 0 ? Moments() : all;
    const double na = static_cast<double>(n);
    const double nb = static_cast<double>(part.n());
    const double mean = (all.mean() * (na + nb) - part.mean() * nb) / na;
    const double d = part.mean() - mean;
    const double m2 = std::max(0.0, all.m2() - part.m2() - d * d * na * nb / (na + nb));
    return Moments::FromParts(n, mean, n <= 1 ? 0.0 : m2);
  }

  static Moments Merged(Moments a, const Moments& b) {
    a.Merge(b);
    return a;
  }

  std::int64_t n() const { return n_; }
  double mean() const { return mean_; }
  double m2() const { return m2_; }
  // Unbiased sample variance M2 / (n - 1); 0 below two samples.
  double variance() const { return n_ < 2 ? 0.0 : m2_ / static_cast<double>(n_ - 1); }
  // Maximum-likelihood variance M2 / n; 0 for an empty sample.
  double population_variance() const { return n_ < 1 ? 0.0 : m2_ / static_cast<double>(n_); }
  double sd() const { return std::sqrt(variance()); }

  friend bool operator==(const Moments&, const Moments&) = default;

 private:
  std::int64_t n_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;
};

}  // namespace a3p::core
