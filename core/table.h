// Table: the A³P table of one (robot, task), the paper's "Q-table" grown with outcome modes.
//
// Per (state, approach) it keeps the outcome-mode learner of the task's profile, the number of
// outcomes, the Q-value of tabular Q-learning (docs/learning.md, the "traditional" baseline: reward
// = -duration, reported as expected time-to-go, Q <- Q + alpha (d + min_a' Q(s', a') - Q)) and the
// observed next-state counts that make the task graph.
//
// Apply() is the only mutator; a table is a deterministic function of the outcomes applied to it,
// in order (replay gives the same table bit for bit, see Equals).
//
// Thread safety: not safe for concurrent use; the owner serialises access.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "a3p/status.h"
#include "core/learner.h"

namespace a3p::core {

// The key of "the task ended" in next-state counts; ids are never empty.
inline const std::string kEnd;

// One learning outcome: a duration of an approach in a learning state. REQUIRES (validated at
// the edge): ids match docs/contract.md §1; 0 < duration <= 1e7; finite.
struct Outcome {
  std::string state;
  std::string approach;
  double duration = 0.0;
  std::optional<std::string> next_state;  // the state the task moved to, if known
  bool end = false;                       // the task ended after this step
};

enum class EventKind { kModeCreated, kModeMerged, kModeSplit, kModeRetired, kDrift };
std::string_view EventKindName(EventKind k);
// The kind of a name EventKindName gives; nullopt for any other text.
std::optional<EventKind> ParseEventKind(std::string_view name);

// A change of a pair's counted modes, as reported to clients and kept for dashboards.
struct Event {
  EventKind kind;
  std::string state;
  std::string approach;
  double mean = 0.0;               // the mode that appeared, or the mode the others merged into;
                                   // for a drift, the mean after the change
  std::int64_t entries = 0;        // the table's entries after the change
  std::optional<DriftInfo> drift;  // kDrift: what changed
};

struct TableOptions {
  double q_alpha = 0.1;
  double q_gamma = 1.0;
  LearnerOptions learner;
};

class PairEntry {
 public:
  PairEntry(Profile profile, const LearnerOptions& options);
  PairEntry(const PairEntry& other);
  PairEntry(PairEntry&&) = default;
  PairEntry& operator=(const PairEntry&) = delete;

  std::int64_t n() const { return n_; }
  double q() const { return q_; }
  const ModeLearner& learner() const { return *learner_; }
  std::vector<ModeInfo> modes() const { return learner_->Modes(); }
  const std::map<std::string, std::int64_t>& next_counts() const { return next_; }
  // next state -> probability; kEnd for the end of the task.
  std::map<std::string, double> next_probabilities() const;
  bool Equals(const PairEntry& o) const;

 private:
  friend class Table;
  std::unique_ptr<ModeLearner> learner_;
  std::int64_t n_ = 0;
  double q_ = 0.0;
  std::map<std::string, std::int64_t> next_;
  std::vector<ModeInfo> confirmed_;  // the counted modes at the last change of shape
};

class Table {
 public:
  explicit Table(Profile profile, TableOptions options = {});
  Table(const Table& other) = default;
  Table(Table&&) = default;
  Table& operator=(const Table&) = delete;

  // Learns one outcome; appends to *events the changes of counted modes it caused.
  void Apply(const Outcome& outcome, std::vector<Event>* events = nullptr);

  Profile profile() const { return profile_; }
  const TableOptions& options() const { return options_; }
  // state -> approach -> entry, sorted by id.
  const std::map<std::string, std::map<std::string, PairEntry>>& states() const { return states_; }
  const PairEntry* Find(const std::string& state, const std::string& approach) const;
  // The number of counted modes over all pairs: the paper's Fig. 5.
  std::int64_t entries() const { return entries_; }
  std::int64_t outcomes() const { return outcomes_; }
  // The value of a state for Q-learning: min over its approaches of Q; 0 for an unknown state.
  double StateValue(const std::string& state) const;
  // States reported as some outcome's next state.
  bool IsNamedAsNext(const std::string& state) const { return named_next_.contains(state); }
  // Whether any outcome so far named a next state (docs/contract.md §3: then a step without one
  // ends the task).
  bool uses_next_states() const { return !named_next_.empty(); }

  bool Equals(const Table& other) const;

  // Snapshots (core/codec.h): Decode(Encode()) equals this table bit for bit.
  std::string Encode() const;
  static StatusOr<Table> Decode(std::string_view bytes);

 private:
  Profile profile_;
  TableOptions options_;
  std::map<std::string, std::map<std::string, PairEntry>> states_;
  std::map<std::string, std::int64_t> named_next_;
  std::int64_t entries_ = 0;
  std::int64_t outcomes_ = 0;
};

}  // namespace a3p::core
