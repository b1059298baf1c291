#include "core/policy.h"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <limits>
#include <map>

namespace a3p::core {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMomentComponents = 64;  // per state, in moment-descent's propagation
// Per state, while candidates are ranked (exhaustive, coordinate-descent): the winner is then
// propagated with the caller's options for its figures. A mixture merged by moments to 64
// components keeps CVaR to well under the gap between policies worth telling apart, and makes
// each candidate ~8x cheaper on long chains (a 5-state chain convolves 8^5 components).
constexpr int kRankComponents = 64;

// Propagated distributions by (components cap, policy): a risk curve asks for the best policy
// at many risk levels, and a policy's distribution does not depend on the level.
using DistributionCache = std::map<std::pair<int, Policy>, Distribution>;

struct Search {
  const TaskModel& model;
  int from;
  double risk;
  std::optional<double> deadline;
  const PolicyOptions& options;
  DistributionCache* cache = nullptr;

  bool has_best = false;
  PolicyResult best;

  bool Cancelled() const { return options.propagation.Cancelled(); }

  PolicyResult Evaluate(const Policy& p) const { return Evaluate(p, options.propagation); }
  // A candidate's figures for ranking (kRankComponents).
  PolicyResult Rank(const Policy& p) const {
    PropagationOptions ranking = options.propagation;
    ranking.max_components = std::min(ranking.max_components, kRankComponents);
    return Evaluate(p, ranking);
  }
  // A candidate ranked only when it can win: a CVaR is never below its own mean, so one whose
  // mean is past the best CVaR so far (by more than rounding) is skipped, its figures unasked.
  void RankAndOffer(const Policy& p) {
    PropagationOptions ranking = options.propagation;
    ranking.max_components = std::min(ranking.max_components, kRankComponents);
    PolicyResult r = Evaluate(p, ranking, /*figures=*/false);
    if (has_best && !r.distribution.mixture.empty() &&
        MixtureMean(r.distribution.mixture) >
            best.figures.cvar + 1e-9 * std::fabs(best.figures.cvar)) {
      return;
    }
    if (r.distribution.mixture.empty()) {
      r.figures.expected_time = r.figures.var = r.figures.cvar = kInf;
    } else {
      r.figures = Figures(r.distribution.mixture, risk, deadline);
    }
    Offer(std::move(r));
  }

  PolicyResult Evaluate(const Policy& p, const PropagationOptions& propagation,
                        bool figures = true) const {
    PolicyResult r;
    r.policy = p;
    if (cache != nullptr) {
      const auto key = std::make_pair(propagation.max_components, p);
      auto it = cache->find(key);
      if (it == cache->end()) {
        Distribution d = RemainingTime(model, p, from, propagation);
        if (propagation.Cancelled()) {
          r.distribution = std::move(d);  // incomplete: not kept
        } else {
          it = cache->emplace(key, std::move(d)).first;
        }
      }
      if (it != cache->end()) r.distribution = it->second;
    } else {
      r.distribution = RemainingTime(model, p, from, propagation);
    }
    if (!figures) return r;
    if (r.distribution.mixture.empty()) {
      r.figures.expected_time = r.figures.var = r.figures.cvar = kInf;
    } else {
      r.figures = Figures(r.distribution.mixture, risk, deadline);
    }
    return r;
  }

  static bool Better(const PolicyResult& a, const PolicyResult& b) {
    if (a.figures.cvar != b.figures.cvar) return a.figures.cvar < b.figures.cvar;
    if (a.figures.expected_time != b.figures.expected_time) {
      return a.figures.expected_time < b.figures.expected_time;
    }
    return a.policy < b.policy;
  }

  void Offer(PolicyResult r) {
    if (!has_best || Better(r, best)) {
      best = std::move(r);
      has_best = true;
    }
  }

  // The first state reachable from `from` under p that has approaches but no choice, or -1.
  int FirstOpen(const Policy& p) const {
    std::vector<char> seen(model.states.size(), 0);
    std::vector<int> queue{from};
    seen[static_cast<std::size_t>(from)] = 1;
    for (std::size_t i = 0; i < queue.size(); ++i) {
      const auto s = static_cast<std::size_t>(queue[i]);
      if (model.states[s].approaches.empty()) continue;
      if (p[s] < 0) return queue[i];
      for (const auto& [to, prob] :
           model.states[s].approaches[static_cast<std::size_t>(p[s])].next) {
        if (to >= 0 && !seen[static_cast<std::size_t>(to)]) {
          seen[static_cast<std::size_t>(to)] = 1;
          queue.push_back(to);
        }
      }
    }
    return -1;
  }

  // Counts (up to limit + 1) or evaluates the complete reachable policies extending p.
  void Enumerate(Policy& p, bool evaluate, long& count, long limit) {
    if (count > limit || Cancelled()) return;
    const int s = FirstOpen(p);
    if (s < 0) {
      ++count;
      if (evaluate) RankAndOffer(p);
      return;
    }
    const auto n = model.states[static_cast<std::size_t>(s)].approaches.size();
    for (std::size_t a = 0; a < n && count <= limit; ++a) {
      p[static_cast<std::size_t>(s)] = static_cast<int>(a);
      Enumerate(p, evaluate, count, limit);
    }
    p[static_cast<std::size_t>(s)] = -1;
  }

  // The risk-neutral optimum by value iteration on expected time (each approach's expected
  // duration plus the expected value of where it leads).
  Policy ExpectedTimePolicy(int first) const {
    const std::size_t n = model.states.size();
    std::vector<double> v(n, 0.0);
    Policy p(n, -1);
    for (int iter = 0; iter < 10000 && !Cancelled(); ++iter) {
      double change = 0.0;
      for (std::size_t s = 0; s < n; ++s) {
        const auto& as = model.states[s].approaches;
        double best_v = kInf;
        for (std::size_t a = 0; a < as.size(); ++a) {
          if (static_cast<int>(s) == from && first >= 0 && static_cast<int>(a) != first) continue;
          double q = MixtureMean(as[a].duration);
          for (const auto& [to, prob] : as[a].next)
            q += to >= 0 ? prob * v[static_cast<std::size_t>(to)] : 0.0;
          if (q < best_v) {
            best_v = q;
            p[s] = static_cast<int>(a);
          }
        }
        if (as.empty()) best_v = 0.0;
        change = std::max(change, std::fabs(best_v - v[s]));
        v[s] = best_v;
      }
      if (change < 1e-9) break;
    }
    return p;
  }

  // Changes one state's approach at a time while `improve` takes a change (making it the
  // `current` policy): the loop both descents share.
  template <typename Current, typename Improve>
  void Descend(int first, Current current, Improve improve) {
    for (int round = 0; round < 20 && !Cancelled(); ++round) {
      bool improved = false;
      for (std::size_t s = 0; s < model.states.size() && !Cancelled(); ++s) {
        if (static_cast<int>(s) == from && first >= 0) continue;
        const auto n = model.states[s].approaches.size();
        for (std::size_t a = 0; a < n; ++a) {
          if (current()[s] == static_cast<int>(a)) continue;
          Policy q = current();
          q[s] = static_cast<int>(a);
          improved |= improve(std::move(q));
        }
      }
      if (!improved) break;
    }
  }

  void CoordinateDescent(int first) {
    Offer(Rank(ExpectedTimePolicy(first)));
    Descend(
        first, [&]() -> const Policy& { return best.policy; },
        [&](Policy q) {
          PolicyResult r = Rank(q);
          if (!Better(r, best)) return false;
          best = std::move(r);
          return true;
        });
  }

  // The Gaussian CVaR_r of the remaining time's exact moments: moment-descent's score.
  double MomentScore(const Policy& p) const {
    const StatusOr<TimeMoments> m = ExactMoments(model, p, from);
    if (!m.ok()) return kInf;  // a loop that never ends
    if (risk >= 1.0) return m->mean;
    const double r = std::max(risk, 1e-3);
    const boost::math::normal unit;
    const double z = boost::math::quantile(unit, 1.0 - r);
    return m->mean + std::sqrt(m->variance) * boost::math::pdf(unit, z) / r;
  }

  void MomentDescent(int first) {
    Policy p = ExpectedTimePolicy(first);
    double score = MomentScore(p);
    Descend(
        first, [&]() -> const Policy& { return p; },
        [&](Policy q) {
          const double sq = MomentScore(q);
          if (sq >= score - 1e-12 * std::max(1.0, std::fabs(score))) return false;
          p = std::move(q);
          score = sq;
          return true;
        });
    if (!std::isfinite(score)) {  // every candidate loops for ever: nothing to propagate
      PolicyResult r;
      r.policy = p;
      r.distribution.unfinished = 1.0;
      r.figures.expected_time = r.figures.var = r.figures.cvar = kInf;
      return Offer(std::move(r));
    }
    // The one propagation, with fewer components per state: on a long path the sum of many
    // steps is smooth, and merging (Ward) costs the square of the components kept.
    PropagationOptions propagation = options.propagation;
    propagation.max_components = std::min(propagation.max_components, kMomentComponents);
    Offer(Evaluate(p, propagation));
  }
};

// How many states are reachable from `from` by any approach, and whether they hold a cycle.
struct GraphShape {
  int reachable = 0;
  bool cyclic = false;
};

GraphShape ShapeFrom(const TaskModel& model, int from) {
  GraphShape g;
  // Iterative depth-first search: 0 unseen, 1 on the stack, 2 done.
  std::vector<char> color(model.states.size(), 0);
  std::vector<std::pair<int, std::size_t>> stack{{from, 0}};  // state, next edge to follow
  color[static_cast<std::size_t>(from)] = 1;
  ++g.reachable;
  while (!stack.empty()) {
    auto& [s, edge] = stack.back();
    std::vector<int> succ;
    for (const ApproachModel& a : model.states[static_cast<std::size_t>(s)].approaches) {
      for (const auto& [to, p] : a.next) {
        if (to >= 0) succ.push_back(to);
      }
    }
    if (edge >= succ.size()) {
      color[static_cast<std::size_t>(s)] = 2;
      stack.pop_back();
      continue;
    }
    const int to = succ[edge++];
    if (color[static_cast<std::size_t>(to)] == 1) g.cyclic = true;
    if (color[static_cast<std::size_t>(to)] == 0) {
      color[static_cast<std::size_t>(to)] = 1;
      ++g.reachable;
      stack.emplace_back(to, 0);
    }
  }
  return g;
}

// Keeps only the choices of states the policy reaches from `from`, so equal policies compare equal.
Policy Reachable(const TaskModel& model, const Policy& p, int from) {
  Policy out(p.size(), -1);
  std::vector<int> queue{from};
  std::vector<char> seen(p.size(), 0);
  seen[static_cast<std::size_t>(from)] = 1;
  for (std::size_t i = 0; i < queue.size(); ++i) {
    const auto s = static_cast<std::size_t>(queue[i]);
    if (p[s] < 0 || model.states[s].approaches.empty()) continue;
    out[s] = p[s];
    for (const auto& [to, prob] : model.states[s].approaches[static_cast<std::size_t>(p[s])].next) {
      if (to >= 0 && !seen[static_cast<std::size_t>(to)]) {
        seen[static_cast<std::size_t>(to)] = 1;
        queue.push_back(to);
      }
    }
  }
  return out;
}

}  // namespace

namespace {

PolicyResult BestPolicyCached(const TaskModel& model, int from, double risk,
                              std::optional<double> deadline, int first,
                              const PolicyOptions& options, DistributionCache* cache) {
  Search search{model, from, risk, deadline, options, cache, false, {}};
  Policy p(model.states.size(), -1);
  if (first >= 0) p[static_cast<std::size_t>(from)] = first;
  const GraphShape shape = ShapeFrom(model, from);
  long count = 0;
  if (shape.reachable > options.max_propagated_states ||
      (shape.cyclic && shape.reachable > options.max_cyclic_states)) {
    search.MomentDescent(first);
    search.best.method = "moment-descent";
  } else if (search.Enumerate(p, /*evaluate=*/false, count, options.max_exhaustive),
             count <= options.max_exhaustive) {
    count = 0;
    search.Enumerate(p, /*evaluate=*/true, count, options.max_exhaustive);
    search.best.method = "exhaustive";
  } else {
    search.CoordinateDescent(first);
    search.best.method = "coordinate-descent";
  }
  if (search.has_best && search.best.method != "moment-descent") {
    // The winner's figures from the full propagation, not the ranking's.
    std::string method = std::move(search.best.method);
    search.best = search.Evaluate(search.best.policy);
    search.best.method = std::move(method);
  }
  if (search.best.policy.empty()) {
    // Cancelled before a single policy was evaluated: an empty answer the caller discards.
    search.best.policy.assign(model.states.size(), -1);
    search.best.figures.expected_time = search.best.figures.var = search.best.figures.cvar =
        std::numeric_limits<double>::infinity();
    return std::move(search.best);
  }
  search.best.policy = Reachable(model, search.best.policy, from);
  search.best.intervals = Intervals(model, search.best.policy, from, search.best.distribution,
                                    search.best.figures, risk);
  return std::move(search.best);
}

}  // namespace

PolicyResult BestPolicy(const TaskModel& model, int from, double risk,
                        std::optional<double> deadline, int first, const PolicyOptions& options) {
  return BestPolicyCached(model, from, risk, deadline, first, options, nullptr);
}

DecisionResult Decide(const TaskModel& model, int state, double risk,
                      std::optional<double> deadline, const PolicyOptions& options) {
  DecisionResult d;
  const auto n = model.states[static_cast<std::size_t>(state)].approaches.size();
  for (std::size_t a = 0; a < n && !options.propagation.Cancelled(); ++a) {
    d.alternatives.push_back(
        BestPolicy(model, state, risk, deadline, static_cast<int>(a), options));
    const PolicyResult& r = d.alternatives.back();
    if (d.approach < 0) {
      d.approach = static_cast<int>(a);
      continue;
    }
    const PolicyResult& b = d.alternatives[static_cast<std::size_t>(d.approach)];
    if (r.figures.cvar < b.figures.cvar ||
        (r.figures.cvar == b.figures.cvar && r.figures.expected_time < b.figures.expected_time)) {
      d.approach = static_cast<int>(a);
    }
  }
  return d;
}

RiskCurve ComputeRiskCurve(const TaskModel& model, int steps, std::optional<double> deadline,
                           const PolicyOptions& options) {
  RiskCurve curve;
  DistributionCache cache;
  for (int i = 0; i < steps && !options.propagation.Cancelled(); ++i) {
    const double r = static_cast<double>(i) / static_cast<double>(steps - 1);
    curve.points.push_back(
        {r, BestPolicyCached(model, model.start, r, deadline, -1, options, &cache)});
  }
  for (std::size_t i = 0; i + 1 < curve.points.size(); ++i) {
    const Policy& lo_policy = curve.points[i].result.policy;
    const Policy& hi_policy = curve.points[i + 1].result.policy;
    if (lo_policy == hi_policy) continue;
    double lo = curve.points[i].risk;
    double hi = curve.points[i + 1].risk;
    Policy below = lo_policy;
    Policy above = hi_policy;
    while (hi - lo > 5e-4 && !options.propagation.Cancelled()) {
      const double mid = 0.5 * (lo + hi);
      Policy p = BestPolicyCached(model, model.start, mid, deadline, -1, options, &cache).policy;
      if (p == lo_policy) {
        lo = mid;
      } else {
        hi = mid;
        above = std::move(p);
      }
    }
    curve.switch_points.push_back({0.5 * (lo + hi), std::move(below), std::move(above)});
  }
  return curve;
}

}  // namespace a3p::core
