#include "server/service/backup_copy.h"

#include <fcntl.h>
#include <unistd.h>

#include <random>

#include "storage/backup.h"

namespace a3p::server {

BackupCopy::~BackupCopy() {
  ::close(fd_);
  running_->store(false);
}

long BackupCopy::Read(char* buf, std::size_t n) { return ::read(fd_, buf, n); }

StatusOr<std::unique_ptr<BackupCopy>> Backups::Take() {
  if (database_.empty()) {
    return FailedPreconditionError("this daemon has no database file to back up");
  }
  bool idle = false;
  if (!running_.compare_exchange_strong(idle, true)) {
    return FailedPreconditionError("a backup is being taken: try again when it ends");
  }
  const std::string tmp = database_ + ".backup-" + std::to_string(std::random_device{}());
  StatusOr<storage::BackupInfo> info = storage::BackupDatabase(database_, tmp);
  if (!info.ok()) {
    running_ = false;
    return info.status();
  }
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  ::unlink(tmp.c_str());
  if (fd < 0) {
    running_ = false;
    return InternalError("cannot read the copy " + tmp);
  }
  std::unique_ptr<BackupCopy> copy(new BackupCopy(fd, &running_));
  copy->bytes = info->bytes;
  copy->last_log_id = info->last_log_id;
  copy->steps = info->steps;
  copy->schema_version = info->schema_version;
  return copy;
}

}  // namespace a3p::server
