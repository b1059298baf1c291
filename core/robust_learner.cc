// The robust learner's learning step: cells, groups, drift (the contract is in
// core/robust_learner.h).
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/robust_learner.h"

namespace a3p::core {
namespace {

constexpr double kTinyVariance = 1e-18;
// AddCell: a cell's rest of up to this many durations is kept as two atoms.
constexpr std::int64_t kMaxAtomRest = 8;

RegimeSummary SummaryOf(const Moments& m) { return {m.n(), m.mean(), m.sd()}; }

}  // namespace

Change RobustLearner::Add(double x) {
  ++seen_;
  res_.Add(x);
  int alarm = 0;
  if (o_.drift.mode != DriftMode::kOff && n_ >= o_.drift.warmup) {
    alarm = detector_.Observe(CellScore(cells_, x), o_.drift);
  }
  recent_.push_back(x);
  if (alarm != 0) return Drifted(alarm);
  const auto keep =
      static_cast<std::size_t>(std::min<std::int64_t>(detector_.excursion(), o_.drift.max_replay));
  while (recent_.size() > keep) recent_.pop_front();
  return Insert(x) ? Change::kReshaped : Change::kRefined;
}

// The regime changed (alarm > 0: slower). Replays the durations since the change into a fresh
// summary (adapt) or only records it (detect).
Change RobustLearner::Drifted(int alarm) {
  const auto m = static_cast<std::size_t>(
      std::min<std::int64_t>({detector_.last_alarm_length(), o_.drift.max_replay,
                              static_cast<std::int64_t>(recent_.size())}));
  const std::vector<double> since(recent_.end() - static_cast<std::ptrdiff_t>(m), recent_.end());
  recent_.clear();
  Moments total, after, replayed_in_cells;
  for (const Cell& c : cells_) total.Merge(c.m);
  for (std::size_t i = 0; i < since.size(); ++i) {
    after.Add(since[i]);
    if (i + 1 < since.size()) replayed_in_cells.Add(since[i]);
  }
  DriftInfo info;
  info.at = seen_;
  info.direction = alarm;
  info.adapted = o_.drift.mode == DriftMode::kAdapt;
  info.before = SummaryOf(Moments::Without(total, replayed_in_cells));
  info.after = SummaryOf(after);
  last_drift_ = info;
  if (!info.adapted) {
    Insert(since.back());
    return Change::kDrifted;
  }
  n_ = 0;
  next_regroup_ = 1;
  cells_.clear();
  group_of_.clear();
  groups_.clear();
  gaussian_.clear();
  for (double y : since) Insert(y);
  return Change::kDrifted;
}

// The cells and groups step of Add. Returns whether the groups may have changed shape.
bool RobustLearner::Insert(double x) {
  ++n_;
  const auto it = std::upper_bound(cells_.begin(), cells_.end(), x,
                                   [](double v, const Cell& c) { return v < c.m.mean(); });
  const std::size_t p = static_cast<std::size_t>(it - cells_.begin());
  cells_.insert(it, Cell::Of(x));
  group_of_.insert(group_of_.begin() + static_cast<std::ptrdiff_t>(p), kNoGroup);

  std::size_t absorbed_by = kNoGroup;  // the group whose cell took x, when no shape changed
  if (cells_.size() > static_cast<std::size_t>(o_.robust_cells)) {
    const std::size_t i = CheapestAdjacentMerge();
    if (i == p) absorbed_by = group_of_[p + 1];
    if (i + 1 == p) absorbed_by = group_of_[i];
    cells_[i].Merge(cells_[i + 1]);
    group_of_[i] = group_of_[i] == kNoGroup ? group_of_[i + 1] : group_of_[i];
    cells_.erase(cells_.begin() + static_cast<std::ptrdiff_t>(i + 1));
    group_of_.erase(group_of_.begin() + static_cast<std::ptrdiff_t>(i + 1));
  }
  if (absorbed_by != kNoGroup && n_ < next_regroup_) {
    const bool was_confirmed = groups_[absorbed_by].n() >= o_.robust_confirm_n;
    groups_[absorbed_by].Add(x);
    return !was_confirmed && groups_[absorbed_by].n() >= o_.robust_confirm_n;
  }
  if (n_ >= next_regroup_) next_regroup_ *= 2;
  Regroup();
  return true;
}

std::size_t RobustLearner::CheapestAdjacentMerge() const {
  std::size_t best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < cells_.size(); ++i) {
    const double na = static_cast<double>(cells_[i].m.n());
    const double nb = static_cast<double>(cells_[i + 1].m.n());
    const double d = cells_[i + 1].m.mean() - cells_[i].m.mean();
    const double cost = na * nb / (na + nb) * d * d;
    if (cost < best_cost) {
      best_cost = cost;
      best = i;
    }
  }
  return best;
}

double RobustLearner::LogLik(const Moments& s, double bin_variance) const {
  const double n = static_cast<double>(s.n());
  const double tau = o_.robust_prior_cv * std::fabs(s.mean());
  const double prior = o_.robust_prior_weight * std::max(tau * tau, kTinyVariance);
  const double s2 = (s.m2() + n * bin_variance + prior) / (n + o_.robust_prior_weight);
  return n * std::log(n) - 0.5 * n * std::log(s2);
}

// Regrouping is an exact optimal segmentation of the sorted cells (dynamic programming over the
// cut points, O(K^2) segments): the best partition into runs maximises
//   sum_k LL(S_k) - (#runs) * (penalty + effect * n),
// with n the pair's sample count. Exact matters: a greedy join of neighbours can stall in a local
// optimum (a dense centre joined first looks too sharp to take its shoulders).
void RobustLearner::Regroup() {
  const std::size_t k = cells_.size();
  const double r = Resolution();
  const double bin = r * r / 12.0;
  const double per_group = o_.robust_penalty_nats + o_.robust_effect_nats * static_cast<double>(n_);
  std::vector<double> best(k + 1, -std::numeric_limits<double>::infinity());
  std::vector<std::size_t> cut(k + 1, 0);
  best[0] = 0.0;
  for (std::size_t j = 1; j <= k; ++j) {
    Moments run;
    for (std::size_t i = j; i-- > 0;) {  // the run is cells i .. j-1, grown leftwards
      run.Merge(cells_[i].m);
      const double v = best[i] + LogLik(run, bin) - per_group;
      if (v > best[j]) {  // strict: among equals the longest run (fewest groups) wins
        best[j] = v;
        cut[j] = i;
      }
    }
  }
  std::vector<std::size_t> starts;
  for (std::size_t j = k; j > 0; j = cut[j]) starts.push_back(cut[j]);
  std::reverse(starts.begin(), starts.end());
  SplitAtFailureGaps(starts);
  JoinUnimodalNeighbours(starts);
  groups_.assign(starts.size(), Moments());
  gaussian_.assign(starts.size(), 1);
  for (std::size_t g = 0; g < starts.size(); ++g) {
    const std::size_t end = g + 1 < starts.size() ? starts[g + 1] : k;
    for (std::size_t c = starts[g]; c < end; ++c) {
      groups_[g].Merge(cells_[c].m);
      group_of_[c] = g;
    }
    gaussian_[g] = GaussianReproducesCells(groups_[g], starts[g], end) ? 1 : 0;
  }
}

std::vector<ModeInfo> RobustLearner::Modes() const {
  std::vector<ModeInfo> out;
  out.reserve(groups_.size());
  bool any_confirmed = false;
  for (const Moments& g : groups_) any_confirmed |= g.n() >= o_.robust_confirm_n;
  const std::size_t failures = FirstFailure();
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const Moments& m = groups_[g];
    // Until some group is confirmed, every group is young: all are labelled tentative.
    const bool tentative = !any_confirmed || m.n() < o_.robust_confirm_n;
    out.push_back({m.mean(), ReportedSd(m), m.n(), Share(m.n()), g >= failures, tentative});
  }
  return out;
}

std::vector<Component> RobustLearner::Mixture() const {
  std::vector<Component> out;
  const std::size_t failures = FirstFailure();
  for (std::size_t g = 0, c = 0; g < groups_.size(); ++g) {
    const bool outlier = g >= failures;
    if (gaussian_[g]) {
      out.push_back({Share(groups_[g].n()), groups_[g].mean(), groups_[g].sd(), outlier});
    }
    for (; c < cells_.size() && group_of_[c] == g; ++c) {
      if (!gaussian_[g]) AddCell(cells_[c], outlier, out);
    }
  }
  return out;
}

// A cell as risk components: its extremes lo and hi (durations that happened) as point masses,
// and the rest by its exact moments: for a small cell two atoms at mean +- sd (population sd),
// which keeps the cell's mean and variance, is exact up to 4 durations and leaks no mass past
// the cell's range; for a large one its Gaussian, which spreads the mass over the range where
// a quantile inside the cell falls. Sparse tails are made of small cells, so a quantile there
// is a duration that happened.
void RobustLearner::AddCell(const Cell& c, bool outlier, std::vector<Component>& out) const {
  const std::int64_t n = c.m.n();
  if (n == 1 || c.hi <= c.lo) {
    out.push_back({Share(n), c.m.mean(), 0.0, outlier});
    return;
  }
  out.push_back({Share(1), c.lo, 0.0, outlier});
  if (n > 2) {
    Moments ends = Moments::Of(c.lo);
    ends.Add(c.hi);
    const Moments rest = Moments::Without(c.m, ends);
    const double half = 0.5 * Share(rest.n());
    const double spread = std::sqrt(rest.population_variance());
    if (rest.n() == 1 || spread <= 0.0) {
      out.push_back({Share(rest.n()), rest.mean(), 0.0, outlier});
    } else if (rest.n() > kMaxAtomRest) {
      out.push_back({Share(rest.n()), rest.mean(), rest.sd(), outlier});
    } else {
      out.push_back({half, std::max(c.lo, rest.mean() - spread), 0.0, outlier});
      out.push_back({half, std::min(c.hi, rest.mean() + spread), 0.0, outlier});
    }
  }
  out.push_back({Share(1), c.hi, 0.0, outlier});
}

// Sheppard's correction for the logging step, floored at the bin's own variance r^2 / 12.
double RobustLearner::ReportedSd(const Moments& m) const {
  const double r = Resolution();
  if (r <= 0.0) return m.sd();
  const double bin = r * r / 12.0;
  return std::sqrt(std::max(m.variance() - bin, bin));
}

std::int64_t RobustLearner::OutlierCount() const {
  std::int64_t n = 0;
  for (std::size_t g = FirstFailure(); g < groups_.size(); ++g) n += groups_[g].n();
  return n;
}

std::int64_t RobustLearner::LeastSampledMode() const {
  std::int64_t least = 0;
  bool any = false;
  for (const Moments& g : groups_) {
    if (g.n() < o_.robust_confirm_n) continue;
    least = any ? std::min(least, g.n()) : g.n();
    any = true;
  }
  return least;
}

double RobustLearner::Longest() const {
  double longest = 0.0;
  for (const Cell& c : cells_) longest = std::max(longest, c.hi);
  return longest;
}

bool RobustLearner::Equals(const ModeLearner& other) const {
  const auto* o = dynamic_cast<const RobustLearner*>(&other);
  return o != nullptr && o->n_ == n_ && o->seen_ == seen_ && o->next_regroup_ == next_regroup_ &&
         o->cells_ == cells_ && o->group_of_ == group_of_ && o->groups_ == groups_ &&
         o->gaussian_ == gaussian_ && o->res_ == res_ && o->detector_ == detector_ &&
         o->recent_ == recent_ && o->last_drift_ == last_drift_;
}

std::unique_ptr<ModeLearner> MakeRobustLearner(const LearnerOptions& options) {
  return std::make_unique<RobustLearner>(options);
}

}  // namespace a3p::core
