// GET /v1/backup (admin): the whole database as it was at one commit, while a3pd goes on serving
// and writing (storage/backup.h). The copy is made in the database's folder (it needs room for one
// more copy), unlinked as soon as it is open and streamed from that descriptor, so nothing is
// left behind even when the daemon dies mid-stream. One backup at a time: another gets 409.
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <random>

#include "server/handlers.h"
#include "server/transport.h"
#include "storage/backup.h"

namespace a3p::server {
namespace {

// "a3p-20261216T101500Z.db": the name a client should give the copy.
std::string FileName() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buf[32];
  std::strftime(buf, sizeof buf, "a3p-%Y%m%dT%H%M%SZ.db", &utc);
  return buf;
}

}  // namespace

void Handlers::Backup(Request&, Reply& r) {
  if (database_.empty()) {
    return r.Error(FailedPreconditionError("this daemon has no database file to back up"));
  }
  bool idle = false;
  if (!backup_running_.compare_exchange_strong(idle, true)) {
    return r.Error(FailedPreconditionError("a backup is being taken: try again when it ends"));
  }
  // Cleared when the answer is done with, streamed or not.
  auto running = std::shared_ptr<std::atomic<bool>>(&backup_running_,
                                                    [](std::atomic<bool>* b) { *b = false; });
  // The copy of a large database takes longer than a request's deadline; the client waits.
  Transport::Streaming();
  const std::string tmp = database_ + ".backup-" + std::to_string(std::random_device{}());
  StatusOr<storage::BackupInfo> info = storage::BackupDatabase(database_, tmp);
  if (!info.ok()) return r.Error(info.status());
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  ::unlink(tmp.c_str());
  if (fd < 0) return r.Error(InternalError("cannot read the copy " + tmp));
  auto file = std::shared_ptr<int>(new int(fd), [](int* p) {
    ::close(*p);
    delete p;
  });
  r.type = "application/vnd.sqlite3";
  r.no_store = true;
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + FileName() + "\"");
  r.headers.emplace_back("A3p-Backup-Bytes", std::to_string(info->bytes));
  r.headers.emplace_back("A3p-Backup-Last-Log-Id", std::to_string(info->last_log_id));
  r.headers.emplace_back("A3p-Backup-Outcomes", std::to_string(info->outcomes));
  r.headers.emplace_back("A3p-Backup-Schema-Version", std::to_string(info->schema_version));
  r.stream = [file, running](const std::function<bool(std::string_view)>& write,
                             const std::function<bool()>& stop) {
    std::vector<char> buf(1 << 16);
    for (;;) {
      const ssize_t n = ::read(*file, buf.data(), buf.size());
      if (n <= 0 || stop()) return;
      if (!write(std::string_view(buf.data(), static_cast<std::size_t>(n)))) return;
    }
  };
}

}  // namespace a3p::server
