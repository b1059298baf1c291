// The PostgreSQL implementation of Store: one libpq connection (storage/pg_conn.h), prepared
// statements only, the schema of storage/pg_migrations.h.

//
// A lost connection is reconnected at the next Begin; a commit whose answer was lost is
// resolved by storage/pg_commit.h.
#include <algorithm>
#include <atomic>
#include <string>
#include <utility>
#include <vector>

#include "storage/pg_commit.h"
#include "storage/pg_conn.h"
#include "storage/pg_leases.h"
#include "storage/pg_migrations.h"
#include "storage/store.h"

namespace a3p::storage {
namespace {

constexpr std::size_t kRowsPerInsert = 32;  // as on SQLite: a statement's fixed cost shared
constexpr int kScanPage = 10000;            // rows per ScanOutcomes query: bounded memory

// The key of the advisory lock that serialises migrations (any constant: "a3p" in ASCII).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(6370160)";
class PostgresStore final : public Store {
 public:
  Status Open(const std::string& conninfo, const StoreOptions& o) {
    ASSIGN_OR_RETURN(db_, PgConn::Connect(conninfo));
    // "normal" (killed process loses nothing) is what PostgreSQL gives with any setting, as the
    // server, not a3pd, holds the data; "full" asks that a commit be durable (and, with
    // synchronous replication, on the standby) before it is acknowledged.
    if (o.durability == "full") {
      RETURN_IF_ERROR(db_->AddSessionSetting("SET synchronous_commit = on"));
    }
    RETURN_IF_ERROR(Migrate());
    return Prepared();
  }

  Counters counters() const override {
    return {reconnects_.load(std::memory_order_relaxed), commits_.in_doubt()};
  }

  Status Begin() override {
    if (!db_->up()) RETURN_IF_ERROR(Reconnect());
    return db_->Exec("BEGIN", "begin");
  }

  Status Commit() override {
    return commits_.Commit(*db_, [this] { return Reconnect(); });
  }
  void Rollback() override { (void)db_->Exec("ROLLBACK", "rollback"); }

  Status InsertOutcome(LogRow* r) override {
    p_.Clear();
    AddRow(*r);
    ASSIGN_OR_RETURN(PgResult res, db_->Run("insert1", p_, "insert outcome"));
    r->id = res.rows() == 0 ? 0 : res.Int(0, 0);  // none: its report id is logged already
    return OkStatus();
  }

  Status InsertOutcomes(std::span<LogRow* const> rows) override {
    while (rows.size() >= kRowsPerInsert) {
      p_.Clear();
      for (std::size_t k = 0; k < kRowsPerInsert; ++k) AddRow(*rows[k]);
      ASSIGN_OR_RETURN(PgResult res, db_->Run("insertN", p_, "insert outcomes"));
      RETURN_IF_ERROR(AssignIds(res, rows.first(kRowsPerInsert)));
      rows = rows.subspan(kRowsPerInsert);
    }
    for (LogRow* row : rows) RETURN_IF_ERROR(InsertOutcome(row));
    return OkStatus();
  }

  // The ids an insert of `rows` returned, onto the rows. The identity column hands them out in
  // the order the rows are inserted, so sorted they are the inserted rows' in their order
  // (RETURNING itself promises no order); a row left out (ON CONFLICT: its report id is in its
  // task's log) has a report id, and the next inserted row returned another (task, report id)
  // (a statement's keyed rows of one task are distinct, or the later is left out too; rows of
  // several tasks may share an id), which tells the two apart.
  static Status AssignIds(const PgResult& res, std::span<LogRow* const> rows) {
    struct Got {
      std::int64_t id, task_id;
      std::optional<std::string> report_id;
    };
    std::vector<Got> got(static_cast<std::size_t>(res.rows()));
    for (int k = 0; k < res.rows(); ++k) {
      got[static_cast<std::size_t>(k)] = {res.Int(k, 0), res.Int(k, 1), res.OptText(k, 2)};
    }
    std::sort(got.begin(), got.end(), [](const Got& a, const Got& b) { return a.id < b.id; });
    std::size_t j = 0;
    for (LogRow* row : rows) {
      if (j < got.size() && got[j].task_id == row->task_id && got[j].report_id == row->report_id) {
        row->id = got[j++].id;
      } else if (row->report_id) {
        row->id = 0;
      } else {
        return InternalError("postgresql: an insert of outcomes returned ids that match no row");
      }
    }
    if (j != got.size()) {
      return InternalError("postgresql: an insert of outcomes returned " +
                           std::to_string(got.size()) + " ids, " + std::to_string(j) + " matched");
    }
    return OkStatus();
  }

  Status ScanOutcomes(std::int64_t task_id, std::int64_t after,
                      const std::function<bool(const LogRow&)>& fn) override {
    LogRow r;
    r.task_id = task_id;
    for (;;) {
      PgParams p;
      p.Add(task_id).Add(after).Add(static_cast<std::int64_t>(kScanPage));
      ASSIGN_OR_RETURN(PgResult q, db_->Run("scan", p, "scan outcomes"));
      for (int i = 0; i < q.rows(); ++i) {
        r.id = q.Int(i, 0);
        r.state = q.Text(i, 1);
        r.approach = q.OptText(i, 2);
        r.duration = q.Double(i, 3);
        r.episode = q.OptText(i, 4);
        r.next_state = q.OptText(i, 5);
        r.end = q.Bool(i, 6);
        r.report_id = q.OptText(i, 7);
        r.report_key = r.report_id ? KeyOfReportId(*r.report_id) : ReportKey{};
        r.at = q.OptText(i, 8);
        r.received_ms = q.Int(i, 9);
        if (!fn(r)) return OkStatus();
        after = r.id;
      }
      if (q.rows() < kScanPage) return OkStatus();
    }
  }

  StatusOr<std::int64_t> CountOutcomes(std::int64_t task_id) override {
    PgParams p;
    p.Add(task_id);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("count", p, "count outcomes"));
    return q.Int(0, 0);
  }

  StatusOr<std::vector<TaskRecord>> Tasks() override {
    ASSIGN_OR_RETURN(PgResult q, Run("tasks", "list tasks"));
    std::vector<TaskRecord> out;
    for (int i = 0; i < q.rows(); ++i) {
      out.push_back({q.Int(i, 0), std::string(q.Text(i, 1)), std::string(q.Text(i, 2)),
                     std::string(q.Text(i, 3)), q.OptText(i, 4), q.Int(i, 5), q.Int(i, 6)});
    }
    return out;
  }

  StatusOr<TaskRecord> EnsureTask(const std::string& robot, const std::string& task,
                                  const std::string& profile, std::int64_t now_ms) override {
    PgParams p;
    p.Add(std::string_view(robot));
    RETURN_IF_ERROR(db_->Run("insert_robot", p, "insert robot").status());
    p.Add(std::string_view(task)).Add(std::string_view(profile)).Add(now_ms);
    RETURN_IF_ERROR(db_->Run("insert_task", p, "insert task").status());
    PgParams f;
    f.Add(std::string_view(robot)).Add(std::string_view(task));
    ASSIGN_OR_RETURN(PgResult q, db_->Run("find_task", f, "find task"));
    if (q.rows() != 1) return InternalError("postgresql: the task just ensured is not there");
    return TaskRecord{q.Int(0, 0),     robot,       task,       std::string(q.Text(0, 1)),
                      q.OptText(0, 2), q.Int(0, 3), q.Int(0, 4)};
  }

  Status SetTaskDefinition(std::int64_t task_id, const std::string& profile,
                           const std::optional<std::string>& definition) override {
    PgParams p;
    p.Add(std::string_view(profile)).Add(definition).Add(task_id);
    return db_->Run("set_definition", p, "set task definition").status();
  }

  // A savepoint outside a transaction begins one (as SQLite's do); its release then commits.
  Status Savepoint() override {
    const bool begins = !db_->InTransaction();
    if (begins) RETURN_IF_ERROR(db_->Exec("BEGIN", "savepoint"));
    if (Status s = db_->Exec("SAVEPOINT a3p_atomic", "savepoint"); !s.ok()) {
      if (begins) (void)db_->Exec("ROLLBACK", "savepoint");
      return s;
    }
    savepoints_.push_back(begins);
    return OkStatus();
  }
  Status ReleaseSavepoint() override {
    const bool began = PopSavepoint();
    Status s = db_->Exec("RELEASE SAVEPOINT a3p_atomic", "release savepoint");
    if (s.ok() && began) s = Commit();
    if (!s.ok() && began) Rollback();  // the transaction it began ends here, whatever failed
    return s;
  }
  void RollbackToSavepoint() override {
    const bool began = PopSavepoint();
    if (began) {
      (void)db_->Exec("ROLLBACK", "rollback savepoint");
      return;
    }
    (void)db_->Exec("ROLLBACK TO SAVEPOINT a3p_atomic", "rollback to savepoint");
    (void)db_->Exec("RELEASE SAVEPOINT a3p_atomic", "release savepoint");
  }

  StatusOr<std::int64_t> DropLogPrefix(std::int64_t task_id, std::int64_t after, std::int64_t upto,
                                       std::int64_t received_before_ms) override {
    PgParams p;
    p.Add(task_id).Add(after).Add(upto).Add(received_before_ms).Add(kMaxDroppedRows);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("last_dropped", p, "log compaction"));
    if (q.rows() == 0 || q.Null(0, 0)) return after;
    const std::int64_t m = q.Int(0, 0);
    PgParams d;
    d.Add(task_id).Add(after).Add(m);
    RETURN_IF_ERROR(db_->Run("drop_prefix", d, "log compaction").status());
    PgParams n;
    n.Add(task_id).Add(m);
    RETURN_IF_ERROR(db_->Run("note_compacted", n, "log compaction").status());
    return m;
  }

  StatusOr<Lease> TakeLease(std::int64_t task_id, const std::string& owner, const std::string& url,
                            std::int64_t ttl_ms) override {
    return PgTakeLease(*db_, task_id, owner, url, ttl_ms);
  }
  StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> RenewLeases(
      const std::string& owner, std::span<const std::pair<std::int64_t, std::int64_t>> held,
      std::int64_t ttl_ms) override {
    return PgRenewLeases(*db_, owner, held, ttl_ms);
  }
  StatusOr<std::vector<std::int64_t>> LostLeases(
      const std::string& owner,
      std::span<const std::pair<std::int64_t, std::int64_t>> held) override {
    return PgLostLeases(*db_, owner, held);
  }
  Status ReleaseLeases(const std::string& owner,
                       std::span<const std::pair<std::int64_t, std::int64_t>> held) override {
    return PgReleaseLeases(*db_, owner, held);
  }

  Status DeleteRows(Rows rows, std::int64_t task_id) override {
    const char* name = "delete_outcomes";
    switch (rows) {
      case Rows::kOutcomes:
        break;
      case Rows::kSnapshot:
        name = "delete_snapshot";
        break;
      case Rows::kReportKeys:
        name = "delete_keys";
        break;
      case Rows::kEvents:
        name = "delete_events";
        break;
      case Rows::kTask:
        name = "delete_task";
        break;
    }
    PgParams p;
    p.Add(task_id);
    return db_->Run(name, p, "delete rows").status();
  }

  Status WriteSnapshotRow(const SnapshotRecord& snap) override {
    PgParams p;
    p.Add(snap.task_id).Add(snap.upto).AddBytes(snap.data);
    return db_->Run("put_snapshot", p, "put snapshot").status();
  }

  Status AppendReportKeys(std::int64_t task_id, std::span<const ReportEntry> keys) override {
    PgParams p;
    p.Add(task_id).AddBytes(EncodeReportEntries(keys));
    return db_->Run("put_keys", p, "put report keys").status();
  }

  StatusOr<std::optional<SnapshotRecord>> GetSnapshot(std::int64_t task_id) override {
    PgParams p;
    p.Add(task_id);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("get_snapshot", p, "get snapshot"));
    if (q.rows() == 0) return std::optional<SnapshotRecord>();
    return std::optional<SnapshotRecord>(SnapshotRecord{task_id, q.Int(0, 0), q.Bytes(0, 1)});
  }

  Status ScanReportKeys(std::int64_t task_id,
                        const std::function<void(std::span<const ReportEntry>)>& fn) override {
    PgParams p;
    p.Add(task_id);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("scan_keys", p, "scan report keys"));
    std::vector<ReportEntry> chunk;
    for (int i = 0; i < q.rows(); ++i) {
      if (!DecodeReportEntries(q.Bytes(i, 0), &chunk)) {
        return DataLossError("a stored chunk of report keys is damaged");
      }
      fn(chunk);
    }
    return OkStatus();
  }

  Status InsertEvents(std::span<const EventRecord> events) override {
    for (const EventRecord& e : events) {
      PgParams p;
      p.Add(e.task_id)
          .Add(e.log_id)
          .Add(e.at_ms)
          .Add(std::string_view(e.kind))
          .Add(std::string_view(e.state))
          .Add(std::string_view(e.approach))
          .Add(e.mean)
          .Add(e.entries)
          .AddBytes(e.detail);
      RETURN_IF_ERROR(db_->Run("insert_event", p, "insert event").status());
    }
    return OkStatus();
  }

  Status DeleteEventsAfter(std::int64_t task_id, std::int64_t after) override {
    PgParams p;
    p.Add(task_id).Add(after);
    return db_->Run("delete_events_after", p, "delete events").status();
  }

  StatusOr<std::vector<EventRecord>> Events(std::int64_t task_id, std::int64_t limit) override {
    PgParams p;
    p.Add(task_id).Add(limit);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("events", p, "events"));
    std::vector<EventRecord> out;
    for (int i = q.rows() - 1; i >= 0; --i) {  // newest first in the query: oldest first here
      out.push_back({task_id, q.Int(i, 0), q.Int(i, 1), std::string(q.Text(i, 2)),
                     std::string(q.Text(i, 3)), std::string(q.Text(i, 4)), q.Double(i, 5),
                     q.Int(i, 6), q.Bytes(i, 7)});
    }
    return out;
  }

 private:
  StatusOr<PgResult> Run(const char* name, std::string_view what) {
    return db_->Run(name, PgParams(), what);
  }

  Status Reconnect() {
    RETURN_IF_ERROR(db_->Reconnect());
    reconnects_.fetch_add(1, std::memory_order_relaxed);
    savepoints_.clear();  // the transaction they were in is gone
    Status s = Prepared();
    if (!s.ok()) db_->MarkBroken();  // half connected: the next Begin tries again
    return s;
  }

  bool PopSavepoint() {
    if (savepoints_.empty()) return false;
    const bool began = savepoints_.back();
    savepoints_.pop_back();
    return began;
  }

  Status Migrate() {
    RETURN_IF_ERROR(db_->Exec("BEGIN", "migrate"));
    Status s = MigrateInTransaction();
    if (!s.ok()) {
      Rollback();
      return s;
    }
    return db_->Exec("COMMIT", "migrate");
  }

  Status MigrateInTransaction() {
    RETURN_IF_ERROR(db_->Exec(kMigrationLock, "migrate"));
    RETURN_IF_ERROR(
        db_->Exec("CREATE TABLE IF NOT EXISTS a3p_schema(version INTEGER NOT NULL); "
                  "INSERT INTO a3p_schema SELECT 0 WHERE NOT EXISTS "
                  "(SELECT 1 FROM a3p_schema)",
                  "migrate"));
    RETURN_IF_ERROR(db_->Prepare("schema_version", "SELECT version FROM a3p_schema", "migrate"));
    ASSIGN_OR_RETURN(PgResult v, Run("schema_version", "migrate"));
    const std::int64_t version = v.Int(0, 0);
    const auto& migrations = PgMigrations();
    if (version > static_cast<std::int64_t>(migrations.size())) {
      return FailedPreconditionError("database schema version " + std::to_string(version) +
                                     " is newer than this a3pd (" +
                                     std::to_string(migrations.size()) + ")");
    }
    for (std::size_t i = static_cast<std::size_t>(version); i < migrations.size(); ++i) {
      const std::string sql = std::string(migrations[i]) +
                              "\nUPDATE a3p_schema SET version = " + std::to_string(i + 1) + ";";
      RETURN_IF_ERROR(db_->Exec(sql.c_str(), "migrate to version " + std::to_string(i + 1)));
    }
    return OkStatus();
  }

  // The statements prepared (after every connection).
  Status Prepared() {
    RETURN_IF_ERROR(PrepareAll());
    return commits_.Prepare(*db_);
  }

  Status PrepareAll() {
    // An INSERT of n outcome rows, in AddRow's column order.
    const auto insert = [](std::size_t n) {
      std::string sql =
          "INSERT INTO outcomes(task_id, state, approach, duration, episode, next_state, is_end, "
          "report_id, at, received_ms, epoch) VALUES";
      for (std::size_t k = 0; k < n; ++k) {
        sql += k == 0 ? "(" : ",(";
        for (int c = 1; c <= kColumns; ++c) {
          sql += (c == 1 ? "$" : ",$") + std::to_string(static_cast<int>(k) * kColumns + c);
        }
        sql += ")";
      }
      // A report id already in the task's log: the row is left out (AssignIds tells which).
      return sql + " ON CONFLICT DO NOTHING RETURNING id, task_id, report_id";
    };
    const std::string insert_one = insert(1), insert_many = insert(kRowsPerInsert);
    const std::pair<const char*, const char*> all[] = {
        {"insert1", insert_one.c_str()},
        {"insertN", insert_many.c_str()},
        {"scan",
         "SELECT id, state, approach, duration, episode, next_state, is_end, report_id, "
         "at, received_ms FROM outcomes WHERE task_id = $1 AND id > $2 "
         "ORDER BY id LIMIT $3"},
        {"count", "SELECT count(*) FROM outcomes WHERE task_id = $1"},
        {"tasks",
         "SELECT t.id, r.name, t.name, t.profile, t.definition, t.created_ms, t.compacted_upto "
         "FROM tasks t JOIN robots r ON r.id = t.robot_id ORDER BY r.name, t.name"},
        {"insert_robot", "INSERT INTO robots(name) VALUES($1) ON CONFLICT DO NOTHING"},
        {"insert_task",
         "INSERT INTO tasks(robot_id, name, profile, created_ms) "
         "SELECT id, $2, $3, $4 FROM robots WHERE name = $1 ON CONFLICT DO NOTHING"},
        {"find_task",
         "SELECT t.id, t.profile, t.definition, t.created_ms, t.compacted_upto FROM tasks t "
         "JOIN robots r ON r.id = t.robot_id WHERE r.name = $1 AND t.name = $2"},
        {"set_definition", "UPDATE tasks SET profile = $1, definition = $2 WHERE id = $3"},
        {"delete_outcomes", "DELETE FROM outcomes WHERE task_id = $1"},
        {"last_dropped",
         "SELECT max(id) FROM (SELECT id FROM outcomes WHERE task_id = $1 AND id > $2 AND "
         "id <= $3 AND received_ms < $4 ORDER BY id LIMIT $5) AS prefix"},
        {"drop_prefix", "DELETE FROM outcomes WHERE task_id = $1 AND id > $2 AND id <= $3"},
        {"note_compacted", "UPDATE tasks SET compacted_upto = $2 WHERE id = $1"},
        {"delete_snapshot", "DELETE FROM snapshots WHERE task_id = $1"},
        {"delete_keys", "DELETE FROM report_keys WHERE task_id = $1"},
        {"delete_events", "DELETE FROM events WHERE task_id = $1"},
        {"delete_task", "DELETE FROM tasks WHERE id = $1"},
        {"put_snapshot",
         "INSERT INTO snapshots(task_id, upto, data) VALUES($1, $2, $3) "
         "ON CONFLICT(task_id) DO UPDATE SET upto = excluded.upto, data = excluded.data"},
        {"put_keys", "INSERT INTO report_keys(task_id, entries) VALUES($1, $2)"},
        {"get_snapshot", "SELECT upto, data FROM snapshots WHERE task_id = $1"},
        {"scan_keys", "SELECT entries FROM report_keys WHERE task_id = $1 ORDER BY id"},
        {"insert_event",
         "INSERT INTO events(task_id, log_id, at_ms, kind, state, approach, mean, entries, "
         "detail) VALUES($1, $2, $3, $4, $5, $6, $7, $8, $9)"},
        {"delete_events_after",
         "DELETE FROM events WHERE task_id = $1 AND log_id > $2 AND kind <> 'definition'"},
        {"events",
         "SELECT log_id, at_ms, kind, state, approach, mean, entries, detail FROM events "
         "WHERE task_id = $1 ORDER BY id DESC LIMIT $2"},
    };
    for (const auto& [name, sql] : all) RETURN_IF_ERROR(db_->Prepare(name, sql, name));
    return PrepareLeaseStatements(*db_);
  }

  static constexpr int kColumns = 11;  // of an outcome row, as AddRow adds them
  void AddRow(const LogRow& r) {
    p_.Add(r.task_id)
        .Add(std::string_view(r.state))
        .Add(r.approach)
        .Add(r.duration)
        .Add(r.episode)
        .Add(r.next_state)
        .Add(r.end)
        .Add(r.report_id)
        .Add(r.at)
        .Add(r.received_ms);
    if (r.epoch > 0) {
      p_.Add(r.epoch);
    } else {
      p_.AddNull();
    }
  }

  std::unique_ptr<PgConn> db_;
  PgCommits commits_;
  std::atomic<std::int64_t> reconnects_{0};  // read by counters() from any thread
  PgParams p_;                               // reused by the inserts
  std::vector<bool> savepoints_;             // open savepoints: whether each began the transaction
};

}  // namespace

StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& conninfo,
                                                   const StoreOptions& options) {
  auto store = std::make_unique<PostgresStore>();
  RETURN_IF_ERROR(store->Open(conninfo, options));
  return std::unique_ptr<Store>(std::move(store));
}

StatusOr<std::unique_ptr<Store>> OpenStore(const std::string& db, const StoreOptions& options) {
  return IsPostgres(db) ? OpenPostgresStore(db, options) : OpenSqliteStore(db, options);
}

}  // namespace a3p::storage
