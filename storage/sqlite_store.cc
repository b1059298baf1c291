// The SQLite implementation of Store: one connection, WAL, prepared statements only (no SQL text
// is ever built from data), every SQLite result code mapped to a Status in one place.
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "storage/migrations.h"
#include "storage/sqlite_stmt.h"
#include "storage/store.h"
#include "storage/wal_checkpointer.h"

namespace a3p::storage {
namespace {

class SqliteStore final : public Store {
 public:
  ~SqliteStore() override {
    checkpointer_.reset();
    stmts_.clear();
    if (db_ != nullptr) sqlite3_close_v2(db_);
  }

  Status Open(const std::string& path, const StoreOptions& o) {
    int rc =
        sqlite3_open_v2(path.c_str(), &db_,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) return FromSqlite(rc, db_, "open " + path);
    sqlite3_extended_result_codes(db_, 1);
    sqlite3_busy_timeout(db_, 5000);
    const std::string sync = o.durability == "full" ? "FULL" : "NORMAL";
    const std::string pragmas = "PRAGMA journal_mode=WAL; PRAGMA synchronous=" + sync +
                                "; PRAGMA foreign_keys=ON; PRAGMA cache_size=-" +
                                std::to_string(o.cache_mb * 1024) + "; PRAGMA temp_store=MEMORY;";
    if (Status s = Exec(pragmas.c_str(), "pragmas"); !s.ok()) return s;
    if (Status s = Migrate(); !s.ok()) return s;
    if (Status s = PrepareAll(); !s.ok()) return s;
    // Checkpoints off the writer (storage/wal_checkpointer.h); without them, SQLite's own.
    if (auto c = WalCheckpointer::Start(db_); c.ok()) {
      checkpointer_ = std::move(*c);
    } else if (c.status().code() != StatusCode::kFailedPrecondition) {  // (not: in memory)
      std::fprintf(stderr, "a3pd: SQLite's checkpoints stay in the writer: %s\n",
                   c.status().message().c_str());
    }
    return OkStatus();
  }

  Status Begin() override { return begin_.Run("begin"); }
  Status Commit() override { return commit_.Run("commit"); }
  void Rollback() override { (void)rollback_.Run("rollback"); }

  Status InsertOutcome(LogRow* r) override {
    BindRow(insert_, 0, *r);
    if (Status s = insert_.Run("insert outcome"); !s.ok()) return s;
    r->id = sqlite3_last_insert_rowid(db_);
    return OkStatus();
  }

  // kRowsPerInsert rows per statement: a statement's fixed cost (its start, its end, a reset)
  // is then shared, which makes an import's inserts ~30 % faster; more rows gain nothing.
  Status InsertOutcomes(std::span<LogRow* const> rows) override {
    while (rows.size() >= kRowsPerInsert) {
      for (std::size_t k = 0; k < kRowsPerInsert; ++k) BindRow(insert_many_, k, *rows[k]);
      if (Status s = insert_many_.Run("insert outcomes"); !s.ok()) return s;
      // Each row of the statement took max(rowid) + 1 in turn (no AUTOINCREMENT: the table's
      // rowids are its own), so the ids are consecutive, ending at the last insert's.
      const std::int64_t last = sqlite3_last_insert_rowid(db_);
      for (std::size_t k = 0; k < kRowsPerInsert; ++k) {
        rows[k]->id = last - static_cast<std::int64_t>(kRowsPerInsert - 1 - k);
      }
      rows = rows.subspan(kRowsPerInsert);
    }
    for (LogRow* row : rows) {
      if (Status s = InsertOutcome(row); !s.ok()) return s;
    }
    return OkStatus();
  }

  Status ScanOutcomes(std::int64_t task_id, std::int64_t after,
                      const std::function<bool(const LogRow&)>& fn) override {
    Stmt& q = scan_;
    q.Bind(1, task_id).Bind(2, after);
    LogRow r;
    int rc;
    while ((rc = q.Step()) == SQLITE_ROW) {
      r.id = q.Int(0);
      r.task_id = task_id;
      q.TextInto(1, &r.state);
      q.OptTextInto(2, &r.approach);
      r.duration = q.Double(3);
      q.OptTextInto(4, &r.episode);
      q.OptTextInto(5, &r.next_state);
      r.end = q.Int(6) != 0;
      q.OptTextInto(7, &r.report_id);
      r.report_key = r.report_id ? KeyOfReportId(*r.report_id) : ReportKey{};
      q.OptTextInto(8, &r.at);
      r.received_ms = q.Int(9);
      if (!fn(r)) {
        rc = SQLITE_DONE;
        break;
      }
    }
    q.Reset();
    return FromSqlite(rc, db_, "scan outcomes");
  }

  StatusOr<std::int64_t> CountOutcomes(std::int64_t task_id) override {
    count_.Bind(1, task_id);
    const int rc = count_.Step();
    const std::int64_t n = rc == SQLITE_ROW ? count_.Int(0) : 0;
    count_.Reset();
    if (rc != SQLITE_ROW) return FromSqlite(rc, db_, "count outcomes");
    return n;
  }

  StatusOr<std::vector<TaskRecord>> Tasks() override {
    std::vector<TaskRecord> out;
    int rc;
    while ((rc = tasks_.Step()) == SQLITE_ROW) {
      out.push_back({tasks_.Int(0), tasks_.Text(1), tasks_.Text(2), tasks_.Text(3),
                     tasks_.OptText(4), tasks_.Int(5), tasks_.Int(6)});
    }
    tasks_.Reset();
    if (rc != SQLITE_DONE) return FromSqlite(rc, db_, "list tasks");
    return out;
  }

  StatusOr<TaskRecord> EnsureTask(const std::string& robot, const std::string& task,
                                  const std::string& profile, std::int64_t now_ms) override {
    if (Status s = insert_robot_.Bind(1, std::string_view(robot)).Run("insert robot"); !s.ok())
      return s;
    insert_task_.Bind(1, std::string_view(robot))
        .Bind(2, std::string_view(task))
        .Bind(3, std::string_view(profile))
        .Bind(4, now_ms);
    if (Status s = insert_task_.Run("insert task"); !s.ok()) return s;
    ASSIGN_OR_RETURN(std::optional<TaskRecord> t, FindTask(robot, task));
    if (!t) return FromSqlite(SQLITE_INTERNAL, db_, "find task");
    return *std::move(t);
  }

  StatusOr<std::optional<TaskRecord>> FindTask(const std::string& robot,
                                               const std::string& task) override {
    find_task_.Bind(1, std::string_view(robot)).Bind(2, std::string_view(task));
    const int rc = find_task_.Step();
    std::optional<TaskRecord> t;
    if (rc == SQLITE_ROW) {
      t = TaskRecord{find_task_.Int(0),
                     robot,
                     task,
                     find_task_.Text(1),
                     find_task_.OptText(2),
                     find_task_.Int(3),
                     find_task_.Int(4)};
    }
    find_task_.Reset();
    if (!t && rc != SQLITE_DONE) return FromSqlite(rc, db_, "find task");
    return t;
  }

  Status SetTaskDefinition(std::int64_t task_id, const std::string& profile,
                           const std::optional<std::string>& definition) override {
    return set_definition_.Bind(1, std::string_view(profile))
        .Bind(2, definition)
        .Bind(3, task_id)
        .Run("set task definition");
  }

  Status Savepoint() override { return savepoint_.Run("savepoint"); }
  Status ReleaseSavepoint() override { return release_.Run("release savepoint"); }
  void RollbackToSavepoint() override {
    // ROLLBACK TO keeps the savepoint open; RELEASE then ends it (and a transaction it began).
    (void)rollback_to_.Run("rollback to savepoint");
    (void)release_.Run("release savepoint");
  }

  StatusOr<std::int64_t> DropLogPrefix(std::int64_t task_id, std::int64_t after, std::int64_t upto,
                                       std::int64_t received_before_ms) override {
    last_dropped_.Bind(1, task_id).Bind(2, after).Bind(3, upto).Bind(4, received_before_ms);
    last_dropped_.Bind(5, kMaxDroppedRows);
    const int rc = last_dropped_.Step();
    const std::int64_t m =
        rc == SQLITE_ROW && !last_dropped_.Null(0) ? last_dropped_.Int(0) : after;
    last_dropped_.Reset();
    if (rc != SQLITE_ROW) return FromSqlite(rc, db_, "log compaction");
    if (m == after) return after;
    RETURN_IF_ERROR(drop_prefix_.Bind(1, task_id).Bind(2, after).Bind(3, m).Run("log compaction"));
    RETURN_IF_ERROR(note_compacted_.Bind(1, task_id).Bind(2, m).Run("log compaction"));
    return m;
  }

  Status DeleteRows(Rows rows, std::int64_t task_id) override {
    Stmt* s = nullptr;
    switch (rows) {
      case Rows::kOutcomes:
        s = &delete_outcomes_;
        break;
      case Rows::kSnapshot:
        s = &delete_snapshot_;
        break;
      case Rows::kReportKeys:
        s = &delete_keys_;
        break;
      case Rows::kEvents:
        s = &delete_events_;
        break;
      case Rows::kTask:
        s = &delete_task_;
        break;
    }
    return s->Bind(1, task_id).Run("delete rows");
  }

  Status WriteSnapshotRow(const SnapshotRecord& snap) override {
    return put_snapshot_.Bind(1, snap.task_id)
        .Bind(2, snap.upto)
        .BindBlob(3, snap.data.data(), snap.data.size())
        .Run("put snapshot");
  }

  // In rows of at most kKeysPerRow entries, encoded into one buffer: a large import's keys are
  // megabytes, and a fresh buffer of that size costs a page fault per 4 KiB.
  Status AppendReportKeys(std::int64_t task_id, std::span<const ReportEntry> keys) override {
    std::string bytes;
    for (std::size_t at = 0; at < keys.size(); at += kKeysPerRow) {
      EncodeReportEntries(keys.subspan(at, std::min(kKeysPerRow, keys.size() - at)), &bytes);
      RETURN_IF_ERROR(put_keys_.Bind(1, task_id)
                          .BindBlob(2, bytes.data(), bytes.size())
                          .Run("put report keys"));
    }
    return OkStatus();
  }

  StatusOr<std::optional<SnapshotRecord>> GetSnapshot(std::int64_t task_id) override {
    get_snapshot_.Bind(1, task_id);
    const int rc = get_snapshot_.Step();
    std::optional<SnapshotRecord> out;
    if (rc == SQLITE_ROW) {
      out = SnapshotRecord{task_id, get_snapshot_.Int(0), std::string(get_snapshot_.Blob(1))};
    }
    get_snapshot_.Reset();
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) return FromSqlite(rc, db_, "get snapshot");
    return out;
  }

  Status ScanReportKeys(std::int64_t task_id,
                        const std::function<void(std::span<const ReportEntry>)>& fn) override {
    scan_keys_.Bind(1, task_id);
    std::vector<ReportEntry> chunk;
    int rc;
    while ((rc = scan_keys_.Step()) == SQLITE_ROW) {
      if (!DecodeReportEntries(scan_keys_.Blob(0), &chunk)) {
        scan_keys_.Reset();
        return DataLossError("a stored chunk of report keys is damaged");
      }
      fn(chunk);
    }
    scan_keys_.Reset();
    return FromSqlite(rc, db_, "scan report keys");
  }

  Status InsertEvents(std::span<const EventRecord> events) override {
    for (const EventRecord& e : events) {
      insert_event_.Bind(1, e.task_id)
          .Bind(2, e.log_id)
          .Bind(3, e.at_ms)
          .Bind(4, std::string_view(e.kind))
          .Bind(5, std::string_view(e.state))
          .Bind(6, std::string_view(e.approach))
          .Bind(7, e.mean)
          .Bind(8, e.entries)
          .BindBlob(9, e.detail.data(), e.detail.size());
      if (Status s = insert_event_.Run("insert event"); !s.ok()) return s;
    }
    return OkStatus();
  }

  Status DeleteEventsAfter(std::int64_t task_id, std::int64_t after) override {
    return delete_events_after_.Bind(1, task_id).Bind(2, after).Run("delete events");
  }

  StatusOr<std::vector<EventRecord>> Events(std::int64_t task_id, std::int64_t limit) override {
    events_.Bind(1, task_id).Bind(2, limit);
    std::vector<EventRecord> out;
    int rc;
    while ((rc = events_.Step()) == SQLITE_ROW) {
      out.push_back({task_id, events_.Int(0), events_.Int(1), events_.Text(2), events_.Text(3),
                     events_.Text(4), events_.Double(5), events_.Int(6),
                     std::string(events_.Blob(7))});
    }
    events_.Reset();
    if (rc != SQLITE_DONE) return FromSqlite(rc, db_, "events");
    std::reverse(out.begin(), out.end());
    return out;
  }

 private:
  Status Exec(const char* sql, std::string_view what) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
    sqlite3_free(err);
    return FromSqlite(rc, db_, what);
  }

  Status Migrate() {
    Stmt v;
    if (Status s = v.Prepare(db_, "PRAGMA user_version"); !s.ok()) return s;
    if (v.Step() != SQLITE_ROW) return InternalError("cannot read user_version");
    const std::int64_t version = v.Int(0);
    v.Reset();
    const auto& migrations = Migrations();
    if (version > static_cast<std::int64_t>(migrations.size())) {
      return FailedPreconditionError("database schema version " + std::to_string(version) +
                                     " is newer than this a3pd (" +
                                     std::to_string(migrations.size()) + ")");
    }
    if (version == static_cast<std::int64_t>(migrations.size())) return OkStatus();
    if (Status s = Exec("BEGIN IMMEDIATE", "migrate"); !s.ok()) return s;
    for (std::size_t i = static_cast<std::size_t>(version); i < migrations.size(); ++i) {
      const std::string sql =
          std::string(migrations[i]) + "\nPRAGMA user_version=" + std::to_string(i + 1) + ";";
      if (Status s = Exec(sql.c_str(), "migrate to version " + std::to_string(i + 1)); !s.ok()) {
        (void)Exec("ROLLBACK", "rollback migration");
        return s;
      }
    }
    return Exec("COMMIT", "migrate");
  }

  Status PrepareAll() {
    struct P {
      Stmt* s;
      const char* sql;
    };
    // An INSERT of n outcome rows, in BindRow's column order.
    const auto insert = [](std::size_t n) {
      std::string sql =
          "INSERT INTO outcomes(task_id, state, approach, duration, episode, next_state, is_end, "
          "report_id, at, received_ms) VALUES";
      for (std::size_t k = 0; k < n; ++k)
        sql += k == 0 ? "(?,?,?,?,?,?,?,?,?,?)" : ",(?,?,?,?,?,?,?,?,?,?)";
      return sql;
    };
    const std::string insert_one = insert(1), insert_many = insert(kRowsPerInsert);
    const P all[] = {
        {&begin_, "BEGIN IMMEDIATE"},
        {&commit_, "COMMIT"},
        {&rollback_, "ROLLBACK"},
        {&savepoint_, "SAVEPOINT a3p_atomic"},
        {&release_, "RELEASE a3p_atomic"},
        {&rollback_to_, "ROLLBACK TO a3p_atomic"},
        {&insert_, insert_one.c_str()},
        {&insert_many_, insert_many.c_str()},
        {&scan_,
         "SELECT id, state, approach, duration, episode, next_state, is_end, report_id, "
         "at, received_ms FROM outcomes WHERE id > ?2 AND task_id = ?1 ORDER BY id"},
        {&count_, "SELECT count(*) FROM outcomes WHERE task_id = ?"},
        {&tasks_,
         "SELECT t.id, r.name, t.name, t.profile, t.definition, t.created_ms, t.compacted_upto "
         "FROM tasks t JOIN robots r ON r.id = t.robot_id ORDER BY r.name, t.name"},
        {&insert_robot_, "INSERT OR IGNORE INTO robots(name) VALUES(?)"},
        {&insert_task_,
         "INSERT OR IGNORE INTO tasks(robot_id, name, profile, created_ms) "
         "SELECT id, ?2, ?3, ?4 FROM robots WHERE name = ?1"},
        {&find_task_,
         "SELECT t.id, t.profile, t.definition, t.created_ms, t.compacted_upto FROM tasks t "
         "JOIN robots r ON r.id = t.robot_id WHERE r.name = ? AND t.name = ?"},
        {&set_definition_, "UPDATE tasks SET profile = ?, definition = ? WHERE id = ?"},
        {&delete_outcomes_, "DELETE FROM outcomes WHERE task_id = ?"},
        {&last_dropped_,
         "SELECT max(id) FROM (SELECT id FROM outcomes WHERE id > ?2 AND id <= ?3 AND "
         "task_id = ?1 AND received_ms < ?4 ORDER BY id LIMIT ?5)"},
        {&drop_prefix_, "DELETE FROM outcomes WHERE id > ?2 AND id <= ?3 AND task_id = ?1"},
        {&note_compacted_, "UPDATE tasks SET compacted_upto = ?2 WHERE id = ?1"},
        {&delete_snapshot_, "DELETE FROM snapshots WHERE task_id = ?"},
        {&delete_keys_, "DELETE FROM report_keys WHERE task_id = ?"},
        {&delete_events_, "DELETE FROM events WHERE task_id = ?"},
        {&delete_task_, "DELETE FROM tasks WHERE id = ?"},
        {&put_snapshot_,
         "INSERT INTO snapshots(task_id, upto, data) VALUES(?,?,?) "
         "ON CONFLICT(task_id) DO UPDATE SET upto = excluded.upto, data = excluded.data"},
        {&put_keys_, "INSERT INTO report_keys(task_id, entries) VALUES(?,?)"},
        {&get_snapshot_, "SELECT upto, data FROM snapshots WHERE task_id = ?"},
        {&scan_keys_, "SELECT entries FROM report_keys WHERE task_id = ? ORDER BY id"},
        {&insert_event_,
         "INSERT INTO events(task_id, log_id, at_ms, kind, state, approach, mean, "
         "entries, detail) VALUES(?,?,?,?,?,?,?,?,?)"},
        {&delete_events_after_,
         "DELETE FROM events WHERE task_id = ? AND log_id > ? AND kind <> 'definition'"},
        {&events_,
         "SELECT log_id, at_ms, kind, state, approach, mean, entries, detail FROM events "
         "WHERE task_id = ? ORDER BY id DESC LIMIT ?"},
    };
    for (const P& p : all) {
      if (Status s = p.s->Prepare(db_, p.sql); !s.ok()) return s;
      stmts_.push_back(p.s);
    }
    return OkStatus();
  }

  static constexpr std::size_t kRowsPerInsert = 32;
  static constexpr std::size_t kKeysPerRow = 65536;  // 1.5 MiB of report keys
  static constexpr int kColumns = 10;                // of an outcome row, as BindRow binds them
  static void BindRow(Stmt& s, std::size_t k, const LogRow& r) {
    const int b = static_cast<int>(k) * kColumns;
    s.Bind(b + 1, r.task_id)
        .Bind(b + 2, std::string_view(r.state))
        .Bind(b + 3, r.approach)
        .Bind(b + 4, r.duration)
        .Bind(b + 5, r.episode)
        .Bind(b + 6, r.next_state)
        .Bind(b + 7, static_cast<std::int64_t>(r.end ? 1 : 0))
        .Bind(b + 8, r.report_id)
        .Bind(b + 9, r.at)
        .Bind(b + 10, r.received_ms);
  }

  sqlite3* db_ = nullptr;
  std::unique_ptr<WalCheckpointer> checkpointer_;  // null: SQLite's own checkpoints
  std::vector<Stmt*> stmts_;
  Stmt begin_, commit_, rollback_, savepoint_, release_, rollback_to_, insert_, insert_many_, scan_,
      count_, tasks_, insert_robot_, insert_task_, find_task_, set_definition_, delete_outcomes_,
      delete_snapshot_, delete_keys_, delete_events_, delete_task_, put_snapshot_, put_keys_,
      get_snapshot_, scan_keys_, insert_event_, delete_events_after_, events_, last_dropped_,
      drop_prefix_, note_compacted_;
};

}  // namespace

StatusOr<std::unique_ptr<Store>> OpenSqliteStore(const std::string& path,
                                                 const StoreOptions& options) {
  auto store = std::make_unique<SqliteStore>();
  if (Status s = store->Open(path, options); !s.ok()) return s;
  return std::unique_ptr<Store>(std::move(store));
}

}  // namespace a3p::storage
