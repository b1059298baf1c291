// The `robust` profile (the default): the paper's table, learned without its failure modes.
//
// Idea. Keep a fine, bounded summary of every duration a pair has seen, and derive the modes from
// it, instead of committing each duration to a mode for ever:
//
//   cells   at most K (32) exact Moments, sorted by mean. A new duration enters as a cell of its
//           own; when there are K + 1, the two adjacent cells whose union costs least in Ward's
//           sense, n_a n_b / (n_a + n_b) (mean_a - mean_b)^2, are merged (exactly, Chan). Inside a
//           mode the cheapest merge is nearly always the new duration with its nearest cell, so
//           cells settle into a fixed partition of each mode; a far duration stays a cell of its
//           own, since merging it would cost more than any other pair.
//
//   groups  the modes: runs of adjacent cells. They are recomputed from the cells whenever the
//           cells change shape (a new cell survives), and on a doubling schedule of n; otherwise
//           the duration only refines the mode of the cell that absorbed it. Recomputing from
//           the cells is what lets a learner split as well as merge: an early grouping that
//           swallowed two clusters is not remembered, only the cells are.
//
// Grouping is an optimal segmentation of the cells, on the classification log-likelihood of a
// Gaussian per group,
//
//   LL(S) = n ln n - (n / 2) ln s2(S),     s2 = (M2 + w tau^2) / (n + w),  tau = cv |mean|,
//
// (constants dropped; the prior sd tau with weight w = 2 samples stands in for the unknown sd of
// a young group, so a group of one is not infinitely sharp). Each group costs
//
//   penalty + effect * n                   (8 nats + 0.01 nats per sample of the pair, default),
//
// and the partition of the sorted cells into runs that maximises sum LL - cost is found exactly
// by dynamic programming over the cut points (K^2 / 2 runs; K = 32).
//
// Why these terms:
//   * The n ln n terms (the mixing weights) make one far duration next to a mode of n samples
//     worth ~ z^2 / 2 - ln n nats: the bar for a tail sample rises with the mode's size, so the
//     4-sigma tails of a large mode never become modes (the paper's spurious entries).
//   * Cutting one Gaussian into contiguous pieces always loses classification likelihood (the
//     pieces' smaller variances do not pay for their mixing weights), so a wide mode stays one.
//   * The per-sample effect term is an effect size: a mode must be worth 0.01 nats per sample of
//     the pair. A test whose power grows with n (the paper's t-test) eventually separates any
//     small misfit; this does not, so long runs stay stable.
//   * A group is a confirmed mode from robust_confirm_n (10) samples; smaller ones are listed as
//     tentative, not counted in entries, not in probabilities.
//
// Invariants: cells sorted by mean and at most K; every cell has n >= 1; the groups partition the
// cells into contiguous runs and their Moments are the union of their cells'.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/learner.h"

namespace a3p::core {
namespace {

class RobustLearner final : public ModeLearner {
 public:
  explicit RobustLearner(const LearnerOptions& o) : o_(o) {
    cells_.reserve(static_cast<std::size_t>(o_.robust_cells) + 1);
  }

  bool Add(double x) override {
    ++n_;
    const auto it = std::upper_bound(cells_.begin(), cells_.end(), x,
                                     [](double v, const Moments& c) { return v < c.mean(); });
    const std::size_t p = static_cast<std::size_t>(it - cells_.begin());
    cells_.insert(it, Moments::Of(x));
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

  std::vector<ModeInfo> Modes() const override {
    std::vector<ModeInfo> out;
    out.reserve(groups_.size());
    bool any_confirmed = false;
    for (const Moments& g : groups_) any_confirmed |= g.n() >= o_.robust_confirm_n;
    for (const Moments& g : groups_) {
      // Until some group is confirmed, the young groups are all there is: count them.
      const bool tentative = any_confirmed && g.n() < o_.robust_confirm_n;
      out.push_back({g.mean(), g.sd(), g.n(), 0.0, false, tentative});
    }
    internal::FinishModes(out);
    if (!any_confirmed) {
      for (ModeInfo& m : out) m.tentative = true;  // shown, but not yet entries
    }
    return out;
  }

  std::int64_t LeastSampledMode() const override {
    std::int64_t least = 0;
    bool any = false;
    for (const Moments& g : groups_) {
      if (g.n() < o_.robust_confirm_n) continue;
      least = any ? std::min(least, g.n()) : g.n();
      any = true;
    }
    return least;
  }

  std::unique_ptr<ModeLearner> Clone() const override {
    return std::make_unique<RobustLearner>(*this);
  }
  bool Equals(const ModeLearner& other) const override {
    const auto* o = dynamic_cast<const RobustLearner*>(&other);
    return o != nullptr && o->n_ == n_ && o->next_regroup_ == next_regroup_ &&
           o->cells_ == cells_ && o->group_of_ == group_of_ && o->groups_ == groups_;
  }
  Profile profile() const override { return Profile::kRobust; }

  void Encode(ByteWriter& w) const override {
    w.Int(n_);
    w.Int(next_regroup_);
    w.Int(static_cast<std::int64_t>(cells_.size()));
    for (std::size_t i = 0; i < cells_.size(); ++i) {
      w.Moments(cells_[i]);
      w.Int(static_cast<std::int64_t>(group_of_[i]));
    }
    w.Int(static_cast<std::int64_t>(groups_.size()));
    for (const Moments& g : groups_) w.Moments(g);
  }
  bool Decode(ByteReader& r) override {
    std::int64_t cells, groups;
    if (!r.Int(&n_) || !r.Int(&next_regroup_) || !r.Int(&cells) || cells < 0 ||
        cells > o_.robust_cells) {
      return false;
    }
    cells_.assign(static_cast<std::size_t>(cells), Moments());
    group_of_.assign(static_cast<std::size_t>(cells), 0);
    for (std::size_t i = 0; i < cells_.size(); ++i) {
      std::int64_t g;
      if (!r.Moments(&cells_[i]) || !r.Int(&g) || g < 0 || g >= cells) return false;
      group_of_[i] = static_cast<std::size_t>(g);
    }
    if (!r.Int(&groups) || groups < 0 || groups > cells) return false;
    groups_.assign(static_cast<std::size_t>(groups), Moments());
    for (Moments& g : groups_) {
      if (!r.Moments(&g)) return false;
    }
    for (std::size_t g : group_of_) {
      if (g >= groups_.size()) return false;
    }
    return true;
  }

 private:
  static constexpr std::size_t kNoGroup = std::numeric_limits<std::size_t>::max();

  std::size_t CheapestAdjacentMerge() const {
    std::size_t best = 0;
    double best_cost = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < cells_.size(); ++i) {
      const double na = static_cast<double>(cells_[i].n());
      const double nb = static_cast<double>(cells_[i + 1].n());
      const double d = cells_[i + 1].mean() - cells_[i].mean();
      const double cost = na * nb / (na + nb) * d * d;
      if (cost < best_cost) {
        best_cost = cost;
        best = i;
      }
    }
    return best;
  }

  double LogLik(const Moments& s) const {
    const double n = static_cast<double>(s.n());
    const double tau = o_.robust_prior_cv * std::fabs(s.mean());
    const double prior = o_.robust_prior_weight * std::max(tau * tau, kTinyVariance);
    const double s2 = (s.m2() + prior) / (n + o_.robust_prior_weight);
    return n * std::log(n) - 0.5 * n * std::log(s2);
  }

  // Regrouping is an exact optimal segmentation of the sorted cells (dynamic programming over
  // the cut points, O(K^2) segments): the best partition into runs maximises
  //   sum_k LL(S_k) - (#runs) * (penalty + effect * n),
  // with n the pair's sample count. Exact matters: a greedy join of neighbours can stall in a
  // local optimum (a dense centre joined first looks too sharp to take its shoulders).
  void Regroup() {
    const std::size_t k = cells_.size();
    const double per_group =
        o_.robust_penalty_nats + o_.robust_effect_nats * static_cast<double>(n_);
    std::vector<double> best(k + 1, -std::numeric_limits<double>::infinity());
    std::vector<std::size_t> cut(k + 1, 0);
    best[0] = 0.0;
    for (std::size_t j = 1; j <= k; ++j) {
      Moments run;
      for (std::size_t i = j; i-- > 0;) {  // the run is cells i .. j-1, grown leftwards
        run.Merge(cells_[i]);
        const double v = best[i] + LogLik(run) - per_group;
        if (v > best[j]) {  // strict: among equals the longest run (fewest groups) wins
          best[j] = v;
          cut[j] = i;
        }
      }
    }
    std::vector<std::size_t> starts;
    for (std::size_t j = k; j > 0; j = cut[j]) starts.push_back(cut[j]);
    std::reverse(starts.begin(), starts.end());
    groups_.assign(starts.size(), Moments());
    for (std::size_t g = 0; g < starts.size(); ++g) {
      const std::size_t end = g + 1 < starts.size() ? starts[g + 1] : k;
      for (std::size_t c = starts[g]; c < end; ++c) {
        groups_[g].Merge(cells_[c]);
        group_of_[c] = g;
      }
    }
  }

  static constexpr double kTinyVariance = 1e-18;

  LearnerOptions o_;
  std::int64_t n_ = 0;
  std::int64_t next_regroup_ = 1;
  std::vector<Moments> cells_;
  std::vector<std::size_t> group_of_;  // per cell
  std::vector<Moments> groups_;        // sorted by mean
};

}  // namespace

std::unique_ptr<ModeLearner> MakeRobustLearner(const LearnerOptions& options) {
  return std::make_unique<RobustLearner>(options);
}

}  // namespace a3p::core
