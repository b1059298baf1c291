// Duration shapes for the fidelity benchmark: each draws samples and knows its own truth (closed
// forms: Gaussian mixtures, lognormal, gamma, Weibull, shifted exponential and Pareto, uniform;
// rounded shapes from their exact probability mass function).
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace a3p::bench {

struct TruthFigures {
  double mean = 0.0;
  double var05 = 0.0;  // VaR at r = 0.05 (the 95 % quantile)
  double cvar(double r) const { return cvar_fn(r); }
  std::function<double(double)> cvar_fn;
};

struct Shape {
  std::string name;
  std::string kind;               // "gaussian", "failure", "skewed", "heavy", "bounded", "rounded",
                                  // "bimodal"
  double failure_fraction = 0.0;  // the designed failure mode's mass, 0 for none
  double failure_above = 0.0;     // durations above this are the failure mode's (when designed)
  int true_modes = 1;             // modes a person would count
  std::function<double(std::mt19937_64&)> sample;
  TruthFigures truth;
};

// The suite: the shapes real logs have (docs/learning.md, "On real logs"), several of each kind.
std::vector<Shape> Suite();

// Uniform in (0, 1) and standard normal from a mt19937_64, portable across standard libraries.
double Uniform01(std::mt19937_64& rng);
double StdNormal(std::mt19937_64& rng);

}  // namespace a3p::bench
