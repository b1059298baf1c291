// Reading the robust learner's cells: modes for people (no valley, one mode), failure gaps,
// and whether a group's Gaussian is faithful to its cells (the contract is in
// core/robust_learner.h).
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/robust_learner.h"

namespace a3p::core {
namespace {

// FirstFailure: the failure region's largest share of the durations.
constexpr double kMaxFailureShare = 0.25;

}  // namespace

// With few durations the segmentation may draw one group across a failure gap: the main mode's
// far tail sample (+2.8 sd in 29) and a failure beyond it (+30 sd) are cheaper as one wide pair
// than as two singletons, and the gap test, made where a group starts, never sees the gap inside
// it. So a group is cut at its widest inner gap (in log time) when that gap is a failure gap, the
// durations below it are within 4 sd of the most probable group taken with them (its own tail)
// and those above are beyond (FirstFailure's test); the piece below then joins its mode if no
// valley separates them. The far groups of a heavy tail widen that group past their own gaps:
// never cut.
void RobustLearner::SplitAtFailureGaps(std::vector<std::size_t>& starts) const {
  if (starts.size() < 2) return;
  auto end_of = [&](std::size_t g) {
    return g + 1 < starts.size() ? starts[g + 1] : cells_.size();
  };
  Moments main;
  std::size_t main_group = 0;
  for (std::size_t g = 0; g < starts.size(); ++g) {
    Moments run;
    for (std::size_t c = starts[g]; c < end_of(g); ++c) run.Merge(cells_[c].m);
    if (run.n() > main.n()) {
      main = run;
      main_group = g;
    }
  }
  for (std::size_t g = main_group + 1; g < starts.size(); ++g) {  // failures lie above it
    std::size_t widest = 0;
    double widest_gap = 0.0;
    for (std::size_t c = starts[g] + 1; c < end_of(g); ++c) {
      const double below = cells_[c - 1].hi, above = cells_[c].lo;
      if (below <= 0.0 || above <= below) continue;
      if (const double gap = std::log(above / below); gap > widest_gap) {
        widest_gap = gap;
        widest = c;
      }
    }
    if (widest == 0) continue;
    // The main mode as it would be with the durations below the gap: are they its tail?
    Moments with_tail = main;
    for (std::size_t c = starts[g]; c < widest; ++c) with_tail.Merge(cells_[c].m);
    const double sd =
        std::max(ReportedSd(with_tail), o_.robust_prior_cv * std::fabs(with_tail.mean()));
    const double tail_end = with_tail.mean() + 4.0 * sd;
    if (cells_[widest - 1].hi <= tail_end && cells_[widest].lo > tail_end &&
        FailureGapBefore(widest)) {
      starts.insert(starts.begin() + static_cast<std::ptrdiff_t>(g + 1), widest);
    }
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

}  // namespace a3p::core
