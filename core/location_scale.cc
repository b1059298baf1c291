#include "core/location_scale.h"

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/non_central_t.hpp>
#include <boost/math/distributions/normal.hpp>
#include <cmath>

namespace a3p::core {
namespace {

using NoPromotion = boost::math::policies::policy<boost::math::policies::promote_double<false>>;

// Below this many samples the approximation drifts from the exact factors by more than 1 %.
constexpr double kApproximateFrom = 10.0;
// Past this noncentrality the noncentral t's series does not converge; there the bounds grow
// with c as the sd's chi-square interval makes them (the mean's share is fixed by then).
constexpr double kLargeNoncentrality = 20.0;

// The exact factors from the noncentral t.
Factors Exact(double c, double n, double tail) {
  const boost::math::non_central_t_distribution<double, NoPromotion> t(n - 1.0, -c * std::sqrt(n));
  return {-boost::math::quantile(t, 1.0 - tail) / std::sqrt(n),
          -boost::math::quantile(t, tail) / std::sqrt(n)};
}

}  // namespace

Factors LocationScaleFactors(double c, double n, double level) {
  const double tail = 0.5 * (1.0 - level);
  const double nu = n - 1.0;
  if (n < kApproximateFrom && std::fabs(c) * std::sqrt(n) > kLargeNoncentrality) {
    // Continued from the exact factors at the threshold with the sd's slopes: continuous and
    // increasing in c.
    const double edge = std::copysign(kLargeNoncentrality / std::sqrt(n), c);
    const Factors at = Exact(edge, n, tail);
    const boost::math::chi_squared_distribution<double, NoPromotion> chi2(nu);
    const double small = std::sqrt(nu / boost::math::quantile(chi2, 1.0 - tail));
    const double large = std::sqrt(nu / boost::math::quantile(chi2, tail));
    const double d = c - edge;
    return c > 0.0 ? Factors{at.lo + d * small, at.hi + d * large}
                   : Factors{at.lo + d * large, at.hi + d * small};
  }
  if (n < kApproximateFrom) return Exact(c, n, tail);
  const double z = boost::math::quantile(
      boost::math::normal_distribution<double, NoPromotion>(0.0, 1.0), 1.0 - tail);
  const double a = 1.0 - z * z / (2.0 * nu);
  const double b = c * c - z * z / n;
  const double root = std::sqrt(std::max(0.0, c * c - a * b));
  return {(c - root) / a, (c + root) / a};
}

}  // namespace a3p::core
