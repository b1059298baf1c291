// Store: the durable state of a3pd. The outcome log is the source of truth (append-only, ids in
// log order); tables are derived from it, so snapshots and events can always be rebuilt.
//
// REQUIRES: one caller at a time (the daemon serialises all calls with one mutex); the
// implementation is not safe for concurrent use.
//
// Atomicity: writes between Begin() and Commit() are atomic: after a failed Commit (or a
// Rollback) none of them is stored. Every other write is atomic on its own, inside or outside
// a transaction: the primitives are one statement each, and the operations made of several
// (PutSnapshot, DeleteTask, ClearDerived) are implemented once, here, inside a savepoint over
// the primitives, so a failure (or a crash) between their statements leaves nothing half done.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "storage/report_key.h"

namespace a3p::storage {

// One reported step, as logged.
struct LogRow {
  std::int64_t id = 0;  // position in the log, assigned by InsertOutcome
  std::int64_t task_id = 0;
  std::string state;
  std::optional<std::string> approach;  // absent for a plain state
  double duration = 0.0;
  std::optional<std::string> episode;
  std::optional<std::string> next_state;
  bool end = false;
  std::optional<std::string> report_id;
  ReportKey report_key;           // KeyOfReportId(report_id), when present
  std::optional<std::string> at;  // RFC 3339, as the client sent it
  std::int64_t received_ms = 0;   // when the daemon took it (Unix ms)
  std::int64_t epoch = 0;  // the writer's task lease epoch in a cluster (0: none; not read back)
};

struct TaskRecord {
  std::int64_t id = 0;
  std::string robot;
  std::string task;
  std::string profile;                    // "paper" or "robust"
  std::optional<std::string> definition;  // JSON text, as validated by the server
  std::int64_t created_ms = 0;
  // Log rows up to this id may be gone (DropLogPrefix); 0: the whole log is there. Kept with the
  // task, not only in its snapshot, so that a lost snapshot is never replaced by a replay of
  // what is left of the log.
  std::int64_t compacted_upto = 0;
};

struct SnapshotRecord {
  std::int64_t task_id = 0;
  std::int64_t upto = 0;  // the last log id the snapshot includes
  std::string data;
};

struct EventRecord {
  std::int64_t task_id = 0;
  std::int64_t log_id = 0;  // the outcome that caused it
  std::int64_t at_ms = 0;
  std::string kind;
  std::string state;
  std::string approach;
  double mean = 0.0;
  std::int64_t entries = 0;
  std::string detail;  // opaque bytes (a drift's before/after: core::EncodeDriftInfo); may be empty
};

// A task's lease: which node of a cluster owns the task (docs/ops.md, the PostgreSQL schema's
// `task_leases`).
struct Lease {
  std::string owner;               // the node that holds it
  std::string url;                 // where that node answers
  std::int64_t epoch = 0;          // bumped by every take; a write checks its own
  std::int64_t expires_in_ms = 0;  // by the database's clock; <= 0: expired
};

// Who holds what in a cluster, for the fleet-wide reads of any node (docs/ops.md, "Running a
// cluster"): which nodes to ask, and which tasks nobody answers for.
struct LeaseMap {
  std::vector<std::pair<std::string, std::string>> holders;  // (owner, url) holding any, by owner
  std::vector<std::pair<std::string, std::string>> unheld;   // (robot, task), in that order
};

struct StoreOptions {
  // "normal": a commit survives the process being killed (kill -9); "full": it also survives
  // power loss (fsync per commit, shared by group commit).
  std::string durability = "normal";
  std::int64_t cache_mb = 64;
  // PostgreSQL, a node of a cluster: how long a statement waits for a row lock (0: as long as it
  // takes), and how long a session may sit in an open transaction before the server ends it (0:
  // for ever). A node paused or cut off mid-transaction then holds its lease rows no longer than
  // that, and the others' takes wait no longer than the first (docs/ops.md, "Running a cluster").
  std::int64_t lock_timeout_ms = 0;
  std::int64_t idle_in_transaction_ms = 0;
};

class Store {
 public:
  virtual ~Store() = default;

  virtual Status Begin() = 0;
  // Ok: committed. Any other error: nothing of the transaction is stored (roll back), except
  // DataLoss: whether it was committed cannot be known (the connection to a database server
  // failed during COMMIT and it could not be asked again in time; SQLite: the file is damaged).
  virtual Status Commit() = 0;
  virtual void Rollback() = 0;

  // Within a transaction: appends one row, sets row->id. An engine that keeps report ids unique
  // in the log itself (PostgreSQL: a unique index) leaves a row whose report id the task's log
  // already holds out, with row->id = 0: the caller counts it as a duplicate. (SQLite appends it:
  // idempotency is the memory's there; storage/migrations.h says why.)
  virtual Status InsertOutcome(LogRow* row) = 0;
  // Within a transaction: appends the rows in their order (ids ascending), sets each id (0: left
  // out, as above); on an error, which rows were appended is unknown and the caller rolls back.
  // One statement per several rows where the engine gains by it; by default, one InsertOutcome
  // each.
  virtual Status InsertOutcomes(std::span<LogRow* const> rows) {
    for (LogRow* row : rows) {
      if (Status s = InsertOutcome(row); !s.ok()) return s;
    }
    return OkStatus();
  }
  // Log rows of a task with id > after, in log order, until fn returns false.
  virtual Status ScanOutcomes(std::int64_t task_id, std::int64_t after,
                              const std::function<bool(const LogRow&)>& fn) = 0;
  virtual StatusOr<std::int64_t> CountOutcomes(std::int64_t task_id) = 0;
  // Log compaction (docs/ops.md, "Log retention"): deletes the task's rows in (after, m], m being
  // the last of its rows <= upto received before `received_before_ms`, and at most
  // kMaxDroppedRows of them (the next call goes on), and records m as the task's compacted_upto;
  // returns m, or `after` when none is. Rows in that range received later (a clock that stepped
  // back) go too: the caller's snapshot covers them all. Three statements (find m, delete, note
  // it); the caller holds the transaction that also writes the snapshot.
  static constexpr std::int64_t kMaxDroppedRows = 200000;
  virtual StatusOr<std::int64_t> DropLogPrefix(std::int64_t task_id, std::int64_t after,
                                               std::int64_t upto,
                                               std::int64_t received_before_ms) = 0;

  virtual StatusOr<std::vector<TaskRecord>> Tasks() = 0;
  // How many tasks the robot has in the database (on a cluster: every node's). By default
  // counted from Tasks().
  virtual StatusOr<std::int64_t> CountTasks(const std::string& robot);
  // Creates the task if it does not exist (with `profile`); returns it either way.
  virtual StatusOr<TaskRecord> EnsureTask(const std::string& robot, const std::string& task,
                                          const std::string& profile, std::int64_t now_ms) = 0;
  // The task, if it exists (a node of a cluster asked for a task another node made).
  virtual StatusOr<std::optional<TaskRecord>> FindTask(const std::string& robot,
                                                       const std::string& task) = 0;
  virtual Status SetTaskDefinition(std::int64_t task_id, const std::string& profile,
                                   const std::optional<std::string>& definition) = 0;
  // Drops the task with its log, snapshots and events. Atomic.
  Status DeleteTask(std::int64_t task_id);

  // Replaces the task's snapshot and appends the report keys logged since the previous one (or,
  // with `replace_keys`, replaces all the task's stored keys with them: the keys still remembered
  // after a retention window forgot the others). Atomic: a snapshot is never stored without the
  // keys it covers.
  Status PutSnapshot(const SnapshotRecord& snapshot, std::span<const ReportEntry> report_keys,
                     bool replace_keys = false);
  virtual StatusOr<std::optional<SnapshotRecord>> GetSnapshot(std::int64_t task_id) = 0;
  // The report keys stored with the task's snapshots, oldest first.
  virtual Status ScanReportKeys(std::int64_t task_id,
                                const std::function<void(std::span<const ReportEntry>)>& fn) = 0;
  // Forgets everything derived from the log (snapshots, report keys, table events; a definition's
  // event is kept: no replay makes it): a rebuild starts here. Atomic.
  Status ClearDerived(std::int64_t task_id);

  // Primitives of the composite operations above: one statement each. Savepoints nest inside
  // an open transaction and make one of their own outside it.
  virtual Status Savepoint() = 0;
  virtual Status ReleaseSavepoint() = 0;
  virtual void RollbackToSavepoint() = 0;
  virtual Status WriteSnapshotRow(const SnapshotRecord& snapshot) = 0;
  virtual Status AppendReportKeys(std::int64_t task_id, std::span<const ReportEntry> keys) = 0;
  enum class Rows { kOutcomes, kSnapshot, kReportKeys, kEvents, kTask };
  // Deletes the task's rows of one kind (kTask: the task itself).
  virtual Status DeleteRows(Rows rows, std::int64_t task_id) = 0;

  // --- Task leases (a cluster's ownership, fenced in the data). PostgreSQL's; the defaults
  // answer FailedPrecondition: one SQLite file has one daemon. Times are the database's clock,
  // so that the nodes' clocks play no part.
  //
  // Takes the task's lease for `owner`, with a new epoch, when nobody holds it, it expired, or
  // `owner` holds it already (a restarted node: its earlier incarnation is fenced off); else
  // leaves it. The lease as it stands after. Outside a transaction.
  virtual StatusOr<Lease> TakeLease(std::int64_t task_id, const std::string& owner,
                                    const std::string& url, std::int64_t ttl_ms);
  // Extends those of `held` (task, epoch) that `owner` still holds at that epoch, unexpired; the
  // (task, epoch) of each extended. By epoch, not by owner alone: a node's earlier incarnation
  // (same name, paused past its leases, or not yet stopped) never extends the leases its
  // successor took. Rows are locked in task order, as LostLeases locks them, so a renewal and a
  // checked write never wait for each other in a cycle. "Unexpired" is as the statement read the
  // row: a renewal that waited for a checked write's lock may extend a lease that expired while
  // it waited. That is safe (the epoch is the same, and a takeover waits for the same lock and
  // checks the expiry after it), but the caller must count its trust from before it asked.
  virtual StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> RenewLeases(
      const std::string& owner, std::span<const std::pair<std::int64_t, std::int64_t>> held,
      std::int64_t ttl_ms);
  // Within a transaction, before its writes, once with every task the transaction writes (two
  // checks in one transaction could lock out of task order and deadlock with a renewal): the
  // tasks of `held` (task, epoch) whose lease `owner` no longer holds at that epoch unexpired
  // (empty: every one still held). The held ones' lease
  // rows stay locked until the transaction ends, so that no takeover commits before it does: a
  // write that passed the check is never overtaken.
  virtual StatusOr<std::vector<std::int64_t>> LostLeases(
      const std::string& owner, std::span<const std::pair<std::int64_t, std::int64_t>> held);
  // Lets those of `held` that `owner` still holds at that epoch expire now (a node stopping):
  // other nodes take them at once. A lease taken since by anyone, the same name's next
  // incarnation included, is left alone.
  virtual Status ReleaseLeases(const std::string& owner,
                               std::span<const std::pair<std::int64_t, std::int64_t>> held);
  // The nodes holding an unexpired lease, and the tasks without one. Outside a transaction.
  virtual StatusOr<LeaseMap> MapLeases();

  // --- A cluster's announcements: what changed in a node's memory, told to the others
  // (PostgreSQL's NOTIFY; not durable: one sent while the database fails over is lost). The
  // defaults answer FailedPrecondition. Outside a transaction, each on a store of its own.
  //
  // Sends each payload (at most kMaxAnnouncement bytes) to every store listening.
  static constexpr std::size_t kMaxAnnouncement = 7000;
  virtual Status Announce(std::span<const std::string> payloads);
  // Listens (again after a reconnection), and answers what was announced since the last call,
  // this store's own included, waiting up to `wait` for one when none is in yet.
  virtual StatusOr<std::vector<std::string>> Announcements(std::chrono::milliseconds wait);

  // --- What a store counts of its link to a database server (zeros on SQLite, which has none),
  // for /metrics: a cluster's operators watch failovers by them (docs/ops.md, "Running a
  // cluster"). Since the store opened; safe from any thread.
  struct Counters {
    std::int64_t reconnects = 0;        // sessions opened again after one was lost
    std::int64_t commits_in_doubt = 0;  // commits whose answer was lost, asked for by token
  };
  virtual Counters counters() const { return {}; }

  virtual Status InsertEvents(std::span<const EventRecord> events) = 0;
  // Drops the task's events caused by log ids > after (a replay of the tail makes them again),
  // but for those of kind "definition" (a new task definition: no replay makes those).
  virtual Status DeleteEventsAfter(std::int64_t task_id, std::int64_t after) = 0;
  // The task's most recent `limit` events, oldest first.
  virtual StatusOr<std::vector<EventRecord>> Events(std::int64_t task_id, std::int64_t limit) = 0;

 private:
  // Runs `body` inside a savepoint: released when it succeeds, rolled back when it fails.
  Status Atomically(const std::function<Status()>& body);
};

// Opens (creating if needed) the SQLite database at `path` and migrates it to the current schema.
StatusOr<std::unique_ptr<Store>> OpenSqliteStore(const std::string& path,
                                                 const StoreOptions& options = {});

// Connects to the PostgreSQL database of a libpq connection string (a postgresql:// URI or
// key=value pairs; several hosts with target_session_attrs=read-write) and migrates it.
StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& conninfo,
                                                   const StoreOptions& options = {});

// Whether `db` names a PostgreSQL database (a postgresql:// or postgres:// URI, or a libpq
// key=value connection string) rather than a SQLite file.
bool IsPostgres(std::string_view db);

// `db` as messages may show it: a PostgreSQL connection string without its password.
std::string DescribeDatabase(const std::string& db);

// PostgreSQL when `db` is a connection string (IsPostgres), else SQLite.
StatusOr<std::unique_ptr<Store>> OpenStore(const std::string& db, const StoreOptions& options = {});

}  // namespace a3p::storage
