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
  if (pages < kDuePages) return SQLITE_OK;
  if (pages >= kMaxPages) {  // the thread fell behind for long: bounded here, as SQLite would
    (void)sqlite3_wal_checkpoint_v2(db, name, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    return SQLITE_OK;
  }
  {
    std::lock_guard<std::mutex> l(c->mu_);
    c->pages_ = pages;
  }
  c->cv_.notify_one();
  return SQLITE_OK;
}

void WalCheckpointer::Run() {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    cv_.wait(l, [&] { return stop_ || pages_ >= kDuePages; });
    if (stop_) return;
    pages_ = 0;
    l.unlock();
    const int rc =
        sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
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
