// Service: the daemon's state and its one writer. It owns the Store and an in-memory task state
// per (robot, task): the A³P table, the report-id hashes, the open episodes and the dashboard
// history.
//
// Data flow of a write (Ingest): the request was validated at the edge; its rows join the queue of
// the writer thread, which takes every queued request at once (group commit), drops report ids it
// has already seen, appends the rest to the log in one transaction, commits, applies them to the
// in-memory tables, and only then wakes the requests up. Acknowledged means committed. Reads
// (WithTask) take the task's lock and never touch the disk.
//
// Start-up: per task, the latest snapshot (table state up to a log id), the report-id hashes
// stored with the snapshots, then the log tail replayed. A table is a deterministic function of its
// log, so Rebuild() (replay of the whole log) gives the same tables bit for bit.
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
#include "core/episode.h"
#include "core/table.h"
#include "server/id_set.h"
#include "storage/store.h"

namespace a3p::server {

// One reported step, validated (server/wire.h).
struct StepIn {
  std::string state;
  std::optional<std::string> approach;
  double duration = 0.0;
  std::optional<std::string> report_id;
  std::optional<std::string> episode;
  std::optional<std::string> next_state;
  std::optional<std::string> at;
  bool end = false;
};

struct StateDefinition {
  std::string state;
  std::vector<std::string> approaches;  // empty: a plain state
  bool terminal = false;
};

// The optional declared shape of a task (PUT /v1/robots/{r}/tasks/{t}).
struct TaskDefinition {
  std::optional<std::string> start;
  std::vector<StateDefinition> states;
  core::Profile profile = core::Profile::kRobust;
};

struct HistoryPoint {
  std::int64_t at_ms = 0;
  std::int64_t outcomes = 0;
  std::int64_t entries = 0;
};

struct HistoryEvent {
  std::int64_t at_ms = 0;
  std::int64_t log_id = 0;
  core::Event event;
};

// The time series a dashboard draws: bounded in memory, whatever the log's length.
class History {
 public:
  static constexpr std::size_t kMaxPoints = 512;
  static constexpr std::size_t kMaxEvents = 1000;
  // Records the state after one applied row (a point when the minute or the entries change).
  void Record(std::int64_t at_ms, std::int64_t outcomes, std::int64_t entries);
  void AddEvent(HistoryEvent e);
  const std::vector<HistoryPoint>& points() const { return points_; }
  const std::deque<HistoryEvent>& events() const { return events_; }
  void set_points(std::vector<HistoryPoint> p) { points_ = std::move(p); }

 private:
  std::vector<HistoryPoint> points_;
  std::deque<HistoryEvent> events_;
};

struct TaskState {
  mutable std::mutex mu;  // guards everything below but id, robot, task
  std::int64_t id = 0;
  std::string robot;
  std::string task;
  std::unique_ptr<core::Table> table;
  std::optional<TaskDefinition> definition;
  IdSet ids;                                                 // report-id hashes of the whole log
  std::vector<std::uint64_t> new_ids;                        // ... of rows since the last snapshot
  std::map<std::string, core::EpisodeAccumulator> episodes;  // open episodes
  History history;
  std::int64_t applied_upto = 0;  // last log id applied
  std::int64_t log_rows = 0;      // rows of the log applied (steps, plain ones included)
  std::int64_t since_snapshot = 0;
  std::int64_t created_ms = 0;
  // Changes whenever the task's memory does (unique across tasks and their re-creations): what
  // answer caches key on.
  std::uint64_t version = 0;
};

struct IngestResult {
  std::int64_t accepted = 0;
  std::int64_t duplicates = 0;
  std::vector<core::Event> events;
};

struct TaskSummary {
  std::string robot;
  std::string task;
  std::string profile;
  std::int64_t outcomes = 0;
  std::int64_t entries = 0;
  std::int64_t states = 0;
  std::int64_t created_ms = 0;
  std::int64_t last_ms = 0;
};

struct ServiceOptions {
  std::int64_t snapshot_every = 100000;  // rows per task between snapshots
  std::size_t max_group_rows = 50000;    // rows per group commit at most
  std::size_t max_open_episodes = 4096;  // per task; the oldest is dropped beyond
  std::uint64_t explore_seed = 0;        // 0: seeded from the clock
};

struct ImportRow {
  std::string robot;
  std::string task;
  StepIn step;
};

struct ImportResult {
  std::int64_t accepted = 0;
  std::int64_t duplicates = 0;
  std::int64_t tasks = 0;
};

class Service;

// One streamed import: rows are appended inside one transaction, which holds the writer off
// until Finish() or Abort(). Finish commits and then applies the rows (read back from the log, so
// memory stays flat whatever the file's size). The rows of an episode must be contiguous and in
// order: an episode ends where the next row of its task names another episode, or at the end of
// the import (its last row is held back one row to mark it so).
class ImportSession {
  // The rows are applied to a staged copy of each task's memory while they stream in.
 public:
  ImportSession(const ImportSession&) = delete;
  ImportSession& operator=(const ImportSession&) = delete;
  ~ImportSession();  // aborts if neither Finish nor Abort was called
  Status Add(ImportRow row);
  StatusOr<ImportResult> Finish();
  void Abort();

 private:
  friend class Service;
  explicit ImportSession(Service* s);
  Service* service_;
  std::unique_lock<std::mutex> lock_;  // the store
  bool open_ = false;
  struct Task {
    std::int64_t id = 0;
    std::shared_ptr<TaskState> state;  // null for a task this import creates
    // The task's memory with the imported rows applied as they are inserted: swapped in at
    // Finish (after the commit), dropped on Abort, so nothing is read back from the log.
    std::unique_ptr<TaskState> staged;
    std::optional<storage::LogRow> held;  // the last row of an episode still open
  };
  Status Insert(Task& task, storage::LogRow& row);
  std::vector<storage::EventRecord> events_;  // caused by the staged rows
  std::map<std::pair<std::string, std::string>, Task> tasks_;
  ImportResult result_;
  Task* last_ = nullptr;  // the task of the previous row
  std::string last_robot_, last_task_;
  std::int64_t now_ms_ = 0;
};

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
  std::vector<TaskSummary> Tasks(const std::optional<std::string>& robot = std::nullopt) const;

  // Stores a definition (creating the task); a change of profile rebuilds the task's table from
  // its log with the new profile.
  Status PutDefinition(const std::string& robot, const std::string& task, TaskDefinition def,
                       const std::string& canonical_json);
  Status DeleteTask(const std::string& robot, const std::string& task);

  std::unique_ptr<ImportSession> BeginImport();

  // Replays every task's whole log into fresh tables and rewrites the derived data.
  Status Rebuild();
  // Writes a snapshot of every task with rows since its last one.
  Status SnapshotAll();

  // Two uniforms for the exploration rule, from the service's own generator.
  std::pair<double, double> Uniforms();

  bool ready() const { return ready_; }

  // The task's current version (TaskState::version); NotFound for an unknown task.
  StatusOr<std::uint64_t> Version(const std::string& robot, const std::string& task) const;

  struct Stats {
    std::int64_t outcomes_ingested = 0;
    std::int64_t commits = 0;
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
  void WriterLoop();
  void CommitGroup(std::vector<Job*>& jobs);
  // Applies one logged row to a task's memory. REQUIRES: the task's lock.
  void ApplyRow(TaskState& t, const storage::LogRow& row,
                std::vector<storage::EventRecord>* events);
  // REQUIRES: store_mu_ held. Writes the task's snapshot if rows came since the last one.
  Status Snapshot(TaskState& t);
  Status ReplayLog(TaskState& t, std::int64_t after);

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
  std::atomic<std::uint64_t> next_version_{1};
};

// Milliseconds since the Unix epoch.
std::int64_t NowMs();

}  // namespace a3p::server
