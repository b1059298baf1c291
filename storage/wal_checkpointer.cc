#include "storage/wal_checkpointer.h"

namespace a3p::storage {

StatusOr<std::unique_ptr<WalCheckpointer>> WalCheckpointer::Start(const std::string& path,
                                                                  int pages) {
  sqlite3* db = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string why = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close_v2(db);
    return UnavailableError("open " + path + " for checkpoints: " + why);
  }
  return std::unique_ptr<WalCheckpointer>(new WalCheckpointer(db, pages));
}

WalCheckpointer::WalCheckpointer(sqlite3* db, int pages)
    : db_(db), pages_(pages), thread_([this] { Run(); }) {}

WalCheckpointer::~WalCheckpointer() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  thread_.join();
  sqlite3_close_v2(db_);
}

void WalCheckpointer::Attach(sqlite3* writer) {
  sqlite3_wal_hook(
      writer,
      [](void* self, sqlite3* w, const char*, int wal_pages) {
        static_cast<WalCheckpointer*>(self)->Grew(w, wal_pages);
        return SQLITE_OK;
      },
      this);
}

void WalCheckpointer::Grew(sqlite3* writer, int wal_pages) {
  if (wal_pages < pages_) {
    told_at_ = 0;  // the WAL restarted
    return;
  }
  if (wal_pages >= 4 * pages_) {
    // Under a steady stream of commits the thread never catches the WAL's end, so it never
    // restarts. The thread has copied most of it: this commit copies the rest (what the thread
    // has not), and the next one starts the WAL from its beginning.
    (void)sqlite3_wal_checkpoint_v2(writer, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    return;
  }
  if (wal_pages < told_at_ + pages_) return;  // told already: once per `pages_` new pages
  told_at_ = wal_pages;
  {
    std::lock_guard<std::mutex> l(mu_);
    due_ = true;
  }
  cv_.notify_one();
}

void WalCheckpointer::Run() {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    cv_.wait(l, [&] { return due_ || stop_; });
    if (stop_) return;
    due_ = false;
    l.unlock();
    // PASSIVE: what no reader needs, without waiting for any lock; a busy database (a backup
    // holding its read) is simply tried again at the next report.
    (void)sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    l.lock();
  }
}

}  // namespace a3p::storage
