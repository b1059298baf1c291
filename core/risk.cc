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

// Phi(z) = erfc(-z / sqrt 2) / 2, the formula Boost's normal CDF uses; the C library's erfc is
// as accurate (within an ulp or two) and twice as fast, and the CDF is most of a policy query.
double Phi(double z) { return 0.5 * std::erfc(-std::clamp(z, -40.0, 40.0) * M_SQRT1_2); }
double PhiBar(double z) { return 0.5 * std::erfc(std::clamp(z, -40.0, 40.0) * M_SQRT1_2); }
double phi(double z) {
  constexpr double kInvSqrt2Pi = 0.398942280401432677939946059934;
  return std::fabs(z) > 40.0 ? 0.0 : kInvSqrt2Pi * std::exp(-0.5 * z * z);
}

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

namespace {

// Where the p-quantile should be if the components did not overlap: in the component where the
// weight below it, in order of the means, reaches p, at that component's own quantile. Newton's
// method starts there: from the mixture's moments it would start in the gap between a main mode
// and a distant failure mode, where the density is 1e-100. O(n^2), so for small mixtures only;
// past kGuessComponents the Gaussian with the mixture's mean and variance.
constexpr std::size_t kGuessComponents = 32;

double FirstGuess(std::span<const Component> mix, double p, double zp) {
  const double want = p * TotalWeight(mix);
  for (std::size_t k = 0; k < mix.size() && mix.size() <= kGuessComponents; ++k) {
    const Component& c = mix[k];
    if (!(c.weight > 0.0)) continue;
    double below = 0.0;  // the weight before k, ties of means in index order
    for (std::size_t i = 0; i < mix.size(); ++i) {
      if (mix[i].mean < c.mean || (mix[i].mean == c.mean && i < k)) below += mix[i].weight;
    }
    const double local = (want - below) / c.weight;
    if (local > 0.0 && local < 1.0) {
      return c.mean + boost::math::quantile(kStdNormal, local) * Sd(c);
    }
  }
  return MixtureMean(mix) + zp * std::sqrt(MixtureVariance(mix));
}

}  // namespace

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
  // Solved on the tail's side of the median: the mass beyond t (1 - F above the median, F below)
  // against its goal, so a quantile at 1 - 1e-4 is found from a mass of 1e-4 held to full
  // precision, not from the difference of two numbers near 1.
  const bool upper = p >= 0.5;
  const double goal = upper ? 1.0 - target : target;
  const double total = TotalWeight(mix);
  // The tail mass beyond t and the density at t, in one pass over the components.
  const auto tail = [&](double t) {
    double mass = 0.0;
    double density = 0.0;
    for (const Component& c : mix) {
      const double sd = Sd(c);
      const double z = (t - c.mean) / sd;
      mass += c.weight * (upper ? PhiBar(z) : Phi(z));
      density += c.weight * phi(z) / sd;
    }
    return std::pair{mass / total, density / total};
  };
  // Negative below the root, positive above, as F(t) - target is.
  const auto below = [&](double mass) { return upper ? goal - mass : mass - goal; };
  // Newton's method on log(mass) - log(goal), from FirstGuess: near-linear in t for Gaussian
  // tails (log-concave), so it converges in 2-3 steps where Newton on F itself overshoots by
  // orders of magnitude in a flat tail. Every evaluation narrows the bracket (F(lo) <= p <= F(hi):
  // F is a convex combination of the components' CDFs); a step that leaves it (F flat between
  // modes, a near-atom's jump) halves it instead; after 8 steps TOMS 748 takes what is left, as
  // it took the whole bracket before. Both stop at 48 bits. (Near p = 1 the root is now found
  // more exactly: F - p near 1 lost ~1e-16 / density to rounding, the tail mass does not.)
  constexpr double kTolerance = 0x1p-47;  // eps_tolerance(48): |a - b| <= 2^(1-48) min(|a|, |b|)
  double flo = std::numeric_limits<double>::quiet_NaN();
  double fhi = flo;
  double t = FirstGuess(mix, p, zp);
  if (!(t > lo && t < hi)) t = 0.5 * (lo + hi);
  for (int i = 0; i < 8; ++i) {
    const auto [mass, density] = tail(t);
    const double ft = below(mass);
    if (ft == 0.0) return t;
    (ft < 0.0 ? lo : hi) = t;
    (ft < 0.0 ? flo : fhi) = ft;
    if (!(mass > 0.0 && density > 0.0)) {
      t = 0.5 * (lo + hi);
      continue;
    }
    const double step = (std::log(mass) - std::log(goal)) * mass / density;
    const double next = upper ? t + step : t - step;
    if (std::fabs(next - t) <= kTolerance * std::min(std::fabs(next), std::fabs(t))) return next;
    t = next > lo && next < hi ? next : 0.5 * (lo + hi);
  }
  if (std::isnan(flo)) flo = below(tail(lo).first);
  if (std::isnan(fhi)) fhi = below(tail(hi).first);
  if (flo >= 0.0) return lo;
  if (fhi <= 0.0) return hi;
  std::uintmax_t iterations = 100;
  const auto [a, b] = boost::math::tools::toms748_solve(
      [&](double x) { return below(tail(x).first); }, lo, hi, flo, fhi,
      boost::math::tools::eps_tolerance<double>(48), iterations);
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
