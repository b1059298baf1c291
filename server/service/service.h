// Service: the daemon's state and its write queue. It owns the Ledger (server/service/ledger.h:
// the Store and a TaskState per (robot, task)) and the queue of writes.
//
// Data flow of a write (Ingest): the request was validated at the edge; its rows join the write
// queue. The request at the queue's front leads: on its own thread it takes the queued requests
// (group commit), drops report ids already seen, appends the rest to the log in one transaction,
// commits, applies them to the in-memory tables, tells the change feed, and only then wakes the
// others of its group and the next leader. One leader at a time, so writes stay serial; a post
// alone never changes thread. Acknowledged means committed. Reads (WithTask, Model) take the task's
// lock and never touch the disk. Imports: server/service/import_session.h.
//
// Start-up: per task, the latest snapshot (table state up to a log id), the report-id hashes
// stored with the snapshots, then the log tail replayed. A table is a deterministic function of its
// log, so Rebuild() (replay of the whole log) gives the same tables bit for bit.
//
// Snapshots are derived data: one that cannot be written is retried at the next chance (the rows
// since the last one stay counted) and counted in Stats::snapshot_failures; nothing is lost.
//
// A node of a cluster (an Ownership given to Open: docs/ops.md, "Running a cluster") loads a task
// when it takes the task's lease, not at start, and answers for the tasks it holds only: Place
// says where a task's requests go. Its store is fenced (storage/fenced_store.h), so what it
// writes for a task is the holder's only.
//
// Thread safety: all public methods are safe to call from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "a3p/random.h"
#include "a3p/status.h"
#include "core/task_model.h"
#include "server/service/backup_copy.h"
#include "server/service/change_feed.h"
#include "server/service/ledger.h"
#include "server/service/ownership.h"
#include "server/service/task_state.h"
#include "server/service/types.h"
#include "storage/store.h"

namespace a3p::server {

class ImportSession;

class Service {
 public:
  // `own`: this node's part of a cluster, whose fence `store` carries (null: a daemon alone).
  static StatusOr<std::unique_ptr<Service>> Open(std::unique_ptr<storage::Store> store,
                                                 ServiceOptions options = {},
                                                 std::shared_ptr<Ownership> own = nullptr);
  ~Service();  // finishes the queue, writes snapshots
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Where the task's requests are answered: nullopt for this node (always, alone), else the URL
  // of the node of the cluster that holds the task's lease. A task nobody holds is taken, and
  // loaded from its snapshot and log; `create`: a task that does not exist is made and taken,
  // else it is answered here (not found, or made by a valid write: Ingest and PutDefinition
  // take a new task's lease once the request was checked, so a refused one makes nothing).
  StatusOr<std::optional<std::string>> Place(const std::string& robot, const std::string& task,
                                             bool create);
  // Takes and loads the tasks nobody holds (Ownership::Cluster) of `robot`, of `task`, or all,
  // until `cancelled`: a fleet-wide read of a cluster answers for every task, and a task nobody
  // holds is the asking node's to take, as for any request. The number it could not take, or
  // left for lack of time (0 alone).
  std::size_t AdoptUnheld(const std::optional<std::string>& robot,
                          const std::optional<std::string>& task,
                          const std::function<bool()>& cancelled);
  // The node's cluster part; null alone.
  Ownership* ownership() const { return own_.get(); }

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
  // The tasks in memory (of `robot`), in (robot, task) order; on a node of a cluster, those it
  // answers for.
  std::vector<TaskSummary> Tasks(const std::optional<std::string>& robot = std::nullopt) const;

  // Stores a definition (creating the task); a change of profile rebuilds the task's table from
  // its log with the new profile.
  // `then` runs on the task as stored, before any other write can change it (the PUT's answer).
  Status PutDefinition(const std::string& robot, const std::string& task, TaskDefinition def,
                       const std::function<void(const TaskState&)>& then = {});
  Status DeleteTask(const std::string& robot, const std::string& task);

  // `source`: what the import's rows without a report id are keyed by (empty: no keys).
  std::unique_ptr<ImportSession> BeginImport(std::string source = {});

  // Replays every task's whole log into fresh tables and rewrites the derived data.
  Status Rebuild();
  // Writes a snapshot of every task with rows since its last one.
  Status SnapshotAll();

  // A consistent copy of the database (server/service/backup_copy.h).
  StatusOr<std::unique_ptr<BackupCopy>> Backup() { return backups_.Take(); }

  // What changed, in order (GET /v1/events).
  const ChangeFeed& changes() const { return ledger_.changes(); }
  ChangeFeed& changes() { return ledger_.changes(); }  // another node's, relayed (ChangeRelay)

  // Two uniforms for the exploration rule, from the service's own generator.
  std::pair<double, double> Uniforms();

  bool ready() const { return ready_; }

  // The task's current version (TaskState::version; `with_history`: one that also changes when a
  // history point's policies are filled in); NotFound for an unknown task.
  StatusOr<std::uint64_t> Version(const std::string& robot, const std::string& task,
                                  bool with_history = false) const;

  // Counters for /metrics; drains the per-commit samples.
  WriteStats TakeStats() { return ledger_.TakeStats(); }

 private:
  // A post's rows waiting in the write queue. The first job in the queue leads: its thread commits
  // the group at the front for every job in it (LevelDB's writer queue), so most posts never change
  // thread; the others wait on their own `state` until a leader did theirs or made them lead.
  // Waiting on the job itself, not on a condition of the queue's lock, a follower that wakes takes
  // no lock (under a condition variable, every one of a group's followers woke into the lock the
  // leader still held). Shared: the leader may still be telling a job after its post returned.
  struct Job {
    enum State : int { kWaiting, kDone, kLead };
    std::shared_ptr<TaskState> task;
    std::vector<storage::LogRow> rows;
    StatusOr<IngestResult> result = IngestResult{};  // set by the group's leader, before kDone
    std::atomic<int> state{kWaiting};
  };

  Service(std::unique_ptr<storage::Store> store, ServiceOptions options,
          std::shared_ptr<Ownership> own);
  // Place's work when the task is not this node's yet. REQUIRES: the store lock (it serialises
  // the takes: a take of a lease held already gives it a new epoch).
  StatusOr<std::optional<std::string>> PlaceLocked(const std::string& robot,
                                                   const std::string& task, bool create);
  // The refusal of a write whose task another node took since the request was placed.
  static Status ElsewhereNow(const std::string& robot, const std::string& task,
                             const std::string& url);
  // Whether this node may write the task now (always, alone).
  bool Writable(const TaskState& t) const { return !own_ || own_->EpochOf(t.id).has_value(); }
  // Start-up and rebuilds (service_load.cc). Load takes the store lock; LoadTask (the task's
  // memory from its snapshot and log, or from its whole log) and ReplayLog REQUIRE it.
  Status Load();
  Status LoadTask(const storage::TaskRecord& rec, bool rebuild);
  // Applies the log after `after`; `stored`: events past `after` already stored (definitions),
  // oldest first, placed into the history in log order.
  Status ReplayLog(TaskState& t, std::int64_t after,
                   const std::vector<storage::EventRecord>& stored = {});
  // Points jobs whose task was deleted since they were queued at the task's current state.
  // REQUIRES: the store lock. Jobs that cannot be placed are answered and removed.
  void Reresolve(std::vector<Job*>& jobs);
  // Whether the steps fit the task's size limits; the reason when not. Takes the task's lock.
  Status CheckLimits(const TaskState& t, const std::vector<storage::LogRow>& rows) const;
  // Commits the group at the queue's front, then tells its jobs and the next leader.
  // REQUIRES: `self` is the queue's front; queue_mu_ not held.
  void Lead(const std::shared_ptr<Job>& self);
  // Pops the group, names the next leader and tells the group's jobs: Lead's last step, run
  // however Lead ends.
  void HandOff(const std::shared_ptr<Job>& self, std::vector<std::shared_ptr<Job>>& group) noexcept;
  // Sets each job's result. REQUIRES: the jobs' thread leads.
  void CommitGroup(std::vector<Job*>& jobs);

  std::shared_ptr<Ownership> own_;  // first: the ledger's store calls its fence
  Ledger ledger_;
  const ServiceOptions& options_;  // ledger_'s

  std::mutex queue_mu_;
  std::deque<std::shared_ptr<Job>> queue_;
  bool stopping_ = false;
  std::condition_variable drained_;  // queue_ became empty

  std::mutex rng_mu_;
  Rng rng_;

  std::atomic<bool> ready_{false};
  Backups backups_;
};

}  // namespace a3p::server
