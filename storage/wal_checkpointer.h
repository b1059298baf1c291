// WalCheckpointer: a SQLite database's WAL checkpoints (copying the log's pages into the database
// file, so that the log can start over) on a thread and connection of their own. SQLite's own
// runs in the connection that committed, once the log passes 1,000 pages: the writer then copies
// them (and syncs) before its answer, a pause of tens of milliseconds, or of seconds after a
// large import. Here the writer only says, as it commits, how long the log is.
//
// What holds:
//  - a commit that leaves kDuePages pages of log not yet copied wakes the thread, which
//    checkpoints what it can without waiting for anyone (PASSIVE: the writer never waits for it,
//    and it never waits for a lock). Counted from what was copied, not from the log's start: under
//    sustained writes the log does not start over, and a checkpoint per commit would sync the
//    files a hundred times a second, stalling the writer's own writes on this file system;
//  - the log starts over only when a checkpoint finished before the next write began, which
//    under sustained writes the thread may rarely manage: past kMaxPages the committing writer
//    checkpoints itself, PASSIVE, as SQLite's own would (most pages are copied already, so it
//    copies little), and its next write starts the log over. The log stays bounded;
//  - durability is SQLite's: a checkpoint moves committed pages, it never decides what is
//    committed. The last connection's close checkpoints what is left.
//
// Thread safety: created and destroyed by the writer's owner; OnCommit runs on the writer's
// thread.
#pragma once

#include <sqlite3.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "a3p/status.h"

namespace a3p::storage {

class WalCheckpointer {
 public:
  static constexpr int kDuePages = 1000;    // SQLite's own threshold: the log stays as short
  static constexpr int kMaxPages = 16'000;  // ~64 MB of 4 KiB pages

  // Takes over the checkpoints of `writer` (a connection in WAL mode to a database file). An
  // error (a database in memory, a connection that cannot be opened) leaves SQLite's own.
  static StatusOr<std::unique_ptr<WalCheckpointer>> Start(sqlite3* writer);
  // Stops the thread and gives the writer its own checkpoints back. REQUIRES: the writer is open.
  ~WalCheckpointer();
  WalCheckpointer(const WalCheckpointer&) = delete;
  WalCheckpointer& operator=(const WalCheckpointer&) = delete;

  // Checkpoints run so far, by the thread or by the writer past kMaxPages.
  std::int64_t checkpoints() const { return checkpoints_.load(std::memory_order_relaxed); }

 private:
  explicit WalCheckpointer(sqlite3* writer, sqlite3* own) : writer_(writer), db_(own) {}
  static int OnCommit(void* self, sqlite3* db, const char* name, int pages);
  void Run();
  // Runs one PASSIVE checkpoint on `db`; sets when the next is due. Not under mu_.
  int Checkpoint(sqlite3* db, const char* name);

  sqlite3* const writer_;
  sqlite3* const db_;  // the thread's own connection
  std::mutex mu_;
  std::condition_variable cv_;
  // Under mu_: the log's length at the last commit, and the length at which the next checkpoint
  // is due: kDuePages past what the last one copied (the commits during a checkpoint do not make
  // another one due once it copied them), or a quarter of that past the log's length when it
  // could copy nothing (a reader holds the log's start), so it is not retried at every commit.
  int pages_ = 0;
  int due_at_ = kDuePages;
  bool stop_ = false;
  std::atomic<std::int64_t> checkpoints_{0};
  std::thread thread_;
};

}  // namespace a3p::storage
