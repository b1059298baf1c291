#include "core/risk.h"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/tools/roots.hpp>
#include <cmath>
#include <cstdint>
#include <limits>

namespace a3p::core {
namespace {

// Boost promotes double arithmetic to long double by default; for a CDF evaluated thousands of
// times per policy query that costs ~4x, and double precision is all the figures carry.
using NoPromotion = boost::math::policies::policy<boost::math::policies::promote_double<false>>;
const boost::math::normal_distribution<double, NoPromotion> kStdNormal(0.0, 1.0);

double Sd(const Component& c) { return std::max(c.sd, 1e-12 * std::max(1.0, std::fabs(c.mean))); }

double TotalWeight(std::span<const Component> mix) {
  double w = 0.0;
  for (const Component& c : mix) w += c.weight;
  return w;
}

double Phi(double z) { return boost::math::cdf(kStdNormal, std::clamp(z, -40.0, 40.0)); }
double PhiBar(double z) {
  return boost::math::cdf(boost::math::complement(kStdNormal, std::clamp(z, -40.0, 40.0)));
}
double phi(double z) { return std::fabs(z) > 40.0 ? 0.0 : boost::math::pdf(kStdNormal, z); }

}  // namespace

double ClampRisk(double risk) { return std::clamp(risk, kMinRisk, 1.0); }

double MixtureMean(std::span<const Component> mix) {
  double s = 0.0;
  for (const Component& c : mix) s += c.weight * c.mean;
  return s / TotalWeight(mix);
}

double MixtureVariance(std::span<const Component> mix) {
  const double m = MixtureMean(mix);
  double s = 0.0;
  for (const Component& c : mix) s += c.weight * (c.sd * c.sd + (c.mean - m) * (c.mean - m));
  return s / TotalWeight(mix);
}

double MixtureCdf(std::span<const Component> mix, double t) {
  double s = 0.0;
  for (const Component& c : mix) s += c.weight * Phi((t - c.mean) / Sd(c));
  return s / TotalWeight(mix);
}

double MixtureQuantile(std::span<const Component> mix, double p) {
  const double zp = boost::math::quantile(kStdNormal, p);
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (const Component& c : mix) {
    if (c.weight <= 0.0) continue;
    lo = std::min(lo, c.mean + zp * Sd(c));
    hi = std::max(hi, c.mean + zp * Sd(c));
  }
  if (!(hi > lo)) return lo;
  // The lower quantile, the smallest t with F(t) >= p: aiming just below p puts the root on the
  // left end of a flat stretch of F at p (an atom's jump reaching p exactly) instead of anywhere
  // on it, and moves a continuous quantile by 1e-12 / density.
  const double target = p - 1e-12;
  auto f = [&](double t) { return MixtureCdf(mix, t) - target; };
  const double flo = f(lo);
  const double fhi = f(hi);
  if (flo >= 0.0) return lo;
  if (fhi <= 0.0) return hi;
  std::uintmax_t iterations = 100;
  const auto [a, b] = boost::math::tools::toms748_solve(
      f, lo, hi, flo, fhi, boost::math::tools::eps_tolerance<double>(48), iterations);
  return 0.5 * (a + b);
}

double MixturePartialTailMean(std::span<const Component> mix, double v) {
  double s = 0.0;
  for (const Component& c : mix) {
    const double sd = Sd(c);
    const double z = (v - c.mean) / sd;
    s += c.weight * (c.mean * PhiBar(z) + sd * phi(z));
  }
  return s / TotalWeight(mix);
}

std::pair<double, double> MixtureExcessMoments(std::span<const Component> mix, double v) {
  double e1 = 0.0;
  double e2 = 0.0;
  for (const Component& c : mix) {
    const double sd = Sd(c);
    const double a = (v - c.mean) / sd;
    const double tail = PhiBar(a);
    const double dens = phi(a);
    e1 += c.weight * sd * (dens - a * tail);
    e2 += c.weight * sd * sd * ((1.0 + a * a) * tail - a * dens);
  }
  const double total = TotalWeight(mix);
  return {std::max(0.0, e1 / total), std::max(0.0, e2 / total)};
}

RiskFigures Figures(std::span<const Component> mix, double risk, std::optional<double> deadline) {
  RiskFigures f;
  const double r = ClampRisk(risk);
  f.expected_time = MixtureMean(mix);
  const double total = TotalWeight(mix);
  for (const Component& c : mix) f.outlier_probability += c.outlier ? c.weight / total : 0.0;
  if (r >= 1.0) {
    // The lowest quantile the clamp allows; a Gaussian piece's left tail may reach below 0 there,
    // a duration cannot.
    f.var = std::max(0.0, MixtureQuantile(mix, kMinRisk));
    f.cvar = f.expected_time;
  } else {
    const double var = MixtureQuantile(mix, 1.0 - r);
    // Rockafellar-Uryasev: cvar = var + E[(T - var)+] / r. For a continuous mixture this is
    // E[T | T >= var]; unlike a tail mean divided by the mass above var, it stays right when var
    // sits on an atom (a point mass: durations that happened), whichever side of it the root
    // lands on.
    f.cvar = std::max(var + MixtureExcessMoments(mix, var).first / r, var);
    f.var = std::max(0.0, var);  // a wide Gaussian's low quantile may be below 0; a duration not
  }
  if (deadline) f.deadline_probability = MixtureCdf(mix, *deadline);
  return f;
}

}  // namespace a3p::core
