// Service: the daemon's state and its one writer. It owns the Store and a TaskState per (robot,
// task) (server/task_state.h).
//
// Data flow of a write (Ingest): the request was validated at the edge; its rows join the queue of
// the writer thread, which takes every queued request at once (group commit), drops report ids it
// has already seen, appends the rest to the log in one transaction, commits, applies them to the
// in-memory tables, tells the change feed, and only then wakes the requests up. Acknowledged means
// committed. Reads (WithTask, Model) take the task's lock and never touch the disk. Imports:
// server/import_session.h.
//
// Start-up: per task, the latest snapshot (table state up to a log id), the report-id hashes
// stored with the snapshots, then the log tail replayed. A table is a deterministic function of its
// log, so Rebuild() (replay of the whole log) gives the same tables bit for bit.
//
// Snapshots are derived data: one that cannot be written is retried at the next chance (the rows
// since the last one stay counted) and counted in Stats::snapshot_failures; nothing is lost.
//
// Thread safety: all public methods are safe to call from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

#include "a3p/status.h"
#include "core/task_model.h"
#include "server/change_feed.h"
#include "server/clock.h"
#include "server/task_state.h"
#include "server/types.h"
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
  Clock clock = SystemNowMs;       // what received_ms and created_at are stamped with
};

class ImportSession;

class Service {
 public:
  static StatusOr<std::unique_ptr<Service>> Open(std::unique_ptr<storage::Store> store,
                                                 ServiceOptions options = {});
  ~Service();  // finishes the queue, writes snapshots
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Appends the steps (atomically: all or none), applies them, returns once they are durable.
  StatusOr<IngestResult> Ingest(const std::string& robot, const std::string& task,
                                std::vector<StepIn> steps);

  // Runs fn under the task's lock. NotFound for an unknown task.
  Status WithTask(const std::string& robot, const std::string& task,
                  const std::function<void(const TaskState&)>& fn) const;
  // The task graph of the task's table (start state from its definition, when it names one),
  // built under the task's lock; the policy maths then runs without it. NotFound for an unknown
  // task, FailedPrecondition for one without outcomes.
  StatusOr<core::TaskModel> Model(const std::string& robot, const std::string& task) const;
  std::vector<TaskSummary> Tasks(const std::optional<std::string>& robot = std::nullopt) const;

  // Stores a definition (creating the task); a change of profile rebuilds the task's table from
  // its log with the new profile.
  // `then` runs on the task as stored, before any other write can change it (the PUT's answer).
  Status PutDefinition(const std::string& robot, const std::string& task, TaskDefinition def,
                       const std::string& canonical_json,
                       const std::function<void(const TaskState&)>& then = {});
  Status DeleteTask(const std::string& robot, const std::string& task);

  std::unique_ptr<ImportSession> BeginImport();

  // Replays every task's whole log into fresh tables and rewrites the derived data.
  Status Rebuild();
  // Writes a snapshot of every task with rows since its last one.
  Status SnapshotAll();

  // What changed, in order (GET /v1/events).
  const ChangeFeed& changes() const { return changes_; }

  // Two uniforms for the exploration rule, from the service's own generator.
  std::pair<double, double> Uniforms();

  bool ready() const { return ready_; }

  // The task's current version (TaskState::version); NotFound for an unknown task.
  StatusOr<std::uint64_t> Version(const std::string& robot, const std::string& task) const;

  struct Stats {
    std::int64_t outcomes_ingested = 0;
    std::int64_t commits = 0;
    std::int64_t snapshot_failures = 0;
    std::int64_t drift_events = 0;  // found while applying outcomes (live or replayed at start)
    std::vector<double> commit_seconds;  // since the last call
    std::vector<double> group_rows;      // since the last call
  };
  // Counters for /metrics; drains the per-commit samples.
  Stats TakeStats();

 private:
  friend class ImportSession;
  struct Job {
    std::shared_ptr<TaskState> task;
    std::vector<storage::LogRow> rows;
    std::promise<StatusOr<IngestResult>> done;
  };

  Service(std::unique_ptr<storage::Store> store, ServiceOptions options);
  Status Load();
  Status LoadTask(const storage::TaskRecord& rec, bool rebuild);
  std::shared_ptr<TaskState> Find(const std::string& robot, const std::string& task) const;
  StatusOr<std::shared_ptr<TaskState>> FindOrCreate(const std::string& robot,
                                                    const std::string& task);
  // REQUIRES: store_mu_ held (so the answer is the current, unretired state).
  StatusOr<std::shared_ptr<TaskState>> FindOrCreateLocked(const std::string& robot,
                                                          const std::string& task);
  // Points jobs whose task was deleted since they were queued at the task's current state.
  // REQUIRES: store_mu_ held. Jobs that cannot be placed are answered and removed.
  void Reresolve(std::vector<Job*>& jobs);
  // OK when the robot may have one more task.
  Status RoomForTask(const std::string& robot) const;
  // Whether the steps fit the task's size limits; the reason when not. Takes the task's lock.
  Status CheckLimits(const TaskState& t, const std::vector<storage::LogRow>& rows) const;
  void WriterLoop();
  void CommitGroup(std::vector<Job*>& jobs);
  // Applies one logged row to a task's memory. REQUIRES: the task's lock.
  void ApplyRow(TaskState& t, const storage::LogRow& row,
                std::vector<storage::EventRecord>* events);
  // REQUIRES: store_mu_ and t.mu held. Writes the task's snapshot if rows came since the last one.
  Status Snapshot(TaskState& t);
  // Snapshot() when the task is due for one; a failure is counted, not fatal (see above).
  void SnapshotIfDue(TaskState& t);
  // Appends derived events in their own transaction; a failure loses nothing a replay would not
  // make again. REQUIRES: store_mu_ held.
  void StoreEvents(const std::vector<storage::EventRecord>& events);
  // A commit of `rows` new outcomes (a group of posts, or an import) for /metrics.
  void CountCommit(std::size_t rows, double seconds);
  Status ReplayLog(TaskState& t, std::int64_t after);
  // Tells the change feed of a task's new outcomes and table events. REQUIRES: t.mu held.
  void PublishOutcomes(const TaskState& t, const std::vector<storage::EventRecord>& events,
                       std::size_t from);
  void Publish(std::shared_ptr<TaskState> t);

  std::unique_ptr<storage::Store> store_;
  ServiceOptions options_;
  mutable std::mutex store_mu_;  // every call into store_

  mutable std::shared_mutex tasks_mu_;
  std::map<std::pair<std::string, std::string>, std::shared_ptr<TaskState>> tasks_;

  std::mutex queue_mu_;
  std::condition_variable queue_cv_;
  std::deque<Job*> queue_;
  bool stopping_ = false;
  std::thread writer_;

  std::mutex rng_mu_;
  std::mt19937_64 rng_;

  mutable std::mutex stats_mu_;
  Stats stats_;
  std::atomic<bool> ready_{false};
  ChangeFeed changes_;
  std::atomic<std::uint64_t> next_version_{1};
};

}  // namespace a3p::server
