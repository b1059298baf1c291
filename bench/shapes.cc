#include "bench/shapes.h"

#include <boost/math/distributions/gamma.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/special_functions/gamma.hpp>
#include <cmath>
#include <map>

#include "core/risk.h"

namespace a3p::bench {
namespace {

const boost::math::normal_distribution<double> kN01;

TruthFigures MixtureTruth(std::vector<core::Component> mix) {
  TruthFigures t;
  t.mean = core::MixtureMean(mix);
  t.var05 = core::MixtureQuantile(mix, 0.95);
  t.cvar_fn = [mix](double r) { return core::Figures(mix, r).cvar; };
  return t;
}

std::function<double(std::mt19937_64&)> MixtureSampler(std::vector<core::Component> mix) {
  return [mix](std::mt19937_64& rng) {
    double u = Uniform01(rng);
    std::size_t k = mix.size() - 1;
    for (std::size_t i = 0; i < mix.size(); ++i) {
      if (u < mix[i].weight) {
        k = i;
        break;
      }
      u -= mix[i].weight;
    }
    for (;;) {
      const double x = mix[k].mean + mix[k].sd * StdNormal(rng);
      if (x > 0) return x;
    }
  };
}

// Truth of a distribution given its quantile function and E[X; X > v].
TruthFigures QuantileTruth(double mean, std::function<double(double)> quantile,
                           std::function<double(double)> upper_partial_mean) {
  TruthFigures t;
  t.mean = mean;
  t.var05 = quantile(0.95);
  t.cvar_fn = [=](double r) { return r >= 1.0 ? mean : upper_partial_mean(quantile(1 - r)) / r; };
  return t;
}

// A shape rounded to `step`: the truth is the exact pmf over the bins of N(m, s).
Shape Rounded(const std::string& name, double m, double s, double step) {
  std::map<double, double> pmf;
  for (double k = std::floor((m - 10 * s) / step); k * step <= m + 10 * s; k += 1) {
    const double x = k * step;
    const double p = boost::math::cdf(kN01, (x + step / 2 - m) / s) -
                     boost::math::cdf(kN01, (x - step / 2 - m) / s);
    if (p > 0 && x > 0) pmf[x] += p;
  }
  TruthFigures t;
  for (const auto& [x, p] : pmf) t.mean += x * p;
  auto quantile = [pmf](double q) {
    double c = 0;
    for (const auto& [x, p] : pmf) {
      c += p;
      if (c >= q - 1e-12) return x;
    }
    return pmf.rbegin()->first;
  };
  t.var05 = quantile(0.95);
  t.cvar_fn = [pmf, quantile, mean = t.mean](double r) {
    if (r >= 1.0) return mean;
    const double v = quantile(1 - r);
    double excess = 0;
    for (const auto& [x, p] : pmf) excess += x > v ? (x - v) * p : 0.0;
    return v + excess / r;  // Rockafellar-Uryasev
  };
  return {name,
          "rounded",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) {
            for (;;) {
              const double x = std::round((m + s * StdNormal(rng)) / step) * step;
              if (x > 0) return x;
            }
          },
          t};
}

Shape Lognormal(const std::string& name, double median, double sigma) {
  const double mu = std::log(median);
  const double mean = std::exp(mu + sigma * sigma / 2);
  return {name,
          "skewed",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) { return std::exp(mu + sigma * StdNormal(rng)); },
          QuantileTruth(
              mean, [=](double p) { return std::exp(mu + sigma * boost::math::quantile(kN01, p)); },
              [=](double v) {
                return mean * boost::math::cdf(kN01, (mu + sigma * sigma - std::log(v)) / sigma);
              })};
}

Shape Gamma(const std::string& name, double k, double theta) {
  const boost::math::gamma_distribution<double> g(k, theta);
  return {name,
          "skewed",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) {
            return boost::math::quantile(g, std::clamp(Uniform01(rng), 1e-15, 1 - 1e-15));
          },
          QuantileTruth(
              k * theta, [=](double p) { return boost::math::quantile(g, p); },
              [=](double v) { return k * theta * boost::math::gamma_q(k + 1, v / theta); })};
}

Shape Weibull(const std::string& name, double k, double lambda) {
  const double mean = lambda * std::tgamma(1 + 1 / k);
  return {name,
          "skewed",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) { return lambda * std::pow(-std::log(Uniform01(rng)), 1 / k); },
          QuantileTruth(
              mean, [=](double p) { return lambda * std::pow(-std::log(1 - p), 1 / k); },
              [=](double v) {
                return lambda * boost::math::tgamma(1 + 1 / k, std::pow(v / lambda, k));
              })};
}

Shape ShiftedExponential(const std::string& name, double shift, double scale) {
  return {name,
          "skewed",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) { return shift - scale * std::log(Uniform01(rng)); },
          QuantileTruth(
              shift + scale, [=](double p) { return shift - scale * std::log(1 - p); },
              [=](double v) { return (v + scale) * std::exp(-(v - shift) / scale); })};
}

// shift + Pareto(xm, alpha): P(Y > y) = (xm / y)^alpha.
Shape ShiftedPareto(const std::string& name, double shift, double xm, double alpha) {
  return {name,
          "heavy",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) { return shift + xm * std::pow(Uniform01(rng), -1 / alpha); },
          QuantileTruth(
              shift + xm * alpha / (alpha - 1),
              [=](double p) { return shift + xm * std::pow(1 - p, -1 / alpha); },
              [=](double v) {
                const double y = v - shift;
                const double tail = std::pow(xm / y, alpha);
                return tail * (shift + y * alpha / (alpha - 1));
              })};
}

Shape Uniform(const std::string& name, double a, double b) {
  return {name,
          "bounded",
          0.0,
          0.0,
          1,
          [=](std::mt19937_64& rng) { return a + (b - a) * Uniform01(rng); },
          QuantileTruth((a + b) / 2, [=](double p) { return a + (b - a) * p; },
                        [=](double v) { return (b - v) / (b - a) * (v + b) / 2; })};
}

Shape Mixture(const std::string& name, const std::string& kind, double failure, int modes,
              std::vector<core::Component> mix) {
  // The failure mode is the last component; its durations are those past the midpoint.
  const double above = failure > 0 ? (mix[0].mean + mix.back().mean) / 2 : 0.0;
  return {name, kind, failure, above, modes, MixtureSampler(mix), MixtureTruth(mix)};
}

}  // namespace

double Uniform01(std::mt19937_64& rng) {
  return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
}

double StdNormal(std::mt19937_64& rng) {
  return std::sqrt(-2 * std::log(Uniform01(rng))) * std::cos(2 * M_PI * Uniform01(rng));
}

std::vector<Shape> Suite() {
  return {
      Mixture("gaussian", "gaussian", 0.0, 1, {{1.0, 30, 2}}),
      Mixture("failure-3%", "failure", 0.03, 2, {{0.97, 30, 2}, {0.03, 90, 10}}),
      Mixture("failure-0.5%", "failure", 0.005, 2, {{0.995, 30, 2}, {0.005, 120, 15}}),
      Mixture("failure-2%-near", "failure", 0.02, 2, {{0.98, 60, 3}, {0.02, 150, 20}}),
      Mixture("bimodal", "bimodal", 0.0, 2, {{0.7, 30, 2}, {0.3, 45, 3}}),
      Mixture("bimodal-equal", "bimodal", 0.0, 2, {{0.5, 12, 1}, {0.5, 20, 1.5}}),
      Mixture("failure-10%", "failure", 0.10, 2, {{0.9, 300, 20}, {0.1, 900, 60}}),
      Lognormal("lognormal-0.3", 30, 0.3),
      Lognormal("lognormal-0.6", 30, 0.6),
      Lognormal("lognormal-1.0", 20, 1.0),
      Gamma("gamma-3", 3, 10),
      Gamma("gamma-1.5", 1.5, 8),
      Weibull("weibull-1.5", 1.5, 30),
      Weibull("weibull-0.8", 0.8, 20),
      ShiftedExponential("exponential+20", 20, 10),
      ShiftedPareto("pareto-2.5", 30, 2, 2.5),
      ShiftedPareto("pareto-1.8", 30, 1, 1.8),
      ShiftedPareto("pareto-1.3", 10, 3, 1.3),
      Uniform("uniform", 20, 40),
      Rounded("rounded-1s", 30, 0.3, 1.0),
      Rounded("rounded-0.1s", 30, 0.3, 0.1),
      Rounded("rounded-1ms", 2.5, 0.2, 0.001),
  };
}

}  // namespace a3p::bench
