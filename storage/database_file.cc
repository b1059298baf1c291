#include "storage/database_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "storage/store.h"

namespace a3p::storage {
namespace {

std::string Octal(mode_t m) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04o", static_cast<unsigned>(m & 07777));
  return buf;
}

std::string Who() {
  return "uid " + std::to_string(geteuid()) + ", gid " + std::to_string(getegid());
}

std::string Owner(const struct stat& st) {
  return "owner uid " + std::to_string(st.st_uid) + ", gid " + std::to_string(st.st_gid) +
         ", mode " + Octal(st.st_mode);
}

// The fix for a permission problem, in and out of a container.
std::string PermissionFix(const std::string& what) {
  return "; give a3pd's user write access (chown " + std::to_string(geteuid()) + " " + what +
         "), or run a3pd as the owner (containers: a named volume, or `--user UID:GID` of the "
         "folder's owner; docs/ops.md, \"Deploying\")";
}

std::optional<std::string> FileProblem(const std::string& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) return std::nullopt;  // absent: it will be created
  if (S_ISDIR(st.st_mode)) return file + " is a folder, not a database file: give --db FILE";
  if (::access(file.c_str(), R_OK | W_OK) != 0 && errno == EACCES) {
    return "permission denied: a3pd (" + Who() + ") cannot write " + file + " (" + Owner(st) + ")" +
           PermissionFix(file);
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> DatabaseProblem(const std::string& db) {
  const std::string dir = FolderOf(db);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) {
    if (errno == EACCES) {
      return "permission denied: a3pd (" + Who() + ") cannot reach the folder " + dir +
             PermissionFix(dir);
    }
    return "the folder " + dir + " does not exist: create it (mkdir -p " + dir +
           ") or point --db at a file in a folder that exists";
  }
  if (!S_ISDIR(st.st_mode)) return dir + " is not a folder";
  struct statvfs vfs {};
  if (::statvfs(dir.c_str(), &vfs) == 0 && (vfs.f_flag & ST_RDONLY) != 0) {
    return dir +
           " is on a read-only file system: a3pd writes its database there; mount a "
           "writable volume (containers: -v a3p-data:/data) or point --db elsewhere";
  }
  for (const char* suffix : {"", "-wal", "-shm", "-lock"}) {
    if (auto p = FileProblem(db + suffix)) return p;
  }
  struct stat file {};
  const bool exists = ::stat(db.c_str(), &file) == 0;
  if (::access(dir.c_str(), W_OK | X_OK) != 0 && errno == EACCES) {
    // SQLite makes -wal and -shm files beside the database, so even an existing one needs it.
    return "permission denied: a3pd (" + Who() + ") cannot " +
           (exists ? "make the -wal and -shm files of " + db + " in " : "create " + db + " in ") +
           dir + " (" + Owner(st) + ")" + PermissionFix(dir);
  }
  return std::nullopt;
}

std::string ExplainOpenFailure(const std::string& db, const Status& failure) {
  if (IsPostgres(db)) {
    return DescribeDatabase(db) + ": " + failure.message() +
           (failure.code() == StatusCode::kUnavailable
                ? ": check the connection string (--db), that the server runs and takes a3pd's "
                  "user (docs/ops.md, \"Storage engines\")"
                : "");
  }
  if (auto p = DatabaseProblem(db)) return *p;
  const std::string& m = failure.message();
  struct statvfs vfs {};
  const std::string dir = FolderOf(db);
  const bool full = failure.code() == StatusCode::kResourceExhausted ||
                    (::statvfs(dir.c_str(), &vfs) == 0 &&
                     static_cast<unsigned long long>(vfs.f_bavail) * vfs.f_frsize < (1ULL << 20));
  if (full) {
    return "the file system of " + dir + " is full (" +
           std::to_string(static_cast<unsigned long long>(vfs.f_bavail) * vfs.f_frsize) +
           " bytes free): free some space or move the database; nothing was changed (" + m + ")";
  }
  if (failure.code() == StatusCode::kDataLoss) {
    return db + " is not an a3p database (not SQLite, encrypted, or damaged: " + m +
           "): check --db; a3pd never overwrites such a file. A damaged database: restore a "
           "backup (docs/ops.md, \"Backup and restore\")";
  }
  if (m.find("newer than this a3pd") != std::string::npos) {
    return db + ": " + m +
           ": it was written by a newer a3pd; run that version, or restore a backup made "
           "before the upgrade (docs/ops.md, \"Upgrades\")";
  }
  if (m.find("locked") != std::string::npos || m.find("busy") != std::string::npos) {
    return db + " is locked by another process (" + m + "): stop it first";
  }
  return "cannot open " + db + ": " + failure.ToString();
}

std::string FolderOf(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? "." : parent.string();
}

void RemoveStaleCopies(const std::string& db) {
  const std::filesystem::path path(db);
  const std::string prefix = path.filename().string() + ".backup-";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(FolderOf(db), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 || name == path.filename().string() + ".restoring") {
      std::filesystem::remove(entry.path(), ec);
    }
  }
}

StatusOr<DatabaseLock> DatabaseLock::Take(const std::string& db) {
  // A file of its own, not the database: closing any descriptor of the database file would drop
  // the POSIX locks SQLite holds on it.
  const std::string path = db + "-lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0660);
  if (fd < 0) {
    return FailedPreconditionError("cannot make " + path + ": " + std::strerror(errno));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return FailedPreconditionError(db + " is in use by another a3pd (it holds " + path +
                                   "): one daemon per database; stop the other first");
  }
  return DatabaseLock(fd);
}

DatabaseLock::~DatabaseLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace a3p::storage
