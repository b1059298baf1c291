// Ledger: the outcome log's store and the task states applied from it — the parts every write
// is made of, shared by the writer (server/service/service.h: posts, definitions, deletions,
// start-up) and by imports (server/service/import_session.h).
//
// Two kinds of lock:
//  - the store lock (`mu()`): every call into `store()`, and every change of which TaskState is
//    current for a (robot, task) (FindOrCreate, Publish, Remove), happen under it, so a write
//    that holds it from its commit until its rows are applied is never interleaved with a
//    DELETE, a PUT's rebuild or another write;
//  - each TaskState's own `mu`: its memory (server/service/task_state.h).
// Lock order: the store lock, then a task's.
//
// Thread safety: the methods say which lock they need; the others are safe from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "server/service/change_feed.h"
#include "server/service/clock.h"
#include "server/service/history_worker.h"
#include "server/service/task_state.h"
#include "storage/store.h"

namespace a3p::server {

struct ServiceOptions {
  std::int64_t snapshot_every = 100000;  // rows per task between snapshots
  std::size_t max_group_rows = 50000;    // rows per group commit at most
  std::size_t max_open_episodes = 4096;  // per task; the oldest is dropped beyond
  // Size limits, checked when a write is admitted (FailedPrecondition beyond): what keeps one
  // task's queries and one robot's listings bounded (docs/api.md, "Limits").
  std::size_t max_tasks_per_robot = 1000;
  std::size_t max_states_per_task = 1000;  // states with outcomes, and next states named
  std::size_t max_approaches_per_state = 256;
  std::uint64_t explore_seed = 0;  // 0: seeded from the clock
  std::string database;            // the file GET /v1/backup copies (empty: none)
  // How long a report id is remembered at least (idempotency; 0: for ever): longer than a robot
  // may hold a report before it resends it (docs/ops.md, "Report ids").
  std::uint32_t report_id_window_s = 30 * 24 * 3600;
  // Log retention (0: the whole log is kept): a snapshot drops the rows it covers received longer
  // ago than this. Rebuilds then start from the snapshot (docs/ops.md, "Log retention").
  std::uint32_t log_retention_s = 0;
  Clock clock = SystemNowMs;  // what received_ms and created_at are stamped with
};

// Counters for /metrics.
struct WriteStats {
  std::int64_t steps_logged = 0;
  std::int64_t commits = 0;
  std::int64_t snapshot_failures = 0;
  std::int64_t drift_events = 0;       // found while applying outcomes (live or replayed at start)
  storage::Store::Counters store;      // the store's link to its database server
  std::vector<double> commit_seconds;  // since the last TakeStats
  std::vector<double> group_rows;      // since the last TakeStats
};

class Ledger {
 public:
  Ledger(std::unique_ptr<storage::Store> store, const ServiceOptions& options);
  Ledger(const Ledger&) = delete;
  Ledger& operator=(const Ledger&) = delete;

  std::mutex& mu() const { return store_mu_; }
  // REQUIRES: mu() held.
  storage::Store& store() { return *store_; }
  const ServiceOptions& options() const { return options_; }
  std::int64_t Now() const { return options_.clock(); }
  // The clock in whole seconds, as report keys are stamped (storage::EntryOf).
  std::uint32_t NowS() const { return static_cast<std::uint32_t>(options_.clock() / 1000); }

  // --- Which state is current for a task ---

  // The current state of a task; null when it has none.
  std::shared_ptr<TaskState> Find(const std::string& robot, const std::string& task) const;
  // The current state, creating the task (stored, empty) when it has none: FailedPrecondition
  // when the robot has its most tasks already. REQUIRES: mu() held.
  StatusOr<std::shared_ptr<TaskState>> FindOrCreate(const std::string& robot,
                                                    const std::string& task);
  // OK when the robot may have one more task. REQUIRES: mu() held, once the database is shared.
  Status RoomForTask(const std::string& robot) const;
  // The database is shared with other nodes (a cluster): a robot's tasks are counted in it,
  // not in this node's memory, which holds this node's only.
  void ShareDatabase() { shared_ = true; }
  // Makes `t` the current state of its task. REQUIRES: mu() held, but at start-up.
  void Publish(std::shared_ptr<TaskState> t);
  // Forgets a task's state (it was deleted). REQUIRES: mu() held.
  void Remove(const std::string& robot, const std::string& task);
  // The current states, of one robot or of all, in (robot, task) order.
  std::vector<std::shared_ptr<TaskState>> All(
      const std::optional<std::string>& robot = std::nullopt) const;
  // A version no task had before (TaskState::version).
  std::uint64_t NextVersion() { return next_version_++; }

  // --- Applying the log ---

  // Applies one logged row to a task's memory; the table events it caused are appended to
  // `events` (null: not kept). REQUIRES: t.mu held. It is NoteReportId then ApplyStep, which an
  // import runs on two threads (server/service/import_session.h).
  void ApplyRow(TaskState& t, const storage::LogRow& row,
                std::vector<storage::EventRecord>* events) {
    NoteReportId(t, row);
    ApplyStep(t, row, events);
  }
  // The row's report id, if any, into the task's set (and its new ids), under the retention
  // window; what the set held of it before (kNo for a row without one).
  IdSet::Found NoteReportId(TaskState& t, const storage::LogRow& row) const;
  // The rest of ApplyRow: the table, episodes, history, version, events. Touches no report id.
  void ApplyStep(TaskState& t, const storage::LogRow& row,
                 std::vector<storage::EventRecord>* events);
  // Tells the change feed of a task's new outcomes and of its table events in events[from..].
  // REQUIRES: t.mu held.
  void PublishOutcomes(const TaskState& t, const std::vector<storage::EventRecord>& events,
                       std::size_t from);
  ChangeFeed& changes() { return changes_; }
  const ChangeFeed& changes() const { return changes_; }

  // --- Derived data: snapshots, events (a replay of the log makes them again) ---

  // Writes the task's snapshot if rows came since the last one, and with a log retention drops
  // the old rows it covers, atomically. REQUIRES: mu() and t.mu held, no transaction open.
  Status Snapshot(TaskState& t);
  // Snapshot() when the task is due for one; a failure is counted and retried at the next
  // chance (the rows since the last one stay counted): nothing is lost. REQUIRES: as Snapshot.
  void SnapshotIfDue(TaskState& t);
  // Appends derived events in their own transaction; a failure loses nothing a replay would not
  // make again. REQUIRES: mu() held.
  void StoreEvents(const std::vector<storage::EventRecord>& events);

  // --- Counters ---

  // A commit of `rows` new outcomes (a group of posts, or an import).
  void CountCommit(std::size_t rows, double seconds);
  // After a commit of outcomes: when the store cannot say whether it happened (DataLoss), the
  // memory can no longer be kept equal to the log, so the daemon stops (exit status 75); a
  // restart rebuilds it from the log, and clients resend what they were not answered (their
  // report ids make that safe).
  static void StopIfUnknown(const Status& commit);
  // The counters; drains the per-commit samples.
  WriteStats TakeStats();

 private:
  std::unique_ptr<storage::Store> store_;
  bool shared_ = false;
  const ServiceOptions options_;
  mutable std::mutex store_mu_;

  mutable std::shared_mutex tasks_mu_;  // the map itself (readers look up without the store lock)
  std::map<std::pair<std::string, std::string>, std::shared_ptr<TaskState>> tasks_;
  std::atomic<std::uint64_t> next_version_{1};

  ChangeFeed changes_;
  std::mutex stats_mu_;
  WriteStats stats_;
  // Searches history policies off the write path (server/service/history_worker.h). Last: it
  // stops first, while what it reads still stands.
  HistoryWorker history_worker_;
};

}  // namespace a3p::server
