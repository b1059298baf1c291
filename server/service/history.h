// History: what a dashboard draws of one task's learning (GET .../history), bounded in memory
// whatever the log's length.
//
// Sampling: a point every `stride` outcomes (1 at first). When the points pass kMaxPoints, the
// stride doubles and only the first point of each new stride's bucket stays, so the points stay
// evenly spaced in outcomes over the whole log: about kMaxPoints / 2 .. kMaxPoints of them for
// any length, each a function of the log up to it (a rebuild samples the same points). A point
// holds the task's counters and every pair's counted modes and Q. Some also hold the risk-optimal
// policy from the start state at kRiskLevels: points where the entries changed since the last
// point with policies, and every kPolicyEvery-th point of the grid, when the task graph is small
// enough (kMaxPolicyStates, kMaxPolicyCandidates). A search costs milliseconds to seconds, so the
// writer never runs one: it keeps the point's model (`pending`) and a background worker
// (server/service/history_worker.h) searches it with no lock held and fills the point in. The
// result is a function of the model alone (no time budget: the size bounds decide), and a
// snapshot keeps a pending point's model (core/model_codec.h), so a restart or a rebuild fills in
// the same.
//
// The newest kRecent durations of each pair are kept too (what a histogram shows).
//
// Events (new, merged, split, retired modes; drift; definition changes) are kept apart, the
// newest kMaxEvents.
//
// Thread safety: not safe for concurrent use; the task's lock guards it.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/table.h"
#include "core/task_model.h"

namespace a3p::server {

// Floats: a point holds many of them, and a chart needs no more than 7 digits.
struct ModeSample {
  float mean = 0, sd = 0, probability = 0;
  bool outlier = false;
};

struct PairSample {
  std::uint32_t pair = 0;  // index into History::pairs()
  std::int64_t n = 0;
  float q = 0;
  std::vector<ModeSample> modes;  // counted modes only (tentative ones are not entries)
};

struct PolicySample {
  float risk = 0;
  float expected_time = 0, cvar = 0;
  std::vector<std::uint32_t> choices;  // the chosen pair of each reachable state
};

// What a point's policies are searched from: the task's model as that point saw it.
struct PendingPolicies {
  core::TaskModel model;
};

// A searched policy, its choices by name (the worker has no pair indices).
struct SearchedPolicy {
  float risk = 0, expected_time = 0, cvar = 0;
  std::vector<std::pair<std::string, std::string>> choices;  // (state, approach)
};

struct HistoryPoint {
  std::int64_t at_ms = 0;        // when its outcome happened: the row's `at`, else its arrival
  std::int64_t received_ms = 0;  // when the daemon took its outcome
  std::int64_t log_id = 0;
  std::int64_t outcomes = 0;
  std::int64_t entries = 0;
  std::vector<PairSample> pairs;
  std::vector<PolicySample> policies;              // empty when not computed (see above)
  std::shared_ptr<const PendingPolicies> pending;  // set until its policies are searched
};

struct HistoryEvent {
  std::int64_t at_ms = 0;
  std::int64_t log_id = 0;
  core::Event event;
  bool definition = false;  // a new definition of the task, not a table event
};

class History {
 public:
  static constexpr std::size_t kMaxPoints = 128;
  static constexpr std::size_t kMaxEvents = 1000;
  static constexpr std::array<double, 3> kRiskLevels = {0.0, 0.5, 1.0};
  static constexpr double kMaxPolicyCandidates = 1024;
  static constexpr std::size_t kMaxPolicyStates = 64;
  static constexpr std::int64_t kPolicyEvery = 8;
  static constexpr std::size_t kRecent = 256;

  // After one applied log row: samples a point when the outcomes crossed the next stride.
  // `start` is the definition's start state, when it names one the table has; `at_ms` when the
  // row's step happened (its `at`, else its arrival), `received_ms` when it arrived.
  void Record(const core::Table& table, const std::optional<std::string>& start, std::int64_t at_ms,
              std::int64_t received_ms, std::int64_t log_id);
  void AddEvent(HistoryEvent e);

  // How many points' policies are still to be searched.
  std::size_t PendingCount() const;
  // The models of the points whose policies are still to be searched.
  std::vector<std::shared_ptr<const PendingPolicies>> Pending() const;
  // The policies at kRiskLevels of a pending model (none when the search failed); nullopt when
  // `cancelled` said stop.
  static std::optional<std::vector<SearchedPolicy>> Search(const PendingPolicies& p,
                                                           const std::function<bool()>& cancelled);
  // Fills the point that waits for `model` (gone, filled already, or rebuilt since with another
  // model: nothing). Whether a point changed.
  bool Fill(const std::shared_ptr<const PendingPolicies>& model,
            const std::vector<SearchedPolicy>& policies);

  // One learning outcome's duration, kept among the pair's newest kRecent (the histogram under
  // a pair's modes).
  void AddDuration(const std::string& state, const std::string& approach, double seconds);

  const std::vector<HistoryPoint>& points() const { return points_; }
  const std::deque<HistoryEvent>& events() const { return events_; }
  const std::vector<std::pair<std::string, std::string>>& pairs() const { return pairs_; }
  std::int64_t stride() const { return stride_; }
  // Per pair (index into pairs()), its newest durations, oldest first.
  std::vector<std::vector<float>> recent() const;
  // Drift events among events().
  std::int64_t drift_events() const { return drift_events_; }
  // The latest time a step of the task happened (its rows' `at`, else their arrival; 0: none).
  std::int64_t last_at_ms() const { return last_at_ms_; }

  // Snapshot codec (server/service/snapshot.cc).
  void Encode(std::string* out) const;
  bool Decode(std::string_view bytes);

 private:
  std::uint32_t PairIndex(const std::string& state, const std::string& approach);
  HistoryPoint Sample(const core::Table& table, const std::optional<std::string>& start,
                      std::int64_t at_ms, std::int64_t received_ms, std::int64_t log_id,
                      bool with_policies);

  std::vector<HistoryPoint> points_;
  std::deque<HistoryEvent> events_;
  std::vector<std::pair<std::string, std::string>> pairs_;  // (state, approach), first seen first
  struct Ring {
    std::vector<float> values;  // at most kRecent
    std::size_t next = 0;       // where the next one goes once full
  };
  std::vector<Ring> recent_;  // per pair
  std::int64_t stride_ = 1;
  std::int64_t last_at_ms_ = 0;
  std::int64_t drift_events_ = 0;
  std::int64_t policy_entries_ = -1;  // the entries at the last point with policies
};

}  // namespace a3p::server
