// Confidence bounds for theta = mu + c sigma, a figure of a location-scale shape (its mean plus c
// of its sds: a Gaussian's VaR_r has c = z_(1-r), its CVaR_r c = phi(z_(1-r)) / r), from the mean
// m and sd s of n samples.
//
// For normal samples the pivot sqrt(n) (m - theta) / s is noncentral t with n - 1 degrees of
// freedom and noncentrality -c sqrt(n), so the bounds are exact:
//
//   theta in [m + k_lo s, m + k_hi s],  k_lo = -t'_(1-a/2) / sqrt(n),  k_hi = -t'_(a/2) / sqrt(n).
//
// Unlike a symmetric interval these are skewed the right way for a tail figure from few samples
// (the sd may well be larger than seen), and the whole interval moves up with c: the bounds are
// increasing in c, so figures that are monotone in r have monotone bounds. From n = 10 the
// tolerance-factor approximation (normal approximation of m + k s, Natrella 1963),
//
//   k = (c -+ sqrt(c^2 - a b)) / a,   a = 1 - z^2 / (2 (n - 1)),  b = c^2 - z^2 / n,
//
// is within 1 % of the exact factors and ~100 times cheaper (the exact quantile costs 30-600 us).
#pragma once

namespace a3p::core {

struct Factors {
  double lo = 0.0;
  double hi = 0.0;
};

// REQUIRES: n >= 2, 0 < level < 1.
Factors LocationScaleFactors(double c, double n, double level);

}  // namespace a3p::core
