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
#include "storage/pg_statements.h"
#include "storage/store.h"

namespace a3p::storage {
namespace {

constexpr int kScanPage = 10000;  // rows per ScanOutcomes query: bounded memory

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
    if (o.lock_timeout_ms > 0) {
      RETURN_IF_ERROR(
          db_->AddSessionSetting("SET lock_timeout = " + std::to_string(o.lock_timeout_ms)));
    }
    if (o.idle_in_transaction_ms > 0) {
      RETURN_IF_ERROR(db_->AddSessionSetting("SET idle_in_transaction_session_timeout = " +
                                             std::to_string(o.idle_in_transaction_ms)));
    }
    RETURN_IF_ERROR(MigratePostgres(*db_));
    return Prepared();
  }

  Counters counters() const override {
    return {reconnects_.load(std::memory_order_relaxed), commits_.in_doubt()};
  }

  Status Begin() override {
    if (!db_->up()) RETURN_IF_ERROR(Reconnect());
    RETURN_IF_ERROR(db_->Exec("BEGIN", "begin"));
    open_ = true;
    return OkStatus();
  }

  Status Commit() override {
    open_ = false;
    return commits_.Commit(*db_, [this] { return Reconnect(); });
  }
  void Rollback() override {
    open_ = false;
    (void)db_->Exec("ROLLBACK", "rollback");
  }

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
    RETURN_IF_ERROR(Up());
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
    RETURN_IF_ERROR(Up());
    PgParams p;
    p.Add(task_id);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("count", p, "count outcomes"));
    return q.Int(0, 0);
  }

  StatusOr<std::vector<TaskRecord>> Tasks() override {
    RETURN_IF_ERROR(Up());
    ASSIGN_OR_RETURN(PgResult q, Run("tasks", "list tasks"));
    std::vector<TaskRecord> out;
    for (int i = 0; i < q.rows(); ++i) {
      out.push_back({q.Int(i, 0), std::string(q.Text(i, 1)), std::string(q.Text(i, 2)),
                     std::string(q.Text(i, 3)), q.OptText(i, 4), q.Int(i, 5), q.Int(i, 6)});
    }
    return out;
  }

  StatusOr<std::int64_t> CountTasks(const std::string& robot) override {
    RETURN_IF_ERROR(Up());
    PgParams p;
    p.Add(std::string_view(robot));
    ASSIGN_OR_RETURN(const PgResult q, db_->Run("count_tasks", p, "count a robot's tasks"));
    return q.Int(0, 0);
  }

  StatusOr<TaskRecord> EnsureTask(const std::string& robot, const std::string& task,
                                  const std::string& profile, std::int64_t now_ms) override {
    RETURN_IF_ERROR(Up());
    PgParams p;
    p.Add(std::string_view(robot));
    RETURN_IF_ERROR(db_->Run("insert_robot", p, "insert robot").status());
    p.Add(std::string_view(task)).Add(std::string_view(profile)).Add(now_ms);
    RETURN_IF_ERROR(db_->Run("insert_task", p, "insert task").status());
    ASSIGN_OR_RETURN(std::optional<TaskRecord> t, FindTask(robot, task));
    if (!t) return InternalError("postgresql: the task just ensured is not there");
    return *std::move(t);
  }

  StatusOr<std::optional<TaskRecord>> FindTask(const std::string& robot,
                                               const std::string& task) override {
    RETURN_IF_ERROR(Up());
    PgParams f;
    f.Add(std::string_view(robot)).Add(std::string_view(task));
    ASSIGN_OR_RETURN(PgResult q, db_->Run("find_task", f, "find task"));
    if (q.rows() != 1) return std::optional<TaskRecord>();
    return std::optional<TaskRecord>(TaskRecord{q.Int(0, 0), robot, task, std::string(q.Text(0, 1)),
                                                q.OptText(0, 2), q.Int(0, 3), q.Int(0, 4)});
  }

  Status SetTaskDefinition(std::int64_t task_id, const std::string& profile,
                           const std::optional<std::string>& definition) override {
    RETURN_IF_ERROR(Up());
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
    RETURN_IF_ERROR(Up());
    return PgTakeLease(*db_, task_id, owner, url, ttl_ms);
  }
  StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> RenewLeases(
      const std::string& owner, std::span<const std::pair<std::int64_t, std::int64_t>> held,
      std::int64_t ttl_ms) override {
    RETURN_IF_ERROR(Up());
    return PgRenewLeases(*db_, owner, held, ttl_ms);
  }
  StatusOr<std::vector<std::int64_t>> LostLeases(
      const std::string& owner,
      std::span<const std::pair<std::int64_t, std::int64_t>> held) override {
    return PgLostLeases(*db_, owner, held);
  }
  Status ReleaseLeases(const std::string& owner,
                       std::span<const std::pair<std::int64_t, std::int64_t>> held) override {
    RETURN_IF_ERROR(Up());
    return PgReleaseLeases(*db_, owner, held);
  }
  StatusOr<LeaseMap> MapLeases() override {
    RETURN_IF_ERROR(Up());
    return PgMapLeases(*db_);
  }
  // On the channel of the store's schema: several deployments (and tests) share one database.
  // One statement per batch, and no wait for a standby: an announcement is a hint.
  Status Announce(std::span<const std::string> payloads) override {
    RETURN_IF_ERROR(Up());
    if (!announcing_) {
      RETURN_IF_ERROR(db_->AddSessionSetting("SET synchronous_commit = off"));
      announcing_ = true;
    }
    std::string array = "{";
    for (const std::string& payload : payloads) {
      if (payload.size() > kMaxAnnouncement) continue;  // NOTIFY's limit: left out
      if (array.size() > 1) array += ',';
      array += '"';
      for (char c : payload) {
        if (c == '"' || c == '\\') array += '\\';
        array += c;
      }
      array += '"';
    }
    if (array.size() == 1) return OkStatus();
    PgParams p;
    p.Add(std::string_view(array += '}'));
    return db_->Run("announce", p, "announce changes").status();
  }
  StatusOr<std::vector<std::string>> Announcements(std::chrono::milliseconds wait) override {
    RETURN_IF_ERROR(Up());
    if (!listening_) {
      ASSIGN_OR_RETURN(const PgResult channel,
                       db_->Run("announcement_channel", PgParams(), "name the channel"));
      const std::string sql = "LISTEN \"" + std::string(channel.Text(0, 0)) + "\"";
      RETURN_IF_ERROR(db_->Exec(sql.c_str(), "listen for announcements"));
      listening_ = true;
    }
    return db_->Notifications(wait);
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
    RETURN_IF_ERROR(Up());
    PgParams p;
    p.Add(task_id);
    ASSIGN_OR_RETURN(PgResult q, db_->Run("get_snapshot", p, "get snapshot"));
    if (q.rows() == 0) return std::optional<SnapshotRecord>();
    return std::optional<SnapshotRecord>(SnapshotRecord{task_id, q.Int(0, 0), q.Bytes(0, 1)});
  }

  Status ScanReportKeys(std::int64_t task_id,
                        const std::function<void(std::span<const ReportEntry>)>& fn) override {
    RETURN_IF_ERROR(Up());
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
    RETURN_IF_ERROR(Up());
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

  // Before a statement that may run outside a transaction: a connection lost since (a failover)
  // is opened again here, as Begin does, so that a store used without transactions (a node's
  // lease keeper, a lookup before any write) does not fail for ever after one. Never inside a
  // transaction: the statement fails there, and so does the transaction, rather than run on a
  // new session outside it.
  Status Up() {
    if (db_->up() || open_ || !savepoints_.empty()) return OkStatus();
    return Reconnect();
  }

  Status Reconnect() {
    RETURN_IF_ERROR(db_->Reconnect());
    reconnects_.fetch_add(1, std::memory_order_relaxed);
    savepoints_.clear();  // the transaction they were in is gone
    listening_ = false;   // so is the session's LISTEN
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

  // The statements prepared (after every connection).
  Status Prepared() {
    RETURN_IF_ERROR(PrepareStoreStatements(*db_));
    RETURN_IF_ERROR(PrepareLeaseStatements(*db_));
    return commits_.Prepare(*db_);
  }

  // In kOutcomeColumns' order.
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
  bool listening_ = false;                   // this session LISTENs to the schema's announcements
  bool announcing_ = false;  // its session waits for no standby (a setting kept across reconnects)
  bool open_ = false;        // a transaction Begin opened is open (savepoints_ say for their own)
  std::vector<bool> savepoints_;  // open savepoints: whether each began the transaction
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
