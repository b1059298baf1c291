#include "core/welch.h"

#include <boost/math/distributions/students_t.hpp>
#include <cmath>

namespace a3p::core {

WelchResult WelchTTest(const Moments& a, const Moments& b) {
  WelchResult r;
  const double va = a.variance() / static_cast<double>(a.n());
  const double vb = b.variance() / static_cast<double>(b.n());
  const double se2 = va + vb;
  const double diff = a.mean() - b.mean();
  if (!(se2 > 0.0)) {
    r.t = diff == 0.0 ? 0.0 : std::copysign(INFINITY, diff);
    r.df = static_cast<double>(a.n() + b.n() - 2);
    r.p = diff == 0.0 ? 1.0 : 0.0;
    return r;
  }
  r.t = diff / std::sqrt(se2);
  const double den =
      va * va / static_cast<double>(a.n() - 1) + vb * vb / static_cast<double>(b.n() - 1);
  r.df = den > 0.0 ? se2 * se2 / den : static_cast<double>(a.n() + b.n() - 2);
  const boost::math::students_t dist(r.df);
  r.p = 2.0 * boost::math::cdf(boost::math::complement(dist, std::fabs(r.t)));
  if (r.p > 1.0) r.p = 1.0;
  return r;
}

}  // namespace a3p::core
