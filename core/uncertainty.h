// How sure the figures are: 95 % intervals on a policy's expected time, CVaR and outlier
// probability, from the sample counts behind each duration mixture (docs/learning.md, "How sure").
//
// The remaining time T under a policy sums the durations of the states it visits. With v_s the
// expected number of visits of state s (from the linear system v = e_from + P^T v) and sigma_s^2,
// n_s the variance and sample count of the chosen approach's durations there, the delta method
// gives the variance of the estimated expected time,
//
//   Var(E^) = sum_s v_s^2 sigma_s^2 / n_s,
//
// and an effective sample size n_eff = Var(T) / Var(E^) (n for a one-step task). The intervals:
//
//   expected_time         E^ +- t(n_eff - 1) sqrt(Var(E^));
//   cvar_r                cvar^ +- t(r n_eff - 1) sqrt(Var((T - var_r)+) / (r^2 n_eff)), the
//                         influence function of CVaR (Rockafellar-Uryasev); r n_eff is the number
//                         of samples the tail rests on, so a tail of few samples gets a wide one
//                         (for a remaining time that is one Gaussian, the closed form's own
//                         variance, Var(E^) (1 + c^2 / 2) with c = phi(z_r) / r);
//   outlier_probability   Jeffreys' interval, Beta(k + 1/2, m - k + 1/2) quantiles, with
//                         m = 1 / sum_s v_s^2 / n_s and k = p^ m (for one step: k failures in n).
//
// With a failure mode the first two are widened to hold the figures with the outlier mass at
// either end of its interval: a rare mode makes the estimates skewed (few failures seen give a
// low mean and a small sd together), which a symmetric interval alone misses.
//
// Limits, stated: transition probabilities are taken as known, and a CVaR interval on a tail of
// very few samples (r n_eff < 10) cannot see what lies beyond the largest duration so far.
#pragma once

#include "core/task_model.h"

namespace a3p::core {

struct Interval {
  double lo = 0.0;
  double hi = 0.0;
};

struct FigureIntervals {
  double level = 0.95;
  double effective_n = 0.0;  // n_eff above
  Interval expected_time;
  Interval cvar;
  Interval outlier_probability;
};

// REQUIRES: `distribution` is RemainingTime(model, policy, from), `figures` its Figures at `risk`.
FigureIntervals Intervals(const TaskModel& model, const Policy& policy, int from,
                          const Distribution& distribution, const RiskFigures& figures, double risk,
                          double level = 0.95);

}  // namespace a3p::core
