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
// On real logs (docs/learning.md, "On real logs"):
//   * every group carries its probability n_k / n, young ones included; `tentative` is a label;
//   * risk is computed from Mixture(): a group as its Gaussian where that Gaussian reproduces the
//     group's cells' own tail figures (CVaR at 5 % and 1 %, VaR at 5 %, within 1 %), else the
//     group's cells, so skewed, bounded and heavy tails follow the data;
//   * a logging step r (configured, or found by core/resolution.h) widens each duration into
//     its bin for grouping (variance + r^2 / 12 per sample), and reported sds are Sheppard's,
//     floored at the bin's own sd: no zero-sd modes, no mode per rounded value;
//   * a failure mode is a group above the most probable one by more than 4 sd that starts after a
//     gap in log time at least 4 times the span of the 10 durations below the gap: far tails of
//     continuous shapes (lognormal, Pareto) grow gradually and do not pass; neighbouring groups
//     with no valley of density between them are one mode (skewed shapes are cut into Gaussian
//     pieces by the segmentation; people see one mode);
//   * each duration is scored against the pair's cells and fed to a CUSUM (core/drift.h); on an
//     alarm the learner, in `adapt` mode, restarts from the durations since the change.
//
// Invariants: cells sorted by mean and at most K; every cell has n >= 1 and lo <= mean <= hi; the
// groups partition the cells into contiguous runs and their Moments are the union of their cells'.
#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "core/cells.h"
#include "core/learner.h"
#include "core/resolution.h"

namespace a3p::core {
namespace {

constexpr std::size_t kNoGroup = std::numeric_limits<std::size_t>::max();
constexpr double kTinyVariance = 1e-18;
constexpr std::int64_t kMaxAtomRest = 8;
constexpr double kMaxFailureShare = 0.25;  // FirstFailure: the failure region's largest share  //
                                           // AddCell: a cell's rest of up to this many as atoms

RegimeSummary SummaryOf(const Moments& m) { return {m.n(), m.mean(), m.sd()}; }

class RobustLearner final : public ModeLearner {
 public:
  explicit RobustLearner(const LearnerOptions& o) : o_(o) {
    cells_.reserve(static_cast<std::size_t>(o_.robust_cells) + 1);
  }

  Change Add(double x) override {
    ++seen_;
    res_.Add(x);
    int alarm = 0;
    if (o_.drift.mode != DriftMode::kOff && n_ >= o_.drift.warmup) {
      alarm = detector_.Observe(CellScore(cells_, x), o_.drift);
    }
    recent_.push_back(x);
    if (alarm != 0) return Drifted(alarm);
    const auto keep = static_cast<std::size_t>(
        std::min<std::int64_t>(detector_.excursion(), o_.drift.max_replay));
    while (recent_.size() > keep) recent_.pop_front();
    return Insert(x) ? Change::kReshaped : Change::kRefined;
  }

  std::vector<ModeInfo> Modes() const override {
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

  std::vector<Component> Mixture() const override {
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

  std::int64_t OutlierCount() const override {
    std::int64_t n = 0;
    for (std::size_t g = FirstFailure(); g < groups_.size(); ++g) n += groups_[g].n();
    return n;
  }
  std::int64_t Count() const override { return n_; }
  double Resolution() const override {
    return o_.resolution > 0.0 ? o_.resolution : res_.resolution();
  }
  std::optional<DriftInfo> LastDrift() const override { return last_drift_; }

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
    return o != nullptr && o->n_ == n_ && o->seen_ == seen_ && o->next_regroup_ == next_regroup_ &&
           o->cells_ == cells_ && o->group_of_ == group_of_ && o->groups_ == groups_ &&
           o->gaussian_ == gaussian_ && o->res_ == res_ && o->detector_ == detector_ &&
           o->recent_ == recent_ && o->last_drift_ == last_drift_;
  }
  Profile profile() const override { return Profile::kRobust; }

  void Encode(ByteWriter& w) const override;
  bool Decode(ByteReader& r) override;

 private:
  double Share(std::int64_t n) const {
    return n_ > 0 ? static_cast<double>(n) / static_cast<double>(n_) : 0.0;
  }
  // Sheppard's correction for the logging step, floored at the bin's own variance r^2 / 12.
  double ReportedSd(const Moments& m) const {
    const double r = Resolution();
    if (r <= 0.0) return m.sd();
    const double bin = r * r / 12.0;
    return std::sqrt(std::max(m.variance() - bin, bin));
  }

  // A cell as risk components: its extremes lo and hi (durations that happened) as point masses,
  // and the rest by its exact moments: for a small cell two atoms at mean +- sd (population sd),
  // which keeps the cell's mean and variance, is exact up to 4 durations and leaks no mass past
  // the cell's range; for a large one its Gaussian, which spreads the mass over the range where
  // a quantile inside the cell falls. Sparse tails are made of small cells, so a quantile there
  // is a duration that happened.
  void AddCell(const Cell& c, bool outlier, std::vector<Component>& out) const {
    const std::int64_t n = c.m.n();
    if (n == 1 || c.hi <= c.lo) {
      out.push_back({Share(n), c.m.mean(), 0.0, outlier});
      return;
    }
    out.push_back({Share(1), c.lo, 0.0, outlier});
    if (n > 2) {
      Moments ends = Moments::Of(c.lo);
      ends.Add(c.hi);
      const Moments rest = Without(c.m, ends);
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

  // The regime changed (alarm > 0: slower). Replays the durations since the change into a fresh
  // summary (adapt) or only records it (detect).
  Change Drifted(int alarm) {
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
    info.before = SummaryOf(Without(total, replayed_in_cells));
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

  // The moments of a sample with a sub-sample removed (Chan's merge, reversed).
  static Moments Without(const Moments& all, const Moments& part) {
    const std::int64_t n = all.n() - part.n();
    if (part.n() == 0 || n <= 0) return n <= 0 ? Moments() : all;
    const double na = static_cast<double>(n);
    const double nb = static_cast<double>(part.n());
    const double mean = (all.mean() * (na + nb) - part.mean() * nb) / na;
    const double d = part.mean() - mean;
    const double m2 = std::max(0.0, all.m2() - part.m2() - d * d * na * nb / (na + nb));
    return Moments::FromParts(n, mean, n <= 1 ? 0.0 : m2);
  }

  // The cells and groups step of Add. Returns whether the groups may have changed shape.
  bool Insert(double x) {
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

  std::size_t CheapestAdjacentMerge() const {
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

  double LogLik(const Moments& s, double bin_variance) const {
    const double n = static_cast<double>(s.n());
    const double tau = o_.robust_prior_cv * std::fabs(s.mean());
    const double prior = o_.robust_prior_weight * std::max(tau * tau, kTinyVariance);
    const double s2 = (s.m2() + n * bin_variance + prior) / (n + o_.robust_prior_weight);
    return n * std::log(n) - 0.5 * n * std::log(s2);
  }

  void Regroup();
  bool GaussianReproducesCells(const Moments& group, std::size_t first, std::size_t end) const;
  void JoinUnimodalNeighbours(std::vector<std::size_t>& starts) const;
  bool FailureGapBefore(std::size_t first_cell) const;
  std::size_t FirstFailure() const;

  LearnerOptions o_;
  std::int64_t n_ = 0;     // durations in the summary (since the last adaptation)
  std::int64_t seen_ = 0;  // durations ever given
  std::int64_t next_regroup_ = 1;
  std::vector<Cell> cells_;
  std::vector<std::size_t> group_of_;  // per cell
  std::vector<Moments> groups_;        // sorted by mean
  std::vector<char> gaussian_;         // per group: risk as its Gaussian, else as its cells
  ResolutionDetector res_;
  ChangeDetector detector_;
  std::deque<double> recent_;  // the durations of the detector's current excursion
  std::optional<DriftInfo> last_drift_;
};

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

// The segmentation fits Gaussians, so a skewed or heavy-tailed mode comes out as several pieces.
// Two neighbouring groups are one mode, for people, when no valley separates them: the density
// of the cells (a 5-cell window: its samples over its width) never falls below half of the
// smaller of the two groups' peaks between those peaks. A group behind a failure gap (see
// FirstFailure) is never joined, so a failure seen once stays its own mode.
void RobustLearner::JoinUnimodalNeighbours(std::vector<std::size_t>& starts) const {
  const std::size_t k = cells_.size();
  if (starts.size() < 2) return;
  std::vector<double> density(k);
  for (std::size_t i = 0; i < k; ++i) {
    const std::size_t lo = i >= 2 ? i - 2 : 0;
    const std::size_t hi = std::min(k - 1, i + 2);
    double n = 0.0;
    for (std::size_t c = lo; c <= hi; ++c) n += static_cast<double>(cells_[c].m.n());
    const double width = cells_[hi].m.mean() - cells_[lo].m.mean();
    density[i] = width > 0.0 ? n / width : std::numeric_limits<double>::infinity();
  }
  auto peak = [&](std::size_t begin, std::size_t end) {
    return static_cast<std::size_t>(
        std::max_element(density.begin() + static_cast<std::ptrdiff_t>(begin),
                         density.begin() + static_cast<std::ptrdiff_t>(end)) -
        density.begin());
  };
  for (std::size_t g = 0; g + 1 < starts.size();) {
    const std::size_t a0 = starts[g], b0 = starts[g + 1];
    const std::size_t b1 = g + 2 < starts.size() ? starts[g + 2] : k;
    const std::size_t pa = peak(a0, b0), pb = peak(b0, b1);
    const double valley = *std::min_element(density.begin() + static_cast<std::ptrdiff_t>(pa),
                                            density.begin() + static_cast<std::ptrdiff_t>(pb) + 1);
    const bool joined = valley >= 0.5 * std::min(density[pa], density[pb]) && !FailureGapBefore(b0);
    if (joined) {
      starts.erase(starts.begin() + static_cast<std::ptrdiff_t>(g + 1));
    } else {
      ++g;
    }
  }
}

// Whether the durations from cell `first` up start after a failure gap: the gap, in log time,
// to every duration below is at least robust_failure_gap_ratio (4) times the span of the 10
// durations just below it. Spacings of a continuous tail grow gradually: for a Pareto tail the
// top log-spacings are exponential, D_i ~ E_i / i, and P(E_1 > 4 sum_{i=2..10} E_i / i) =
// prod_{i=2..10} i / (i + 4) = 0.5 %; thinner tails pass less often. A separate failure mode sits
// far beyond its neighbours from its first sample on.
bool RobustLearner::FailureGapBefore(std::size_t first) const {
  if (first == 0 || first >= cells_.size()) return false;
  const double half_bin = 0.5 * Resolution();
  double lo = std::numeric_limits<double>::infinity();
  for (std::size_t c = first; c < cells_.size(); ++c) lo = std::min(lo, cells_[c].lo);
  const std::span<const Cell> below(cells_.data(), first);
  double hi = 0.0;
  for (const Cell& c : below) hi = std::max(hi, c.hi);
  const double top = hi + half_bin;
  const double bottom = lo - half_bin;
  if (!(bottom > top) || top <= 0.0) return false;
  const double ref = KthFromTop(below, 10) - half_bin;
  const double gap = std::log(bottom / top);
  const double span = ref > 0.0 ? std::log(top / ref) : std::numeric_limits<double>::infinity();
  return gap > o_.robust_failure_gap_ratio * span;
}

// Whether one Gaussian with the group's exact mean and sd gives the tail figures of the group's
// own cells (CVaR at 5 % and 1 %, VaR at 5 %) within the tolerance (1 %, or the cells' own
// sampling noise up to 2 %): then it is the summary risk is computed from (a closed form, and
// one component instead of many in the policy search).
bool RobustLearner::GaussianReproducesCells(const Moments& group, std::size_t first,
                                            std::size_t end) const {
  if (end - first <= 1 || group.m2() <= 0.0) return true;
  std::vector<Component> cells;
  for (std::size_t c = first; c < end; ++c) {
    cells.push_back({static_cast<double>(cells_[c].m.n()), cells_[c].m.mean(), cells_[c].m.sd()});
  }
  const Component gauss{1.0, group.mean(), group.sd()};
  const double n = static_cast<double>(group.n());
  for (const double risk : {0.05, 0.01}) {
    const RiskFigures a = Figures(cells, risk);
    const RiskFigures b = Figures({&gauss, 1}, risk);
    // A difference within two standard errors of the cells' own tail figure is noise, not
    // shape (CVaR's influence function: Var((X - var)+) / (r^2 n)), up to twice the tolerance.
    const auto [e1, e2] = MixtureExcessMoments({&gauss, 1}, b.var);
    const double noise = 2.0 * std::sqrt(std::max(0.0, e2 - e1 * e1) / (risk * risk * n));
    const double tol = std::min(std::max(o_.robust_gaussian_tolerance * std::fabs(a.cvar), noise),
                                2.0 * o_.robust_gaussian_tolerance * std::fabs(a.cvar));
    if (std::fabs(a.cvar - b.cvar) > tol) return false;
    if (risk == 0.05 && std::fabs(a.var - b.var) > tol) return false;
  }
  return true;
}

// The first group of the failure region (groups_.size() when none): a group above the most
// probable one by more than 4 of its sd that starts after a failure gap, with at most a quarter
// of the durations in it and above; every group above it fails too.
std::size_t RobustLearner::FirstFailure() const {
  if (groups_.size() < 2) return groups_.size();
  std::size_t main = 0;
  for (std::size_t g = 1; g < groups_.size(); ++g) {
    if (groups_[g].n() > groups_[main].n()) main = g;
  }
  const double main_sd =
      std::max(ReportedSd(groups_[main]), o_.robust_prior_cv * std::fabs(groups_[main].mean()));
  std::vector<std::int64_t> above(groups_.size() + 1, 0);  // durations in groups g..end
  for (std::size_t g = groups_.size(); g-- > 0;) above[g] = above[g + 1] + groups_[g].n();
  for (std::size_t c = 0, g = 0; c < cells_.size(); ++c) {
    if (group_of_[c] == g) continue;  // not the first cell of a group
    g = group_of_[c];
    if (g <= main || groups_[g].mean() <= groups_[main].mean() + 4.0 * main_sd) continue;
    // Failures are rare: a slow mode of more than a quarter of the durations is a regime.
    if (static_cast<double>(above[g]) > kMaxFailureShare * static_cast<double>(n_)) continue;
    if (FailureGapBefore(c)) return g;
  }
  return groups_.size();
}

void RobustLearner::Encode(ByteWriter& w) const {
  w.Int(n_);
  w.Int(seen_);
  w.Int(next_regroup_);
  w.Int(static_cast<std::int64_t>(cells_.size()));
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    EncodeCell(cells_[i], w);
    w.Int(static_cast<std::int64_t>(group_of_[i]));
  }
  w.Int(static_cast<std::int64_t>(groups_.size()));
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    w.Moments(groups_[g]);
    w.Int(gaussian_[g]);
  }
  res_.Encode(w);
  detector_.Encode(w);
  w.Int(static_cast<std::int64_t>(recent_.size()));
  for (double x : recent_) w.Double(x);
  w.Int(last_drift_ ? 1 : 0);
  if (last_drift_) EncodeDriftInfo(*last_drift_, w);
}

bool RobustLearner::Decode(ByteReader& r) {
  std::int64_t cells, groups, recent, has_drift;
  if (!r.Int(&n_) || !r.Int(&seen_) || !r.Int(&next_regroup_) || !r.Int(&cells) || cells < 0 ||
      cells > o_.robust_cells) {
    return false;
  }
  cells_.assign(static_cast<std::size_t>(cells), Cell());
  group_of_.assign(static_cast<std::size_t>(cells), 0);
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    std::int64_t g;
    if (!DecodeCell(r, &cells_[i]) || !r.Int(&g) || g < 0 || g >= cells) return false;
    group_of_[i] = static_cast<std::size_t>(g);
  }
  if (!r.Int(&groups) || groups < 0 || groups > cells) return false;
  groups_.assign(static_cast<std::size_t>(groups), Moments());
  gaussian_.assign(static_cast<std::size_t>(groups), 0);
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    std::int64_t flag;
    if (!r.Moments(&groups_[g]) || !r.Int(&flag)) return false;
    gaussian_[g] = flag != 0 ? 1 : 0;
  }
  for (std::size_t g : group_of_) {
    if (g >= groups_.size()) return false;
  }
  if (!res_.Decode(r) || !detector_.Decode(r) || !r.Int(&recent) || recent < 0 ||
      recent > o_.drift.max_replay + 1) {
    return false;
  }
  recent_.clear();
  for (std::int64_t i = 0; i < recent; ++i) {
    double x;
    if (!r.Double(&x)) return false;
    recent_.push_back(x);
  }
  if (!r.Int(&has_drift)) return false;
  last_drift_.reset();
  if (has_drift != 0) {
    DriftInfo d;
    if (!DecodeDriftInfo(r, &d)) return false;
    last_drift_ = d;
  }
  return true;
}

}  // namespace

std::unique_ptr<ModeLearner> MakeRobustLearner(const LearnerOptions& options) {
  return std::make_unique<RobustLearner>(options);
}

}  // namespace a3p::core
