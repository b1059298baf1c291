// The database schema, versioned by PRAGMA user_version. Migrations run in order inside one
// transaction at open; a database newer than this build is refused (FailedPrecondition).
//
// Schema (version 4):
//
//   robots(id, name UNIQUE)
//   tasks(id, robot_id -> robots, name, profile, definition JSON?, created_ms;
//         UNIQUE(robot_id, name))
//   outcomes(id, task_id, state, approach?, duration, episode?, next_state?, is_end,
//            report_id?, report_hash? (unused since version 4), at?, received_ms)
//                                                -- the append-only log, rowid order
//                                                -- (no other index: see below)
//   snapshots(task_id PRIMARY KEY, upto, data)   -- derived: table state up to log id `upto`
//   report_keys(id, task_id, entries BLOB)       -- derived: the report keys a snapshot covers
//                                                -- (storage/report_key.h: 24 bytes each)
//   events(id, task_id, log_id, at_ms, kind, state, approach, mean, entries, detail?)
//                                                -- derived history
//   tokens(id, hash UNIQUE, role, name, created_ms, revoked_ms?)
//
// Why no UNIQUE index on report ids: random keys dirty index pages all over the file on every
// commit (batched inserts fell from ~800,000 to ~25,000 rows/s at a million rows). Idempotency is
// kept in memory instead (a set of report keys per task, restored from report_keys and the log
// tail), and the log has no index but its rowid: a task's tail is read as a rowid range
// (id > snapshot) with the task filtered on the way, which costs the length of the tail, whatever
// the log's size. An index on (task_id, id) cost a third of the import rate and would only speed
// up a rebuild.
#pragma once

#include <string_view>
#include <vector>

namespace a3p::storage {

// migrations[i] takes the schema from version i to i + 1.
inline const std::vector<std::string_view>& Migrations() {
  static const std::vector<std::string_view> kMigrations = {
      R"sql(
CREATE TABLE robots(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE);
CREATE TABLE tasks(
  id INTEGER PRIMARY KEY,
  robot_id INTEGER NOT NULL REFERENCES robots(id),
  name TEXT NOT NULL,
  profile TEXT NOT NULL,
  definition TEXT,
  created_ms INTEGER NOT NULL,
  UNIQUE(robot_id, name));
CREATE TABLE outcomes(
  id INTEGER PRIMARY KEY,
  task_id INTEGER NOT NULL,
  state TEXT NOT NULL,
  approach TEXT,
  duration REAL NOT NULL,
  episode TEXT,
  next_state TEXT,
  is_end INTEGER NOT NULL,
  report_id TEXT,
  report_hash INTEGER,
  at TEXT,
  received_ms INTEGER NOT NULL);
CREATE TABLE snapshots(
  task_id INTEGER PRIMARY KEY,
  upto INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE TABLE report_hashes(
  id INTEGER PRIMARY KEY,
  task_id INTEGER NOT NULL,
  hashes BLOB NOT NULL);
CREATE INDEX report_hashes_by_task ON report_hashes(task_id, id);
CREATE TABLE events(
  id INTEGER PRIMARY KEY,
  task_id INTEGER NOT NULL,
  log_id INTEGER NOT NULL,
  at_ms INTEGER NOT NULL,
  kind TEXT NOT NULL,
  state TEXT NOT NULL,
  approach TEXT NOT NULL,
  mean REAL NOT NULL,
  entries INTEGER NOT NULL);
CREATE INDEX events_by_task ON events(task_id, id);
)sql",
      // 2: drift events carry what changed.
      R"sql(
ALTER TABLE events ADD COLUMN detail BLOB;
)sql",
      // 3: API tokens (storage/token_store.h): only their SHA-256 is kept.
      R"sql(
CREATE TABLE tokens(
  id TEXT PRIMARY KEY,
  hash TEXT NOT NULL UNIQUE,
  role TEXT NOT NULL,
  name TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  revoked_ms INTEGER);
)sql",
      // 4: report keys are 128-bit, with the outcome's fingerprint and time (storage/report_key.h).
      // The 64-bit hashes go, and with them the snapshots that held them: each task is rebuilt
      // from its log at the next start (and snapshotted again). The log is not touched: its
      // report_hash column stays, unread (dropping it would rewrite the whole table).
      R"sql(
DROP TABLE report_hashes;
DELETE FROM snapshots;
CREATE TABLE report_keys(
  id INTEGER PRIMARY KEY,
  task_id INTEGER NOT NULL,
  entries BLOB NOT NULL);
CREATE INDEX report_keys_by_task ON report_keys(task_id, id);
)sql",
      // 5: how far each task's log was compacted (--log-retention: Store::DropLogPrefix).
      R"sql(
ALTER TABLE tasks ADD COLUMN compacted_upto INTEGER NOT NULL DEFAULT 0;
)sql",
  };
  return kMigrations;
}

}  // namespace a3p::storage
