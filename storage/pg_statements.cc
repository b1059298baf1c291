#include "storage/pg_statements.h"

#include <string>
#include <utility>

#include "storage/pg_migrations.h"

namespace a3p::storage {
namespace {

// The key of the advisory lock that serialises migrations (any constant: "a3p" in ASCII).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(6370160)";

Status MigrateInTransaction(PgConn& db) {
  RETURN_IF_ERROR(db.Exec(kMigrationLock, "migrate"));
  RETURN_IF_ERROR(
      db.Exec("CREATE TABLE IF NOT EXISTS a3p_schema(version INTEGER NOT NULL); "
              "INSERT INTO a3p_schema SELECT 0 WHERE NOT EXISTS "
              "(SELECT 1 FROM a3p_schema)",
              "migrate"));
  RETURN_IF_ERROR(db.Prepare("schema_version", "SELECT version FROM a3p_schema", "migrate"));
  ASSIGN_OR_RETURN(PgResult v, db.Run("schema_version", PgParams(), "migrate"));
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
    RETURN_IF_ERROR(db.Exec(sql.c_str(), "migrate to version " + std::to_string(i + 1)));
  }
  return OkStatus();
}

}  // namespace

Status MigratePostgres(PgConn& db) {
  RETURN_IF_ERROR(db.Exec("BEGIN", "migrate"));
  Status s = MigrateInTransaction(db);
  if (!s.ok()) {
    (void)db.Exec("ROLLBACK", "migrate");
    return s;
  }
  return db.Exec("COMMIT", "migrate");
}

Status PrepareStoreStatements(PgConn& db) {
  // An INSERT of n outcome rows, in AddRow's column order.
  const auto insert = [](std::size_t n) {
    std::string sql =
        "INSERT INTO outcomes(task_id, state, approach, duration, episode, next_state, is_end, "
        "report_id, at, received_ms, epoch) VALUES";
    for (std::size_t k = 0; k < n; ++k) {
      sql += k == 0 ? "(" : ",(";
      for (int c = 1; c <= kOutcomeColumns; ++c) {
        sql += (c == 1 ? "$" : ",$") + std::to_string(static_cast<int>(k) * kOutcomeColumns + c);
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
      {"count_tasks",
       "SELECT count(*) FROM tasks t JOIN robots r ON r.id = t.robot_id WHERE r.name = $1"},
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
  for (const auto& [name, sql] : all) RETURN_IF_ERROR(db.Prepare(name, sql, name));
  return OkStatus();
}

}  // namespace a3p::storage
