#include "core/uncertainty.h"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/distributions/beta.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>

namespace a3p::core {
namespace {

using NoPromotion = boost::math::policies::policy<boost::math::policies::promote_double<false>>;

double TQuantile(double df, double p) {
  return boost::math::quantile(
      boost::math::students_t_distribution<double, NoPromotion>(std::max(df, 1.0)), p);
}

Interval Symmetric(double centre, double half) { return {centre - half, centre + half}; }

// The figures of `mix` with its outlier mass set to p (the rest scaled to 1 - p).
RiskFigures WithOutlierMass(std::vector<Component> mix, double p, double risk) {
  double outl = 0.0, rest = 0.0;
  for (const Component& c : mix) (c.outlier ? outl : rest) += c.weight;
  for (Component& c : mix) c.weight *= c.outlier ? p / outl : (1.0 - p) / rest;
  return Figures(mix, risk);
}

void Widen(Interval& i, double a, double b) {
  i.lo = std::min({i.lo, a, b});
  i.hi = std::max({i.hi, a, b});
}

}  // namespace

FigureIntervals Intervals(const TaskModel& model, const Policy& policy, int from,
                          const Distribution& distribution, const RiskFigures& figures, double risk,
                          double level) {
  FigureIntervals out;
  out.level = level;
  const double inf = std::numeric_limits<double>::infinity();
  if (distribution.mixture.empty()) {
    out.expected_time = out.cvar = {inf, inf};
    out.outlier_probability = {0.0, 1.0};
    return out;
  }
  // Expected visits: (I - P)^T v = e_from over the policy's chosen approaches.
  const auto n = static_cast<Eigen::Index>(model.states.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(n, n);
  for (Eigen::Index s = 0; s < n; ++s) {
    const ApproachModel* chosen = Chosen(model, policy, static_cast<std::size_t>(s));
    if (chosen == nullptr) continue;
    for (const auto& [to, p] : chosen->next) {
      if (to >= 0) a(to, s) -= p;
    }
  }
  Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
  e(from) = 1.0;
  const Eigen::VectorXd v = a.fullPivLu().solve(e);
  double var_mean = 0.0;  // Var(E^)
  double inv_m = 0.0;     // sum v^2 / n
  for (Eigen::Index s = 0; s < n; ++s) {
    const ApproachModel* chosen = Chosen(model, policy, static_cast<std::size_t>(s));
    if (chosen == nullptr || chosen->duration.empty() || chosen->n <= 0) continue;
    const ApproachModel& am = *chosen;
    const double w = v(s) * v(s) / static_cast<double>(am.n);
    var_mean += w * MixtureVariance(am.duration);
    inv_m += w;
  }
  const double var_t = MixtureVariance(distribution.mixture);
  const double n_eff = var_mean > 0.0 ? var_t / var_mean : (inv_m > 0.0 ? 1.0 / inv_m : inf);
  out.effective_n = n_eff;
  const double q = 0.5 + 0.5 * level;

  out.expected_time =
      Symmetric(figures.expected_time, TQuantile(n_eff - 1.0, q) * std::sqrt(var_mean));
  const double r = ClampRisk(risk);
  if (r >= 1.0) {
    out.cvar = out.expected_time;
  } else {
    double se = 0.0;
    if (distribution.mixture.size() == 1) {
      // One Gaussian (its learner answered by the closed form): cvar = m + c s with
      // c = phi(z) / r, so Var = Var(m) + c^2 Var(s) = Var(E^) (1 + c^2 / 2).
      const double z = boost::math::quantile(
          boost::math::normal_distribution<double, NoPromotion>(0.0, 1.0), 1.0 - r);
      const double c =
          boost::math::pdf(boost::math::normal_distribution<double, NoPromotion>(0.0, 1.0), z) / r;
      se = std::sqrt(var_mean * (1.0 + 0.5 * c * c));
    } else if (n_eff < inf) {
      const auto [e1, e2] = MixtureExcessMoments(distribution.mixture, figures.var);
      se = std::sqrt(std::max(0.0, e2 - e1 * e1) / (r * r * n_eff));
    }
    out.cvar = Symmetric(figures.cvar, TQuantile(r * n_eff - 1.0, q) * se);
  }

  const double m = inv_m > 0.0 ? 1.0 / inv_m : inf;
  if (!(m < inf)) {
    out.outlier_probability = {figures.outlier_probability, figures.outlier_probability};
  } else {
    const double k = std::clamp(figures.outlier_probability * m, 0.0, m);
    const boost::math::beta_distribution<double, NoPromotion> jeffreys(k + 0.5, m - k + 0.5);
    out.outlier_probability.lo = k <= 0.0 ? 0.0 : boost::math::quantile(jeffreys, 1.0 - q);
    out.outlier_probability.hi = k >= m ? 1.0 : boost::math::quantile(jeffreys, q);
  }
  // A rare failure mode makes the estimates skewed (few failures seen: a low mean *and* a small
  // sd), which a symmetric interval misses; so the figures with the outlier mass at either end
  // of its interval are inside the intervals too.
  const double p = figures.outlier_probability;
  if (p > 0.0 && p < 1.0) {
    const RiskFigures lo = WithOutlierMass(distribution.mixture, out.outlier_probability.lo, risk);
    const RiskFigures hi = WithOutlierMass(distribution.mixture, out.outlier_probability.hi, risk);
    Widen(out.expected_time, lo.expected_time, hi.expected_time);
    Widen(out.cvar, lo.cvar, hi.cvar);
  }
  return out;
}

}  // namespace a3p::core
