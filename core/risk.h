// Risk of a Gaussian mixture: expected time, VaR, CVaR, deadline and outlier probabilities
// (docs/contract.md §3).
//
// The remaining time T of a task is a mixture {(w_i, m_i, s_i)}. At risk level r (a tail
// fraction, clamped to [1e-4, 1]):
//
//   var_r   the time exceeded with probability r: F(var_r) = 1 - r, F = sum_i w_i Phi(z_i(t)),
//           found between the components' own (1 - r)-quantiles, which bracket it because F is
//           a convex combination of their CDFs, by Newton's method on the log of the tail mass
//           (TOMS 748 where Newton's steps do not converge), to 48 bits;
//   cvar_r  E[T | T >= var_r], the mean of the worst r fraction, computed as Rockafellar and
//           Uryasev's var_r + E[(T - var_r)+] / r (the same for continuous mixtures, and right
//           for atoms too). For one Gaussian,
//             E[T 1{T >= v}] = integral_v^inf t phi((t - m)/s)/s dt = m (1 - Phi(z)) + s phi(z),
//           z = (v - m)/s (substitute t = m + s u; the integral of u phi(u) from z is phi(z)).
//           Summing over components and dividing by P(T >= v) = r:
//             cvar_r = sum_i w_i [m_i (1 - Phi(z_i)) + s_i phi(z_i)] / r.
//           r = 1 is the whole distribution: cvar = expected time (risk-neutral, what Q-learning
//           optimises); there var is reported as the 1e-4 quantile, the lowest the clamp allows.
//
// Components with sd 0 (a mode of identical durations) are treated as having a sd of 1e-12 of
// their mean: a step in the CDF, exactly as far as double precision can tell.
#pragma once

#include <optional>
#include <span>
#include <utility>
#include <vector>

namespace a3p::core {

inline constexpr double kMinRisk = 1e-4;

struct Component {
  double weight = 0.0;
  double mean = 0.0;
  double sd = 0.0;
  bool outlier = false;  // passes through at least one outlier mode
  friend bool operator==(const Component&, const Component&) = default;
};

struct RiskFigures {
  double expected_time = 0.0;
  double var = 0.0;
  double cvar = 0.0;
  double outlier_probability = 0.0;
  std::optional<double> deadline_probability;
};

// REQUIRES for all: weights >= 0 summing to ~1 (they are renormalised), not empty.
double MixtureMean(std::span<const Component> mix);
double MixtureVariance(std::span<const Component> mix);
double MixtureCdf(std::span<const Component> mix, double t);
// The p-quantile. REQUIRES: 0 < p < 1.
double MixtureQuantile(std::span<const Component> mix, double p);
// E[T; T >= v] = sum_i w_i [m_i (1 - Phi(z_i)) + s_i phi(z_i)].
double MixturePartialTailMean(std::span<const Component> mix, double v);
// (E[(T - v)+], E[(T - v)+^2]): per component, with a = (v - m)/s,
//   E[(X - v)+] = s (phi(a) - a PhiBar(a)),  E[(X - v)+^2] = s^2 ((1 + a^2) PhiBar(a) - a phi(a)).
std::pair<double, double> MixtureExcessMoments(std::span<const Component> mix, double v);
RiskFigures Figures(std::span<const Component> mix, double risk,
                    std::optional<double> deadline = std::nullopt);
double ClampRisk(double risk);

}  // namespace a3p::core
