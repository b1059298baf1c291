// The database as a file: why it cannot be opened, said so an operator can act on it, and a lock
// that keeps a second a3pd (or a restore) off a database one already serves.
//
// Everything here reads the file system; nothing here writes a3p data.
#pragma once

#include <optional>
#include <string>

#include "a3p/status.h"

namespace a3p::storage {

// What is wrong with `db` as a3pd's database before SQLite is asked, when the file system says
// (its folder missing, on a read-only file system, not writable for this process, the file or
// its -wal / -shm not writable): the reason and what to do, or nullopt.
std::optional<std::string> DatabaseProblem(const std::string& db);

// Why opening `db` failed with `failure`, and what to do: DatabaseProblem's answer when it has
// one, else the failure read (full disk, not a database, newer schema, locked).
std::string ExplainOpenFailure(const std::string& db, const Status& failure);

// The folder a database file (or any path) is in: "." for a bare name.
std::string FolderOf(const std::string& path);

// Removes the partial copies a daemon killed while taking a backup (DB.backup-*) or a restore
// (DB.restoring) left beside `db`. REQUIRES: the DatabaseLock of `db` is held.
void RemoveStaleCopies(const std::string& db);

// An exclusive advisory lock (flock) on `db`, held while the object lives. FailedPrecondition
// when another process holds it.
class DatabaseLock {
 public:
  static StatusOr<DatabaseLock> Take(const std::string& db);
  DatabaseLock(DatabaseLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  DatabaseLock& operator=(DatabaseLock&&) = delete;
  DatabaseLock(const DatabaseLock&) = delete;
  ~DatabaseLock();

 private:
  explicit DatabaseLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace a3p::storage
