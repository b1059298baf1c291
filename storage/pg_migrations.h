// The PostgreSQL schema, versioned by the one row of a3p_schema. Migrations run in order inside
// one transaction at open, under an advisory lock (two daemons starting on one database migrate
// once); a database newer than this build is refused (FailedPrecondition).
//
// Schema (version 4; version 1 was what the SQLite schema is at its version 3, docs/ops.md
// "Storage engines"):
//
//   robots(id, name UNIQUE)
//   tasks(id, robot_id -> robots, name, profile, definition?, created_ms, compacted_upto;
//         UNIQUE(robot_id, name))                 -- (version 4) compacted_upto: log ids up to it
//                                                  -- may be gone (--log-retention)
//   outcomes(id, task_id, state, approach?, duration, episode?, next_state?, is_end, report_id?,
//            at?, received_ms, epoch?)            -- the append-only log; ids from an identity
//                                                  -- column, ascending in insert order;
//                                                  -- (version 3) UNIQUE (task_id, report_id);
//                                                  -- (version 4) the writer's lease epoch
//   snapshots(task_id PRIMARY KEY, upto, data)     -- derived: table state up to log id `upto`
//                                                  -- (of a compacted log: its only record)
//   report_keys(id, task_id, entries)              -- (version 3) derived: the report keys a
//                                                  -- snapshot covers (storage/report_key.h)
//   events(id, task_id, log_id, at_ms, kind, state, approach, mean, entries, detail?)
//   tokens(id PRIMARY KEY, hash UNIQUE, role, name, created_ms, revoked_ms?)
//   task_leases(task_id PRIMARY KEY -> tasks, owner, url, epoch, expires_at)
//                                                  -- (version 4) which node owns a task
//   a3p_commits(token PRIMARY KEY, at_ms)        -- (version 2) one random token per commit,
//                                                  -- written inside it: a commit whose answer
//                                                  -- was lost is asked for by its token
//
// Unlike SQLite's, the log has an index on (task_id, id): PostgreSQL keeps a heap apart from
// its indexes, so the index costs inserts little and makes a task's tail (ScanOutcomes) a range
// scan whatever the other tasks' share of the log; and a report id is unique in its task's log
// (a partial unique index, byte-compared), so that even a row the memory has forgotten (the
// retention window, docs/ops.md "Report ids") or a retried batch is stored at most once.
#pragma once

#include <string_view>
#include <vector>

namespace a3p::storage {

// migrations[i] takes the schema from version i to i + 1.
inline const std::vector<std::string_view>& PgMigrations() {
  static const std::vector<std::string_view> kMigrations = {
      R"sql(
CREATE TABLE robots(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  name TEXT NOT NULL UNIQUE);
CREATE TABLE tasks(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  robot_id BIGINT NOT NULL REFERENCES robots(id),
  name TEXT NOT NULL,
  profile TEXT NOT NULL,
  definition TEXT,
  created_ms BIGINT NOT NULL,
  UNIQUE(robot_id, name));
CREATE TABLE outcomes(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  task_id BIGINT NOT NULL,
  state TEXT NOT NULL,
  approach TEXT,
  duration DOUBLE PRECISION NOT NULL,
  episode TEXT,
  next_state TEXT,
  is_end BOOLEAN NOT NULL,
  report_id TEXT,
  report_hash BIGINT,
  at TEXT,
  received_ms BIGINT NOT NULL);
CREATE INDEX outcomes_by_task ON outcomes(task_id, id);
CREATE TABLE snapshots(
  task_id BIGINT PRIMARY KEY,
  upto BIGINT NOT NULL,
  data BYTEA NOT NULL);
CREATE TABLE report_hashes(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  task_id BIGINT NOT NULL,
  hashes BYTEA NOT NULL);
CREATE INDEX report_hashes_by_task ON report_hashes(task_id, id);
CREATE TABLE events(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  task_id BIGINT NOT NULL,
  log_id BIGINT NOT NULL,
  at_ms BIGINT NOT NULL,
  kind TEXT NOT NULL,
  state TEXT NOT NULL,
  approach TEXT NOT NULL,
  mean DOUBLE PRECISION NOT NULL,
  entries BIGINT NOT NULL,
  detail BYTEA);
CREATE INDEX events_by_task ON events(task_id, id);
CREATE TABLE tokens(
  id TEXT PRIMARY KEY,
  hash TEXT NOT NULL UNIQUE,
  role TEXT NOT NULL,
  name TEXT NOT NULL,
  created_ms BIGINT NOT NULL,
  revoked_ms BIGINT);
)sql",
      // 2: commit tokens (postgres_store.cc, "Commits whose answer was lost").
      R"sql(
CREATE TABLE a3p_commits(
  token BYTEA PRIMARY KEY,
  at_ms BIGINT NOT NULL);
CREATE INDEX a3p_commits_by_age ON a3p_commits(at_ms);
)sql",
      // 3: report keys are 128-bit, with the outcome's fingerprint and time; the 64-bit hashes
      // go, and with them the snapshots that held them (each task is rebuilt from its log at the
      // next start). The log keeps report ids unique itself. An older a3pd logged an id once per
      // task, but for a 64-bit collision or two daemons once writing one database: a later row
      // that repeats an id keeps its outcome and loses the id, so the index builds and no
      // outcome is lost. (DROP COLUMN is PostgreSQL's catalogue change, not a rewrite.)
      R"sql(
DROP TABLE report_hashes;
DELETE FROM snapshots;
ALTER TABLE outcomes DROP COLUMN report_hash;
UPDATE outcomes o SET report_id = NULL
  WHERE o.report_id IS NOT NULL AND EXISTS (
    SELECT 1 FROM outcomes p
    WHERE p.task_id = o.task_id AND p.report_id = o.report_id AND p.id < o.id);
CREATE TABLE report_keys(
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  task_id BIGINT NOT NULL,
  entries BYTEA NOT NULL);
CREATE INDEX report_keys_by_task ON report_keys(task_id, id);
CREATE UNIQUE INDEX outcomes_report_id ON outcomes(task_id, report_id COLLATE "C")
  WHERE report_id IS NOT NULL;
)sql",
      // 4: a cluster's task leases (Store::TakeLease), and the epoch each row was written under;
      // how far each task's log was compacted (--log-retention: Store::DropLogPrefix).
      R"sql(
CREATE TABLE task_leases(
  task_id BIGINT PRIMARY KEY REFERENCES tasks(id) ON DELETE CASCADE,
  owner TEXT NOT NULL,
  url TEXT NOT NULL,
  epoch BIGINT NOT NULL,
  expires_at TIMESTAMPTZ NOT NULL);
CREATE INDEX task_leases_by_owner ON task_leases(owner);
ALTER TABLE outcomes ADD COLUMN epoch BIGINT;
ALTER TABLE tasks ADD COLUMN compacted_upto BIGINT NOT NULL DEFAULT 0;
)sql",
  };
  return kMigrations;
}

}  // namespace a3p::storage
