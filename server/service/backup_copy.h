// BackupCopy: a consistent copy of the daemon's database (storage/backup.h: the log up to one
// commit, taken while the writer goes on), made in the database's folder, opened and unlinked at
// once, so nothing is left behind even when the daemon dies while it is read. One copy at a
// time: Backups::Take answers FailedPrecondition while another is held.
//
// Thread safety: Backups::Take may be called from any thread; a BackupCopy is read by one.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "a3p/status.h"

namespace a3p::server {

class BackupCopy {
 public:
  ~BackupCopy();  // closes the copy and lets the next backup start
  BackupCopy(const BackupCopy&) = delete;
  BackupCopy& operator=(const BackupCopy&) = delete;

  // Reads the next bytes of the copy; 0 at its end, -1 on an error.
  long Read(char* buf, std::size_t n);

  std::int64_t bytes = 0;
  std::int64_t last_log_id = 0;  // the newest outcome in the copy (0: none)
  std::int64_t steps = 0;        // in its log
  std::int64_t schema_version = 0;

 private:
  friend class Backups;
  BackupCopy(int fd, std::atomic<bool>* running) : fd_(fd), running_(running) {}
  int fd_;
  std::atomic<bool>* running_;
};

class Backups {
 public:
  // `database`: the file to copy; empty: this daemon has none (FailedPrecondition).
  explicit Backups(std::string database) : database_(std::move(database)) {}
  // REQUIRES: no BackupCopy outlives this.
  StatusOr<std::unique_ptr<BackupCopy>> Take();

 private:
  std::string database_;
  std::atomic<bool> running_{false};
};

}  // namespace a3p::server
