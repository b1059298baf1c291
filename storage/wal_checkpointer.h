// WalCheckpointer: moves a SQLite WAL's frames into the database file on a thread of its own, so
// that no commit pays for it. SQLite's own automatic checkpoint runs inside the commit that takes
// the WAL past 1000 pages: it copies them and syncs the file, milliseconds that the writer — and
// every request queued behind it — waits (a 5000/s post load's p99 was 40x the minimal server's).
//
// Attach() turns the writer connection's automatic checkpoint off and installs a WAL hook that
// tells this thread how long the WAL is after each commit; past `pages` the thread runs a PASSIVE
// checkpoint on its own connection, which never blocks the writer or readers (frames a reader
// still needs stay for the next one). A WAL restarts from its beginning only once a checkpoint has
// caught its end, which a thread running beside a steady stream of commits never does: the commit
// that finds the WAL at 4x `pages` copies the few frames the thread has not, and the WAL restarts.
// The WAL stays bounded (4x `pages`) and commits copy a small part of it.
//
// Thread safety: Grew is called by the store's commits, one at a time, from any thread.
#pragma once

#include <sqlite3.h>

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "a3p/status.h"

namespace a3p::storage {

class WalCheckpointer {
 public:
  // Opens its connection to the database at `path` and starts its thread.
  static StatusOr<std::unique_ptr<WalCheckpointer>> Start(const std::string& path, int pages);
  // A last checkpoint, then its connection closed; when it is the database's last one, SQLite
  // checkpoints the whole WAL and removes it.
  ~WalCheckpointer();

  // Makes `writer`'s commits report to this checkpointer. REQUIRES: this outlives `writer`'s
  // commits (close the writer first).
  void Attach(sqlite3* writer);

 private:
  WalCheckpointer(sqlite3* db, int pages);
  void Grew(sqlite3* writer, int wal_pages);
  void Run();

  sqlite3* db_;
  const int pages_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool due_ = false, stop_ = false;
  int told_at_ = 0;  // the WAL's length when the thread was last told (commits are serial)
  std::thread thread_;
};

}  // namespace a3p::storage
