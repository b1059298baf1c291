// Welch's unequal-variance t-test on two samples given by their moments.
//
// Boost's two_sample_t_test assumes equal variances (the pooled test); the paper's modes have very
// different spreads, so the statistic and the Welch-Satterthwaite degrees of freedom are built here
// and only the Student t distribution comes from Boost.Math.
#pragma once

#include "core/moments.h"

namespace a3p::core {

struct WelchResult {
  double t = 0.0;   // (mean_a - mean_b) / standard error
  double df = 0.0;  // Welch-Satterthwaite degrees of freedom
  double p = 1.0;   // two-sided p-value
};

// REQUIRES: a.n() >= 2 and b.n() >= 2.
// Two samples with zero variance each: p = 1 when the means are equal, else 0.
WelchResult WelchTTest(const Moments& a, const Moments& b);

}  // namespace a3p::core
