// TaskModel: the task graph a table implies, and the remaining-time distribution of a policy.
//
// Nodes are learning states; each approach has a duration mixture (all of its observed mass, as
// the learner's Mixture() gives it, failure modes flagged) with the sample counts behind it and
// next-state probabilities (observed counts; -1 is the end). A state with no approaches (named as a
// next state but never reported) ends the task. The duration of a step and the state it leads to
// are taken as independent, as in the paper's table.
//
// Remaining time is propagated forward in steps: a mixture of "time so far" sits on each state,
// and each step convolves it with the chosen approach's duration mixture and spreads it over the
// next states (the convolution of Gaussians adds means and variances). Components under 1e-9
// weight are pruned (their mass is reported), identical ones merged, and past max_components per
// state the closest neighbours are merged by moments (mean and variance kept): exact for the
// corridor, an approximation for large graphs, reported as such. Cycles (retry loops) need no
// special case: the mass still in flight shrinks geometrically each round and is pruned, or cut
// at max_steps, with the cut mass reported in `unfinished`.
#pragma once

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "a3p/status.h"
#include "core/risk.h"
#include "core/table.h"

namespace a3p::core {

struct ApproachModel {
  std::string name;
  std::vector<Component> duration;           // all observed mass (ModeLearner::Mixture)
  std::vector<std::pair<int, double>> next;  // state index (-1: end), probability
  std::int64_t n = 0;                        // durations the mixture is learned from
  std::int64_t outliers = 0;                 // of them, in failure modes
  // `duration` with at most kConvolvedComponents components (Ward merges of neighbours with the
  // same outlier flag: mean and variance kept), used by RemainingTime wherever a step is not
  // the whole remaining time (a mixture before it, or states after it); a step from a single
  // point that ends the task uses `duration` itself, so one-step answers are exact.
  std::vector<Component> convolved{};
  // The longest duration learned; infinite for a model not learned from durations (a domain's
  // truth), whose figures are never called extrapolated.
  double longest = std::numeric_limits<double>::infinity();
};

inline constexpr std::size_t kConvolvedComponents = 8;

struct StateModel {
  std::string name;
  std::vector<ApproachModel> approaches;  // sorted by name; empty: the task ends here
};

struct TaskModel {
  std::vector<StateModel> states;  // sorted by name
  int start = -1;
  // The index of a state, or -1.
  int Index(const std::string& state) const;
};

// Sorts a mixture by mean, merges identical components, then merges the closest neighbours by
// moments until at most `cap` remain (setting *approximated when it merged any). O(n log n).
void CompactMixture(std::vector<Component>& mix, int cap, bool* approximated);

// Builds the model of a table. The start state is `start` when given, else the state that opens
// episodes: one never named as a next state (the one with most outcomes if several, or if every
// state is named, the one with most outcomes). FailedPrecondition for an empty table, NotFound
// for an unknown `start`.
StatusOr<TaskModel> ModelFromTable(const Table& table,
                                   const std::optional<std::string>& start = std::nullopt);

struct PropagationOptions {
  double prune_weight = 1e-9;
  int max_components = 512;
  int max_steps = 10000;
  // Asked between steps (and by the policy search between evaluations): true stops the work
  // early. The caller that set it knows the answer is then incomplete and discards it.
  std::function<bool()> cancelled;
  bool Cancelled() const { return cancelled && cancelled(); }
};

struct Distribution {
  std::vector<Component> mixture;
  double pruned = 0.0;        // mass dropped as components under prune_weight
  double unfinished = 0.0;    // mass still in the graph at max_steps
  bool approximated = false;  // components were merged by moments
};

// A policy: one approach index per state, -1 where none is chosen.
using Policy = std::vector<int>;

// The approach `policy` chooses in `state`, or nullptr where it chooses none (the task ends
// there).
inline const ApproachModel* Chosen(const TaskModel& model, const Policy& policy,
                                   std::size_t state) {
  const int choice = state < policy.size() ? policy[state] : -1;
  const auto& approaches = model.states[state].approaches;
  return choice < 0 || static_cast<std::size_t>(choice) >= approaches.size()
             ? nullptr
             : &approaches[static_cast<std::size_t>(choice)];
}

// The remaining time from `from` under `policy`. A state on the way with no chosen approach (or
// none at all) ends the task there. REQUIRES: from is a valid index.
Distribution RemainingTime(const TaskModel& model, const Policy& policy, int from,
                           const PropagationOptions& options = {});

struct TimeMoments {
  double mean = 0.0;
  double variance = 0.0;
};

// The exact mean and variance of the remaining time from `from` under `policy`, cycles included,
// from two sparse linear systems over the states (E = mu + P E; S = m2 + 2 mu o (P E) + P S,
// with S the second moment): a check on RemainingTime that no pruning or merging touches, and
// the policy search's cheap score on large or cyclic graphs (core/policy.h). Its cost grows
// with the transitions, not the states squared.
// FailedPrecondition when some reachable loop never ends (I - P singular).
StatusOr<TimeMoments> ExactMoments(const TaskModel& model, const Policy& policy, int from);

}  // namespace a3p::core
