// The outcome-mode learners: one per (state, approach), fed the durations reported for that pair.
//
// A³P (the paper named in docs/contract.md) models the time an approach takes as a small set of
// Gaussian *modes*: the usual outcome and its rare outliers (a blocked door, a failed grasp). The
// paper learns them online: a duration within 4 sd of a mode updates it, a farther one starts a new
// mode N(x, 1), and modes whose means a t-test cannot tell apart are merged. docs/contract.md §2
// names two profiles:
//
//   paper   those rules as written (paper_learner.cc), for reproduction;
//   robust  the default (robust_learner.cc): the same table, without the paper's failure modes
//           (spurious tail modes, unknown sd of young modes, t-tests that never merge at large n,
//           early wrong merges that cannot be undone). docs/learning.md gives each rule's reason.
//
// Invariants of Modes(), for both profiles: modes are sorted by mean; every sd > 0 except for a
// mode made of identical durations (with no known resolution); the probabilities of all modes
// sum to 1 (n_k / n: every observed duration counts, young modes included). `tentative` marks a
// mode with too few samples to be an entry: a label for people and for the entries count, never
// a filter on the figures.
//
// Mixture() is what the risk engine computes from (docs/learning.md, "On real logs"): for the
// robust profile, each mode as its Gaussian where that Gaussian reproduces the mode's own tail,
// else the mode's fine cells, so skewed and heavy tails follow the data; for the paper profile,
// its modes. Both carry all of the observed mass.
//
// A learner is a deterministic function of the durations it was given, in order: two learners of
// the same profile and options fed the same sequence compare equal (Equals), bit for bit.
//
// Thread safety: not safe for concurrent use; the owner serialises access.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "core/bytes.h"
#include "core/drift.h"
#include "core/moments.h"
#include "core/risk.h"

namespace a3p::core {

enum class Profile { kPaper, kRobust };

std::string_view ProfileName(Profile p);
std::optional<Profile> ParseProfile(std::string_view name);

// Tunables of both profiles; the defaults are the ones documented in docs/learning.md.
struct LearnerOptions {
  // paper: a duration farther than this many sd from every mode starts a new mode.
  double paper_outlier_z = 4.0;
  // paper: two modes merge when Welch's p is at least this (see docs/learning.md on the direction).
  double paper_merge_p = 0.01;

  // robust: the number of cells (fine clusters) kept per pair; bounds memory and update cost.
  int robust_cells = 32;
  // robust: the log-likelihood (nats) two groups must gain by staying apart, at the least...
  double robust_penalty_nats = 8.0;
  // ...plus this much per sample of the two groups: an effect size, so a large n alone never
  // turns a small misfit into a new mode.
  double robust_effect_nats = 0.01;
  // robust: a group is a confirmed mode (counted in entries) from this many samples on.
  std::int64_t robust_confirm_n = 10;
  // robust: prior sd of a young group, as a fraction of its mean, and its weight in samples.
  double robust_prior_cv = 0.02;
  double robust_prior_weight = 2.0;
  // robust: a mode is kept as one Gaussian for risk when that Gaussian's CVaR at 5 % and 1 % and
  // VaR at 5 % are within this fraction of its cells' own (or within their sampling noise, up to
  // twice this fraction).
  double robust_gaussian_tolerance = 0.01;
  // robust: a failure mode's gap to the durations below it, in log time, must be this many
  // times the span of the ten durations just below the gap (a Dixon-style ratio).
  double robust_failure_gap_ratio = 4.0;

  // Both: the step at which durations are logged (0: found from the data, core/resolution.h).
  double resolution = 0.0;
  // robust: the change-point test of each pair (core/drift.h).
  DriftOptions drift;
};

struct ModeInfo {
  double mean = 0.0;
  double sd = 0.0;
  std::int64_t n = 0;
  double probability = 0.0;
  bool outlier = false;    // a failure mode: docs/learning.md, "A meaningful outlier flag"
  bool tentative = false;  // fewer samples than a confirmed mode needs: not an entry yet
  friend bool operator==(const ModeInfo&, const ModeInfo&) = default;
};

// The summary of a regime, before or after a change: sample count, mean and sd.
struct RegimeSummary {
  std::int64_t n = 0;
  double mean = 0.0;
  double sd = 0.0;
  friend bool operator==(const RegimeSummary&, const RegimeSummary&) = default;
};

// The last change of a pair's duration distribution the drift test found.
struct DriftInfo {
  std::int64_t at = 0;   // the pair's duration count when it was found
  int direction = 0;     // +1 slower, -1 faster
  bool adapted = false;  // the pair now learns from the change on
  RegimeSummary before, after;
  friend bool operator==(const DriftInfo&, const DriftInfo&) = default;
};

void EncodeDriftInfo(const DriftInfo& d, ByteWriter& w);
bool DecodeDriftInfo(ByteReader& r, DriftInfo* d);

enum class Change {
  kRefined,   // the duration only refined a mode
  kReshaped,  // the set of modes may have changed (a mode created, merged, split or confirmed)
  kDrifted,   // the drift test found a change (LastDrift() says which); modes may have changed
};

class ModeLearner {
 public:
  virtual ~ModeLearner() = default;
  // Learns one duration. REQUIRES: x finite and > 0 (validated at the edge).
  virtual Change Add(double x) = 0;
  virtual std::vector<ModeInfo> Modes() const = 0;
  // The duration distribution for risk: every observed duration's mass, weights summing to 1,
  // failure modes flagged `outlier`. Empty before the first duration.
  virtual std::vector<Component> Mixture() const;
  // Durations in failure modes (the numerator of the outlier probability).
  virtual std::int64_t OutlierCount() const;
  // Durations learned (after a drift adaptation: since the change).
  virtual std::int64_t Count() const;
  // The logging step in use: configured, else found from the data; 0 for none.
  virtual double Resolution() const { return 0.0; }
  virtual std::optional<DriftInfo> LastDrift() const { return std::nullopt; }
  // The least sample count over the counted modes: what the exploration rule looks at.
  virtual std::int64_t LeastSampledMode() const = 0;
  // The longest duration among those learned (0 before the first): beyond it a tail figure is
  // the model's, not something seen (core/uncertainty.h, "extrapolated").
  virtual double Longest() const = 0;
  virtual std::unique_ptr<ModeLearner> Clone() const = 0;
  virtual bool Equals(const ModeLearner& other) const = 0;
  virtual Profile profile() const = 0;
  // Appends the learner's whole state; Decode restores it into a learner of the same profile
  // and options (false on a truncated or inconsistent buffer).
  virtual void Encode(ByteWriter& w) const = 0;
  virtual bool Decode(ByteReader& r) = 0;
};

std::unique_ptr<ModeLearner> MakeLearner(Profile profile, const LearnerOptions& options);

namespace internal {
// The paper's reading (docs/contract.md §1): probability n_k / n, outlier when the mean is more
// than 4 sd of the most probable mode above its mean. Fills both for modes whose mean, sd, n and
// tentative are set; sorts by mean.
void FinishModes(std::vector<ModeInfo>& modes);
}  // namespace internal

}  // namespace a3p::core
