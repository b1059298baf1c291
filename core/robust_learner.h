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
//     pieces by the segmentation; people see one mode); a group the segmentation drew across a
//     failure gap (a mode's far tail sample and a failure beyond it, from few durations) is cut
//     at the gap first, so the failure is its own group whatever its neighbour;
//   * each duration is scored against the pair's cells and fed to a CUSUM (core/drift.h); on an
//     alarm the learner, in `adapt` mode, restarts from the durations since the change.
//
// Invariants: cells sorted by mean and at most K; every cell has n >= 1 and lo <= mean <= hi; the
// groups partition the cells into contiguous runs and their Moments are the union of their cells'.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "core/cells.h"
#include "core/learner.h"
#include "core/resolution.h"

namespace a3p::core {

// Made by MakeLearner(Profile::kRobust, ...); declared here so its parts can live in their own
// files: robust_learner.cc (learning: cells, groups, drift), robust_shape.cc (reading the cells:
// modes for people, failure gaps, Gaussian adequacy), robust_codec.cc (snapshots).
class RobustLearner final : public ModeLearner {
 public:
  explicit RobustLearner(const LearnerOptions& o) : o_(o) {
    cells_.reserve(static_cast<std::size_t>(o_.robust_cells) + 1);
  }

  Change Add(double x) override;
  std::vector<ModeInfo> Modes() const override;
  std::vector<Component> Mixture() const override;
  std::int64_t OutlierCount() const override;
  std::int64_t Count() const override { return n_; }
  double Resolution() const override {
    return o_.resolution > 0.0 ? o_.resolution : res_.resolution();
  }
  std::optional<DriftInfo> LastDrift() const override { return last_drift_; }
  std::int64_t LeastSampledMode() const override;
  double Longest() const override;  // the cells' largest hi (ranges of neighbours may overlap)
  std::unique_ptr<ModeLearner> Clone() const override {
    return std::make_unique<RobustLearner>(*this);
  }
  bool Equals(const ModeLearner& other) const override;
  Profile profile() const override { return Profile::kRobust; }
  void Encode(ByteWriter& w) const override;
  bool Decode(ByteReader& r) override;

 private:
  static constexpr std::size_t kNoGroup = std::numeric_limits<std::size_t>::max();

  double Share(std::int64_t n) const {
    return n_ > 0 ? static_cast<double>(n) / static_cast<double>(n_) : 0.0;
  }
  double ReportedSd(const Moments& m) const;
  void AddCell(const Cell& c, bool outlier, std::vector<Component>& out) const;
  Change Drifted(int alarm);
  bool Insert(double x);
  std::size_t CheapestAdjacentMerge() const;
  double LogLik(const Moments& s, double bin_variance) const;
  void Regroup();
  bool GaussianReproducesCells(const Moments& group, std::size_t first, std::size_t end) const;
  void SplitAtFailureGaps(std::vector<std::size_t>& starts) const;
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

}  // namespace a3p::core
