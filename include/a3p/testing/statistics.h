// Tolerances of the seeded statistical tests, derived from a stated failure budget, as abseil's
// distribution tests do: a test names the probability it may fail by chance when its code is
// right (its budget, for a seed drawn at random), and each of its k checks gets its share, so the
// bound of each check comes from the budget instead of a round number of standard errors.
//
//   two-sided z-test of a mean or a frequency:   |estimate - truth| <= ZBound(budget, k) * se
//   chi-square goodness of fit with d degrees:   statistic <= ChiSquareBound(budget, k, d)
//
// The seeds stay fixed (a run is repeatable); the budget says how lucky that fixed seed must be
// for a right implementation to fail, and so how wrong an implementation must be to pass.
#pragma once

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>

namespace a3p::testing {

// The z a two-sided check may allow when `checks` such checks share `budget` (Bonferroni).
inline double ZBound(double budget, int checks) {
  const double per_check = budget / static_cast<double>(checks);
  return boost::math::quantile(boost::math::complement(boost::math::normal(), per_check / 2.0));
}

// The chi-square statistic a goodness-of-fit check with `dof` degrees of freedom may allow when
// `checks` such checks share `budget`.
inline double ChiSquareBound(double budget, int checks, double dof) {
  const double per_check = budget / static_cast<double>(checks);
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared(dof), per_check));
}

}  // namespace a3p::testing
