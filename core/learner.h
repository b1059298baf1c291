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
// mode made of identical durations; the probabilities of the counted (non-tentative) modes sum
// to 1 and tentative modes have probability 0 - except while no mode is confirmed yet, when all
// modes are tentative and carry provisional probabilities n_k / sum n (so a young pair can still
// be reasoned about).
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
#include "core/moments.h"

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
};

struct ModeInfo {
  double mean = 0.0;
  double sd = 0.0;
  std::int64_t n = 0;
  double probability = 0.0;
  bool outlier = false;    // mean more than 4 sd of the most probable mode above its mean
  bool tentative = false;  // not yet confirmed: listed, not counted, not in probabilities
  friend bool operator==(const ModeInfo&, const ModeInfo&) = default;
};

class ModeLearner {
 public:
  virtual ~ModeLearner() = default;
  // Learns one duration. Returns true when the set of modes may have changed shape (a mode
  // created, merged, split or confirmed), false when the duration only refined one mode.
  // REQUIRES: x finite and > 0 (validated at the edge).
  virtual bool Add(double x) = 0;
  virtual std::vector<ModeInfo> Modes() const = 0;
  // The least sample count over the counted modes: what the exploration rule looks at.
  virtual std::int64_t LeastSampledMode() const = 0;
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
// Fills probability and outlier for modes whose mean, sd, n and tentative are set; sorts by mean.
void FinishModes(std::vector<ModeInfo>& modes);
}  // namespace internal

}  // namespace a3p::core
