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
// Past this noncentrality the noncentral t's series does not converge; there the bound is all
// the sd's uncertainty (c s with s from its chi-square interval), the mean's a few % of it.
constexpr double kLargeNoncentrality = 20.0;

}  // namespace

Factors LocationScaleFactors(double c, double n, double level) {
  const double tail = 0.5 * (1.0 - level);
  const double nu = n - 1.0;
  if (n < kApproximateFrom && std::fabs(c) * std::sqrt(n) > kLargeNoncentrality) {
    const boost::math::chi_squared_distribution<double, NoPromotion> chi2(nu);
    const double small = std::sqrt(nu / boost::math::quantile(chi2, 1.0 - tail));
    const double large = std::sqrt(nu / boost::math::quantile(chi2, tail));
    return c > 0.0 ? Factors{c * small, c * large} : Factors{c * large, c * small};
  }
  if (n < kApproximateFrom) {
    const boost::math::non_central_t_distribution<double, NoPromotion> t(nu, -c * std::sqrt(n));
    return {-boost::math::quantile(t, 1.0 - tail) / std::sqrt(n),
            -boost::math::quantile(t, tail) / std::sqrt(n)};
  }
  const double z = boost::math::quantile(
      boost::math::normal_distribution<double, NoPromotion>(0.0, 1.0), 1.0 - tail);
  const double a = 1.0 - z * z / (2.0 * nu);
  const double b = c * c - z * z / n;
  const double root = std::sqrt(std::max(0.0, c * c - a * b));
  return {(c - root) / a, (c + root) / a};
}

}  // namespace a3p::core
