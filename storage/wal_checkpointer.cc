#include "storage/wal_checkpointer.h"

#include <algorithm>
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
    // Shorter than at the last commit: the log started over, nothing of it is copied yet.
    if (pages < c->pages_) c->due_at_ = kDuePages;
    c->pages_ = pages;
    if (pages < kMaxPages) {
      if (pages >= c->due_at_) c->cv_.notify_one();
      return SQLITE_OK;
    }
  }
  // The thread fell behind for long (or the log cannot start over): bounded here, as SQLite
  // would.
  (void)c->Checkpoint(db, name);
  return SQLITE_OK;
}

int WalCheckpointer::Checkpoint(sqlite3* db, const char* name) {
  int log = -1, copied = -1;
  const int rc = sqlite3_wal_checkpoint_v2(db, name, SQLITE_CHECKPOINT_PASSIVE, &log, &copied);
  checkpoints_.fetch_add(1, std::memory_order_relaxed);
  std::lock_guard<std::mutex> l(mu_);
  if (rc == SQLITE_OK && log >= 0 && copied >= 0 && log <= pages_) {
    due_at_ = std::max(copied + kDuePages, pages_ + kDuePages / 4);
  } else if (rc == SQLITE_OK && log > pages_) {
    due_at_ = kDuePages;  // the log started over while this ran: what it copied was the old one's
  } else {
    due_at_ = pages_ + kDuePages / 4;  // failed or busy: tried again a little later
  }
  return rc;
}

void WalCheckpointer::Run() {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    cv_.wait(l, [&] { return stop_ || pages_ >= due_at_; });
    if (stop_) return;
    l.unlock();
    const int rc = Checkpoint(db_, "main");
    // SQLITE_BUSY: another checkpoint was running. Anything else is said; either way it is
    // tried again a little later.
    if (rc != SQLITE_OK && rc != SQLITE_BUSY) {
      std::fprintf(stderr, "a3pd: a WAL checkpoint failed (%s); it is tried again later\n",
                   sqlite3_errmsg(db_));
    }
    l.lock();
  }
}

}  // namespace a3p::storage
