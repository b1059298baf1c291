#include "storage/wal_checkpointer.h"

#include <cstdio>
#include <system_error>

namespace a3p::storage {

StatusOr<std::unique_ptr<WalCheckpointer>> WalCheckpointer::Start(sqlite3* writer) {
  const char* file = sqlite3_db_filename(writer, "main");
  if (file == nullptr || *file == '\0') return FailedPreconditionError("a database in memory");
  sqlite3* own = nullptr;
  const int rc = sqlite3_open_v2(file, &own, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string why = own != nullptr ? sqlite3_errmsg(own) : sqlite3_errstr(rc);
    sqlite3_close_v2(own);
    return UnavailableError("a second connection for checkpoints: " + why);
  }
  // A connection learns the journal mode as it first reads; a checkpoint before that does
  // nothing (it takes the database for one without a log).
  if (sqlite3_exec(own, "PRAGMA journal_mode=WAL", nullptr, nullptr, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(own);
    sqlite3_close_v2(own);
    return UnavailableError("the checkpoints' connection: " + why);
  }
  std::unique_ptr<WalCheckpointer> c(new WalCheckpointer(writer, own));
  try {
    c->thread_ = std::thread([p = c.get()] { p->Run(); });
  } catch (const std::system_error&) {
    return UnavailableError("no thread for checkpoints");  // ~WalCheckpointer closes `own`
  }
  sqlite3_wal_hook(writer, &WalCheckpointer::OnCommit, c.get());
  return c;
}

WalCheckpointer::~WalCheckpointer() {
  if (thread_.joinable()) {
    sqlite3_wal_autocheckpoint(writer_, kDuePages);  // the writer's own again (replaces the hook)
    {
      std::lock_guard<std::mutex> l(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  sqlite3_close_v2(db_);
}

int WalCheckpointer::OnCommit(void* self, sqlite3* db, const char* name, int pages) {
  auto* c = static_cast<WalCheckpointer*>(self);
  {
    std::lock_guard<std::mutex> l(c->mu_);
    if (pages < c->copied_) c->copied_ = 0;  // the log started over
    if (pages < kMaxPages) {
      if (pages - c->copied_ >= kDuePages) {
        c->due_ = true;
        c->cv_.notify_one();
      }
      return SQLITE_OK;
    }
  }
  // The thread fell behind for long (or the log cannot start over): bounded here, as SQLite
  // would.
  (void)c->Checkpoint(db, name);
  return SQLITE_OK;
}

int WalCheckpointer::Checkpoint(sqlite3* db, const char* name) {
  int log = 0, copied = 0;
  const int rc = sqlite3_wal_checkpoint_v2(db, name, SQLITE_CHECKPOINT_PASSIVE, &log, &copied);
  checkpoints_.fetch_add(1, std::memory_order_relaxed);
  if (rc == SQLITE_OK) {
    std::lock_guard<std::mutex> l(mu_);
    copied_ = copied;
  }
  return rc;
}

void WalCheckpointer::Run() {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    cv_.wait(l, [&] { return stop_ || due_; });
    if (stop_) return;
    due_ = false;
    l.unlock();
    const int rc = Checkpoint(db_, nullptr);
    // SQLITE_BUSY: another checkpoint was running; the next commit asks again. Anything else is
    // said, and the next commit asks again too.
    if (rc != SQLITE_OK && rc != SQLITE_BUSY) {
      std::fprintf(stderr, "a3pd: a WAL checkpoint failed (%s); the next commit tries again\n",
                   sqlite3_errmsg(db_));
    }
    l.lock();
  }
}

}  // namespace a3p::storage
