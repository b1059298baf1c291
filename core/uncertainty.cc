#include "core/uncertainty.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <boost/math/distributions/beta.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "core/learner.h"
#include "core/location_scale.h"

namespace a3p::core {
namespace {

using NoPromotion = boost::math::policies::policy<boost::math::policies::promote_double<false>>;
const boost::math::normal_distribution<double, NoPromotion> kN01(0.0, 1.0);
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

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

// The Gaussian's standardised VaR and CVaR at r (r >= 1: the 1e-4 quantile, the mean).
double GaussianK(double r) {
  return boost::math::quantile(kN01, 1.0 - std::min(r, 1.0 - kMinRisk));
}
double GaussianC(double r) {
  return r >= 1.0 ? 0.0 : boost::math::pdf(kN01, boost::math::quantile(kN01, 1.0 - r)) / r;
}

// The longest one pass through the policy's states from `from` has been seen to take: each
// state's longest duration, on the longest path; their sum when the policy can loop.
double LargestObserved(const TaskModel& model, const Policy& policy, int from) {
  const auto n = model.states.size();
  std::vector<int> mark(n, 0);  // 0 unseen, 1 on the path, 2 done
  std::vector<double> longest(n, 0.0);
  bool cyclic = false;
  double sum = 0.0;
  const std::function<double(int)> visit = [&](int s) -> double {
    const auto i = static_cast<std::size_t>(s);
    if (mark[i] == 1) {
      cyclic = true;
      return 0.0;
    }
    if (mark[i] == 2) return longest[i];
    mark[i] = 1;
    const ApproachModel* a = Chosen(model, policy, i);
    double after = 0.0;
    if (a != nullptr) {
      sum += a->longest;
      for (const auto& [to, p] : a->next) {
        if (to >= 0 && p > 0.0) after = std::max(after, visit(to));
      }
    }
    mark[i] = 2;
    longest[i] = (a != nullptr ? a->longest : 0.0) + after;
    return longest[i];
  };
  const double path = visit(from);
  return cyclic ? sum : path;
}

// What the figures rest on: the delta method over the visited states (the header's "Samples").
struct Basis {
  double var_mean = 0.0;  // Var(E^)
  double inv_m = 0.0;     // sum v^2 / n
  double extra = 0.0;     // what the floors add to Var(T)
  std::string unknown;
};

Basis BasisOf(const TaskModel& model, const Policy& policy, int from) {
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
  const double cv = LearnerOptions{}.robust_prior_cv;
  Basis b;
  for (Eigen::Index s = 0; s < n; ++s) {
    const ApproachModel* chosen = Chosen(model, policy, static_cast<std::size_t>(s));
    if (chosen == nullptr || chosen->duration.empty() || chosen->n <= 0 || !(v(s) > 1e-12)) {
      continue;
    }
    const auto count = static_cast<double>(chosen->n);
    if (chosen->n < 2 && b.unknown.empty()) {
      b.unknown =
          model.states[static_cast<std::size_t>(s)].name + ": 1 duration, no spread seen yet";
    }
    const double population = MixtureVariance(chosen->duration);
    const double floor = std::pow(cv * MixtureMean(chosen->duration), 2);
    const double sample = std::max(count > 1.0 ? population * count / (count - 1.0) : 0.0, floor);
    b.var_mean += v(s) * v(s) * sample / count;
    b.inv_m += v(s) * v(s) / count;
    b.extra += v(s) * (sample - population);
  }
  return b;
}

// VaR's and CVaR's intervals at r, before the outlier widening and the final fixes.
struct TailIntervals {
  Interval var, cvar;
};

class Tails {
 public:
  Tails(const std::vector<Component>& mix, double mean, double sd, double n_eff, double level,
        Interval mean_interval)
      : mix_(mix),
        mean_(mean),
        sd_(sd),
        n_(n_eff),
        level_(level),
        mean_interval_(mean_interval),
        z_(boost::math::quantile(kN01, 0.5 + 0.5 * level)) {}

  TailIntervals At(double r, const RiskFigures& f) const {
    const double r0 = std::min(1.0, kTailSamples / n_);
    if (mix_.size() == 1 && !mix_[0].outlier) {
      TailIntervals g = Gaussian(r);
      g.var.hi = std::max(g.var.hi, ShortestHi(r0));
      return g;
    }
    memo_.emplace_back(r, f);
    const double rv0 = std::min(0.5, r0);
    TailIntervals out;
    out.cvar = r >= r0 ? Envelope(r0, r) : Carried(r, r0, f, /*cvar=*/true);
    out.var = r >= rv0 ? TailVar(r) : Carried(r, rv0, f, /*cvar=*/false);
    if (1.0 - r < std::min(r0, 0.5)) {
      // A quantile in the thin lower tail (the 1e-4 one at r = 1): its order statistics are
      // the few shortest durations, so the location-scale bound stands in below.
      out.var.lo = std::min(out.var.lo, Scaled((f.var - mean_) / sd_).lo);
    }
    out.var.hi = std::max(out.var.hi, ShortestHi(r0));
    return out;
  }

  // A floor for VaR's upper bound at every r (so one stays monotone): the upper bound of the
  // quantile below which 10 samples lie — nothing seen is sure to be shorter — or the mean's
  // upper bound where a spread model puts even that below 0 s.
  double ShortestHi(double r0) const {
    const double p0 = std::min(r0, 0.5);
    const double hi = mix_.size() == 1 && !mix_[0].outlier ? Scaled(GaussianK(1.0 - p0)).hi
                                                           : TailVar(1.0 - p0).hi;
    return hi > 0.0 ? hi : mean_interval_.hi;
  }

 private:
  // The mixture's figures at r, each computed once per query (a quantile solve each).
  RiskFigures FiguresAt(double r) const {
    for (const auto& [at, f] : memo_) {
      if (at == r) return f;
    }
    memo_.emplace_back(r, Figures(mix_, r));
    return memo_.back().second;  // a copy: the next call may move the memo
  }

  Interval Scaled(double c) const { return Scaled({mean_, sd_, n_, 1.0}, c); }

  TailIntervals Gaussian(double r) const {
    return {Scaled(GaussianK(r)), r >= 1.0 ? mean_interval_ : Scaled(GaussianC(r))};
  }

  // The order-statistic interval of the (1 - r)-quantile, read on the mixture (distribution
  // free). The lower end's spread stops growing past the median, so the bound keeps falling as r
  // grows towards 1.
  Interval TailVar(double r) const {
    const double p = 1.0 - std::min(r, 1.0 - kMinRisk);
    const double below = z_ * std::sqrt(std::min(r, 0.5) * (1.0 - std::min(r, 0.5)) / n_);
    const double above = z_ * std::sqrt(r * (1.0 - std::min(r, 1.0 - kMinRisk)) / n_);
    constexpr double kEdge = 1e-9;
    return {MixtureQuantile(mix_, std::clamp(p - below, kEdge, 1.0 - kEdge)),
            MixtureQuantile(mix_, std::clamp(p + above, kEdge, 1.0 - kEdge))};
  }

  // The influence function of CVaR (Rockafellar-Uryasev) over the tail's r n_eff samples.
  Interval TailCvar(double r, const RiskFigures& f) const {
    if (r >= 1.0) return mean_interval_;
    const auto [e1, e2] = MixtureExcessMoments(mix_, f.var);
    const double se = std::sqrt(std::max(0.0, e2 - e1 * e1) / (r * r * n_));
    return Symmetric(f.cvar, TQuantile(r * n_ - 1.0, 0.5 + 0.5 * level_) * se);
  }

  // CVaR's influence-function interval made monotone in r. Where the tail changes mode (r
  // just above a failure mode's mass) the interval is wider than at a slightly smaller r, so the
  // bounds are taken on a grid of r from r0 to 1 (six points: each costs a quantile solve on the
  // mixture, and a query pays for them), each upper bound raised to the largest
  // at any larger r and each lower bound lowered to the smallest at any smaller r, and read
  // between grid points by log-linear interpolation. On the grid's points (the fidelity bench's
  // r among them) it is the influence function itself wherever that is monotone.
  Interval Envelope(double r0, double r) const {
    static constexpr std::array<double, 6> kGrid = {1e-4, 1e-3, 0.01, 0.05, 0.2, 1.0};
    std::array<double, kGrid.size() + 1> at{};
    std::array<Interval, kGrid.size() + 1> env{};
    std::size_t n = 0;
    at[n++] = r0;
    for (double g : kGrid) {
      if (g > r0 * (1.0 + 1e-12)) at[n++] = g;
    }
    for (std::size_t k = 0; k < n; ++k) env[k] = TailCvar(at[k], FiguresAt(at[k]));
    for (std::size_t k = n - 1; k-- > 0;) env[k].hi = std::max(env[k].hi, env[k + 1].hi);
    for (std::size_t k = 1; k < n; ++k) env[k].lo = std::min(env[k].lo, env[k - 1].lo);
    std::size_t k = 0;
    while (k + 1 < n && at[k + 1] <= r) ++k;
    if (k + 1 == n) return env[k];
    const double t = std::log(r / at[k]) / std::log(at[k + 1] / at[k]);
    return {env[k].lo + t * (env[k + 1].lo - env[k].lo),
            env[k].hi + t * (env[k + 1].hi - env[k].hi)};
  }

  // A part of the mixture with its own location, scale and share of the samples.
  struct Part {
    double mean, sd, n, weight;
  };
  // The failure (outlier) components as one part: a failure mode seen 6 times in 200 is known
  // as well as 6 samples make it, however many the main mode has. None without one.
  std::optional<Part> FailurePart() const {
    double w = 0.0;
    std::vector<Component> outliers;
    for (const Component& c : mix_) {
      if (!c.outlier) continue;
      outliers.push_back(c);
      w += c.weight;
    }
    if (outliers.empty() || !(w > 0.0) || w >= 1.0) return std::nullopt;
    for (Component& c : outliers) c.weight /= w;
    const double sd = std::sqrt(MixtureVariance(outliers));
    if (!(sd > 0.0)) return std::nullopt;
    return Part{MixtureMean(outliers), sd, n_ * w, w};
  }

  Interval Scaled(const Part& p, double c) const {
    const Factors k = LocationScaleFactors(c, std::max(p.n, 2.0), level_);
    return {p.mean + k.lo * p.sd, p.mean + k.hi * p.sd};
  }

  // A tail thinner than r0: the interval at r0, moved by what the location-scale bounds of a
  // part move between the standardised figure at r0 and at r (Gaussian-extended beyond r0, at
  // the part's own risk levels r / weight). The part is the whole mixture, and with a failure
  // mode also the failure part, the union of the two taken: beyond r0 the tail may be either.
  Interval Carried(double r, double r0, const RiskFigures& f, bool cvar) const {
    const RiskFigures at0 = FiguresAt(r0);
    const Interval anchor = cvar ? Envelope(r0, r0) : TailVar(r0);
    const auto by = [&](const Part& part) -> Interval {
      const auto g = [cvar, &part](double rr) {
        rr = std::min(1.0, rr / part.weight);
        return cvar ? GaussianC(rr) : GaussianK(rr);
      };
      const double c0 = ((cvar ? at0.cvar : at0.var) - part.mean) / part.sd;
      const double c = ((cvar ? f.cvar : f.var) - part.mean) / part.sd;
      const double extended = std::max(c, c0 + g(r) - g(r0));
      const Interval from = Scaled(part, c0), to = Scaled(part, extended);
      return {anchor.lo + (to.lo - from.lo), std::max(anchor.hi + (to.hi - from.hi), to.hi)};
    };
    Interval out = by({mean_, sd_, n_, 1.0});
    if (const std::optional<Part> failure = FailurePart()) {
      const Interval other = by(*failure);
      out = {std::min(out.lo, other.lo), std::max(out.hi, other.hi)};
    }
    return out;
  }

  const std::vector<Component>& mix_;
  double mean_, sd_, n_, level_;
  Interval mean_interval_;
  double z_;
  mutable std::vector<std::pair<double, RiskFigures>> memo_;  // FiguresAt's; few entries
};

void Hold(Interval& i, double figure) {
  i.lo = std::max(0.0, std::min(i.lo, figure));
  i.hi = std::max({i.hi, i.lo, figure});
}

}  // namespace

FigureIntervals Intervals(const TaskModel& model, const Policy& policy, int from,
                          const Distribution& distribution, const RiskFigures& figures, double risk,
                          double level) {
  FigureIntervals out;
  out.level = level;
  if (distribution.mixture.empty()) {
    out.expected_time = out.var = out.cvar = {kInf, kInf};
    out.outlier_probability = {0.0, 1.0};
    return out;
  }
  const double r = ClampRisk(risk);
  const Basis b = BasisOf(model, policy, from);
  const double var_t = MixtureVariance(distribution.mixture) + b.extra;
  const double n_eff =
      b.var_mean > 0.0 ? var_t / b.var_mean : (b.inv_m > 0.0 ? 1.0 / b.inv_m : kInf);
  out.effective_n = n_eff;
  out.largest_observed = LargestObserved(model, policy, from);
  out.extrapolated = r < 1.0 && (!b.unknown.empty() || r * n_eff < 1.0 ||
                                 figures.var > out.largest_observed * (1.0 + 1e-12));

  const double m = b.inv_m > 0.0 ? 1.0 / b.inv_m : kInf;
  const double q = 0.5 + 0.5 * level;
  if (!(m < kInf)) {
    out.outlier_probability = {figures.outlier_probability, figures.outlier_probability};
  } else {
    const double k = std::clamp(figures.outlier_probability * m, 0.0, m);
    const boost::math::beta_distribution<double, NoPromotion> jeffreys(k + 0.5, m - k + 0.5);
    out.outlier_probability.lo = k <= 0.0 ? 0.0 : boost::math::quantile(jeffreys, 1.0 - q);
    out.outlier_probability.hi = k >= m ? 1.0 : boost::math::quantile(jeffreys, q);
  }
  if (!b.unknown.empty()) {
    out.unknown = b.unknown;
    out.expected_time = out.var = out.cvar = {kNaN, kNaN};
    return out;
  }

  if (!(n_eff < kInf)) {  // no counts behind the model (one written by hand): nothing to estimate
    out.expected_time = {figures.expected_time, figures.expected_time};
    out.var = {figures.var, figures.var};
    out.cvar = {figures.cvar, figures.cvar};
    return out;
  }
  out.expected_time =
      Symmetric(figures.expected_time, TQuantile(n_eff - 1.0, q) * std::sqrt(b.var_mean));
  const Tails tails(distribution.mixture, figures.expected_time, std::sqrt(var_t), n_eff, level,
                    out.expected_time);
  const TailIntervals t = tails.At(r, figures);
  out.var = t.var;
  out.cvar = t.cvar;
  // A rare failure mode makes the estimates skewed (few failures seen: a low mean *and* a small
  // sd), which a symmetric interval misses; so the figures with the outlier mass at either end
  // of its interval are inside the intervals too.
  const double p = figures.outlier_probability;
  if (p > 0.0 && p < 1.0) {
    const RiskFigures lo = WithOutlierMass(distribution.mixture, out.outlier_probability.lo, risk);
    const RiskFigures hi = WithOutlierMass(distribution.mixture, out.outlier_probability.hi, risk);
    Widen(out.expected_time, lo.expected_time, hi.expected_time);
    Widen(out.var, lo.var, hi.var);
    Widen(out.cvar, lo.cvar, hi.cvar);
  }
  Hold(out.expected_time, figures.expected_time);
  Hold(out.var, figures.var);
  // A CVaR is at least its VaR and at least the mean.
  out.cvar.lo = std::max({out.cvar.lo, out.var.lo, out.expected_time.lo});
  out.cvar.hi = std::max({out.cvar.hi, out.var.hi, out.expected_time.hi});
  Hold(out.cvar, figures.cvar);
  return out;
}

}  // namespace a3p::core
