// GET /v1/backup (admin): the whole database as it was at one commit, while a3pd goes on serving
// and writing (server/service/backup_copy.h). The copy takes as long as the database's size
// needs, so the request lifts its deadline first; the client waits. One backup at a time:
// another gets 409.
#include <chrono>
#include <ctime>
#include <memory>

#include "server/http/handlers.h"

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

void Handlers::Backup(Request& q, Reply& r) {
  q.LiftDeadline();
  StatusOr<std::unique_ptr<BackupCopy>> taken = service_->Backup();
  if (!taken.ok()) return r.Error(taken.status());
  std::shared_ptr<BackupCopy> copy = std::move(taken).value();
  r.type = "application/vnd.sqlite3";
  r.no_store = true;
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + FileName() + "\"");
  r.headers.emplace_back("A3p-Backup-Bytes", std::to_string(copy->bytes));
  r.headers.emplace_back("A3p-Backup-Last-Log-Id", std::to_string(copy->last_log_id));
  r.headers.emplace_back("A3p-Backup-Steps", std::to_string(copy->steps));
  r.headers.emplace_back("A3p-Backup-Schema-Version", std::to_string(copy->schema_version));
  r.stream = [copy](const std::function<bool(std::string_view)>& write,
                    const std::function<bool()>& stop) {
    std::vector<char> buf(1 << 16);
    for (;;) {
      const long n = copy->Read(buf.data(), buf.size());
      if (n <= 0 || stop()) return;
      if (!write(std::string_view(buf.data(), static_cast<std::size_t>(n)))) return;
    }
  };
}

}  // namespace a3p::server
