// The measurements of bench/fidelity: a shape's samples learned as the daemon learns them, the
// empirical figures of the same samples, the intervals' coverage and the drift checks.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "bench/shapes.h"
#include "core/policy.h"
#include "core/table.h"

namespace a3p::bench {

inline constexpr double kRisks[] = {1.0, 0.2, 0.05, 0.01};

// The targets of docs/learning.md ("On real logs") on |model - empirical| / empirical.
struct FidelityLimits {
  double mean = 0.01, cvar02 = 0.03, cvar005 = 0.03, var005 = 0.04, cvar001 = 0.05;
};

struct Empirical {
  double mean = 0, var05 = 0;
  double cvar[4] = {};  // at kRisks
};

// VaR_r: the smallest x with F_n(x) >= 1 - r; CVaR_r = VaR + E[(X - VaR)+] / r
// (Rockafellar-Uryasev), the definition the risk engine uses for continuous mixtures.
Empirical EmpiricalOf(std::vector<double> xs);

struct Answer {
  core::PolicyResult at[4];  // at kRisks
  int confirmed_modes = 0;
};

// A one-step task ("step", approach "a") that learned xs, in order.
core::Table Learn(const std::vector<double>& xs, std::vector<core::Event>* events = nullptr);
Answer AnswerOf(const core::Table& table);
std::vector<double> Draw(const Shape& s, std::int64_t n, std::uint64_t seed);
double Rel(double model, double reference);

// The 95 % intervals against the truth over `runs` seeded runs; adds failed checks to *failures.
nlohmann::ordered_json CoverageChecks(const std::vector<Shape>& suite, int runs, int* failures);
// The same where the tail is thin (r down to 1e-4, N from 20), on closed-form shapes and the
// corridor's whole task (bench/fidelity_thin.cc).
nlohmann::ordered_json ThinTailChecks(const std::vector<Shape>& suite, int runs, int* failures);
// docs/learning.md's drift case (the r = 1 decision must move within 200 new samples) and
// `stationary` samples of every shape with no drift event.
nlohmann::ordered_json DriftChecks(const std::vector<Shape>& suite, std::int64_t stationary,
                                   int* failures);

}  // namespace a3p::bench
