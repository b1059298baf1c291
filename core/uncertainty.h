// How sure the figures are: 95 % intervals on a policy's expected time, VaR, CVaR and outlier
// probability, from the sample counts behind each duration mixture, and whether its tail figures
// reach beyond what was seen (docs/learning.md, "How sure").
//
// Samples. With v_s the expected number of visits of state s (v = e_from + P^T v over the
// policy's approaches) and n_s, s_s^2 the count and sample variance of the chosen approach's
// durations there, floored at (cv mean_s)^2 with cv the robust learner's prior spread (so a
// handful of equal durations is not certainty), the delta method gives
//
//   Var(E^) = sum_s v_s^2 s_s^2 / n_s,    n_eff = Var(T) / Var(E^)    (n for a one-step task).
//
// A state on the policy with fewer than 2 durations has shown no spread at all: then there is no
// time interval (NaN bounds) and `unknown` names the state.
//
//   expected_time  E^ +- t(n_eff - 1) sqrt(Var(E^)).
//   VaR_r, CVaR_r  one Gaussian (the learner answered with its closed form): the exact
//                  location-scale bounds of m + c s (core/location_scale.h), c = z_(1-r) for VaR,
//                  phi(z_(1-r)) / r for CVaR. Otherwise, where the worst r fraction holds at
//                  least kTailSamples (10) samples, r >= r0 = 10 / n_eff: VaR by the
//                  order-statistic interval read on the mixture's quantile function,
//                  Q(1 - r -+ z sqrt(r (1 - r) / n_eff)); CVaR by its influence function
//                  (Rockafellar-Uryasev: the tail's r n_eff samples, t quantiles) on a grid of r,
//                  upper bounds raised to the largest at a larger r and lower bounds lowered to
//                  the smallest at a smaller r (monotone where the tail changes mode), read
//                  between grid points log-linearly. Thinner tails (r < r0) are carried from
//                  r0: the bounds at r0 move by as much as the location-scale bounds of a part
//                  move from c(r0) to c'(r) = max(c(r), c(r0) + g(r) - g(r0)), g the Gaussian's
//                  c at the part's own level r / weight — beyond what was seen the tail is taken
//                  to be at least as heavy as a Gaussian's. The part is the whole mixture and,
//                  with a failure mode, also the failure components on their own (their mean,
//                  sd and n_eff times their weight: a failure seen 6 times is known as well as 6
//                  samples make it), the union of the two taken. (The influence function there
//                  rests on less than 10 samples: t quantiles with df < 9 and a tail variance of
//                  a few points, width 0 for one.)
//   outlier_probability  Jeffreys' interval, Beta(k + 1/2, m - k + 1/2) quantiles, with
//                  m = 1 / sum_s v_s^2 / n_s and k = p^ m (for one step: k failures in n).
//
// With a failure mode the time intervals also hold the figures with the outlier mass at either
// end of its interval (few failures seen give a low mean *and* a small sd together, which a
// symmetric interval misses). Then CVaR's bounds are raised to VaR's and its lower bound to the
// mean's (a CVaR is never below either), every interval holds its figure, none goes below 0.
// Each step is monotone in r, so VaR's and CVaR's bounds do not increase with r.
//
// `extrapolated`: the figure is the model's tail rather than something seen — the worst r
// fraction holds less than one sample (r n_eff < 1), or VaR_r lies beyond `largest_observed`,
// the longest one pass through the policy's states has been seen to take (each state's longest
// duration, on the longest path; their sum when the policy can loop).
//
// Limits, stated: transition probabilities are taken as known; a failure mode no sample has
// shown is not in the model, so nothing holds its tail; the thin-tail bounds assume the unseen
// tail is no lighter than a Gaussian's past the last 10 samples — a heavier one (lognormal,
// Pareto) is under-covered there (docs/learning.md has the measured coverage).
#pragma once

#include <limits>
#include <string>

#include "core/task_model.h"

namespace a3p::core {

// Samples the worst r fraction must hold for the tail's own interval (influence function,
// order statistics) to be used; thinner tails are carried from there.
inline constexpr double kTailSamples = 10.0;

struct Interval {
  double lo = 0.0;
  double hi = 0.0;
  bool known() const { return lo == lo && hi == hi; }  // NaN: no interval
};

struct FigureIntervals {
  double level = 0.95;
  double effective_n = 0.0;  // n_eff above
  Interval expected_time;
  Interval var;
  Interval cvar;
  Interval outlier_probability;
  bool extrapolated = false;
  double largest_observed = std::numeric_limits<double>::infinity();  // infinite: not learned
  std::string unknown;  // why there is no time interval ("STATE: 1 duration, ..."), or empty
};

// REQUIRES: `distribution` is RemainingTime(model, policy, from), `figures` its Figures at `risk`.
FigureIntervals Intervals(const TaskModel& model, const Policy& policy, int from,
                          const Distribution& distribution, const RiskFigures& figures, double risk,
                          double level = 0.95);

}  // namespace a3p::core
