// Backup and restore of a whole a3p database (docs/ops.md, "Backup and restore").
//
// A backup is SQLite's `VACUUM INTO` on a connection of its own: one read transaction, so the
// copy is the database as of one commit (every outcome acknowledged before it started, none
// half-written), taken while the daemon goes on writing (WAL: readers do not block the writer).
// The copy holds everything: the log, tasks, snapshots, events and the tokens' hashes.
//
// Thread safety: each call opens its own connection; safe beside a running Store.
#pragma once

#include <cstdint>
#include <string>

#include "a3p/status.h"

namespace a3p::storage {

struct BackupInfo {
  std::int64_t last_log_id = 0;  // the newest outcome in the copy (0: none)
  std::int64_t steps = 0;        // in the log
  std::int64_t tasks = 0;
  std::int64_t schema_version = 0;
  std::int64_t bytes = 0;
};

// Copies the database `db` to `out` (which must not exist). The copy is fsynced.
StatusOr<BackupInfo> BackupDatabase(const std::string& db, const std::string& out);

// Reads a backup: FailedPrecondition (with the reason) when `file` is not an a3p database this
// a3pd can serve (not SQLite, damaged: PRAGMA quick_check, a newer schema, no a3p tables).
StatusOr<BackupInfo> InspectBackup(const std::string& file);

// Makes `db` a copy of the backup `from`, atomically (copied beside it, fsynced, renamed).
// Refuses when `db` (or its -wal) exists: a restore never overwrites a database.
StatusOr<BackupInfo> RestoreDatabase(const std::string& from, const std::string& db);

}  // namespace a3p::storage
