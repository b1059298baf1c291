#include "storage/backup.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>

#include "storage/database_file.h"
#include "storage/migrations.h"
#include "storage/sqlite_stmt.h"
#include "storage/store.h"

namespace a3p::storage {
namespace {

struct CloseDb {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using Db = std::unique_ptr<sqlite3, CloseDb>;

StatusOr<Db> OpenDb(const std::string& path, int flags) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  Db db(raw);
  if (rc != SQLITE_OK) return FromSqlite(rc, raw, "open " + path);
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, 5000);
  return db;
}

StatusOr<std::int64_t> One(sqlite3* db, const char* sql) {
  Stmt s;
  if (Status st = s.Prepare(db, sql); !st.ok()) return st;
  const int rc = s.Step();
  if (rc != SQLITE_ROW) return FromSqlite(rc == SQLITE_DONE ? SQLITE_ERROR : rc, db, sql);
  const std::int64_t v = s.Int(0);
  s.Reset();
  return v;
}

Status Fsync(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return InternalError("open " + path + ": " + std::strerror(errno));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return InternalError("fsync " + path + ": " + std::strerror(errno));
  return OkStatus();
}

// A path as an SQLite URI's path ('?', '#' and '%' escaped).
std::string Uri(const std::string& path) {
  std::string u = "file:";
  for (const char c : path) {
    if (c == '?' || c == '#' || c == '%') {
      static const char* hex = "0123456789ABCDEF";
      u += '%';
      u += hex[(static_cast<unsigned char>(c) >> 4) & 15];
      u += hex[static_cast<unsigned char>(c) & 15];
    } else {
      u += c;
    }
  }
  return u + "?immutable=1";
}

// VACUUM INTO from `db` (open) to `out`, then the copy and its folder fsynced.
Status VacuumInto(sqlite3* db, const std::string& out) {
  Stmt v;
  if (Status s = v.Prepare(db, "VACUUM INTO ?1"); !s.ok()) return s;
  v.Bind(1, std::string_view(out));
  const int rc = v.Step();
  v.Reset();
  if (rc != SQLITE_DONE) return FromSqlite(rc, db, "vacuum into " + out);
  if (Status s = Fsync(out, O_RDONLY); !s.ok()) return s;
  return Fsync(FolderOf(out), O_RDONLY | O_DIRECTORY);
}

// The figures of an a3p database (open), checked to be one this a3pd serves.
StatusOr<BackupInfo> Describe(sqlite3* db, const std::string& name) {
  BackupInfo info;
  auto version = One(db, "PRAGMA user_version");
  if (!version.ok()) return version.status();
  info.schema_version = *version;
  if (*version > static_cast<std::int64_t>(Migrations().size())) {
    return FailedPreconditionError(name + " has schema version " + std::to_string(*version) +
                                   ", newer than this a3pd (" +
                                   std::to_string(Migrations().size()) + ")");
  }
  auto tables = One(db,
                    "SELECT count(*) FROM sqlite_schema WHERE type = 'table' AND name IN "
                    "('outcomes', 'tasks', 'robots')");
  if (!tables.ok()) return tables.status();
  if (*tables != 3) return FailedPreconditionError(name + " is SQLite but not an a3p database");
  auto last = One(db, "SELECT coalesce(max(id), 0) FROM outcomes");
  auto count = One(db, "SELECT count(*) FROM outcomes");
  auto tasks = One(db, "SELECT count(*) FROM tasks");
  for (const auto* r : {&last, &count, &tasks}) {
    if (!r->ok()) return r->status();
  }
  info.last_log_id = *last;
  info.steps = *count;
  info.tasks = *tasks;
  std::error_code ec;
  info.bytes = static_cast<std::int64_t>(std::filesystem::file_size(name, ec));
  return info;
}

}  // namespace

// PostgreSQL keeps its own backups, better than a copy a3pd could make.
constexpr const char* kPostgresBackup =
    "a3pd on PostgreSQL leaves backups to the database server: pg_dump of a3p's tables, or "
    "pg_basebackup with WAL archiving for point-in-time recovery (docs/ops.md, \"Storage "
    "engines\")";

StatusOr<BackupInfo> BackupDatabase(const std::string& db, const std::string& out) {
  if (IsPostgres(db)) return FailedPreconditionError(kPostgresBackup);
  if (std::filesystem::exists(out)) return FailedPreconditionError(out + " exists");
  auto src = OpenDb(db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX);
  if (!src.ok()) return src.status();
  if (Status s = VacuumInto(src->get(), out); !s.ok()) {
    std::filesystem::remove(out);
    return s;
  }
  auto copy = OpenDb(out, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX);
  if (!copy.ok()) return copy.status();
  return Describe(copy->get(), out);
}

StatusOr<BackupInfo> InspectBackup(const std::string& file) {
  if (!std::filesystem::is_regular_file(file)) {
    return FailedPreconditionError(file + " is not a file");
  }
  // Read-only and immutable: a backup on a read-only mount has no -wal or -shm to make.
  auto db = OpenDb(Uri(file), SQLITE_OPEN_READONLY | SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX);
  if (!db.ok()) return FailedPreconditionError(file + ": " + db.status().message());
  Stmt check;
  if (Status s = check.Prepare(db->get(), "PRAGMA quick_check"); !s.ok()) {
    return FailedPreconditionError(file + " is not an SQLite database (" + s.message() + ")");
  }
  const int rc = check.Step();
  const std::string verdict = rc == SQLITE_ROW ? check.Text(0) : "";
  check.Reset();
  if (rc != SQLITE_ROW) {
    return FailedPreconditionError(file + " is not an SQLite database (" +
                                   sqlite3_errmsg(db->get()) + ")");
  }
  if (verdict != "ok") return FailedPreconditionError(file + " is damaged: " + verdict);
  auto info = Describe(db->get(), file);
  if (!info.ok()) return FailedPreconditionError(info.status().message());
  return info;
}

StatusOr<BackupInfo> RestoreDatabase(const std::string& from, const std::string& db) {
  if (IsPostgres(db)) return FailedPreconditionError(kPostgresBackup);
  for (const char* suffix : {"", "-wal"}) {
    if (std::filesystem::exists(db + suffix)) {
      return FailedPreconditionError(db + suffix +
                                     " exists: a restore never overwrites a database; stop "
                                     "a3pd and move it (and its -wal, -shm) away first");
    }
  }
  auto info = InspectBackup(from);
  if (!info.ok()) return info.status();
  auto src = OpenDb(Uri(from), SQLITE_OPEN_READONLY | SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX);
  if (!src.ok()) return src.status();
  const std::string part = db + ".restoring";
  std::filesystem::remove(part);
  if (Status s = VacuumInto(src->get(), part); !s.ok()) {
    std::filesystem::remove(part);
    return s;
  }
  std::error_code ec;
  std::filesystem::rename(part, db, ec);
  if (ec) return InternalError("rename " + part + " to " + db + ": " + ec.message());
  if (Status s = Fsync(FolderOf(db), O_RDONLY | O_DIRECTORY); !s.ok()) return s;
  return info;
}

}  // namespace a3p::storage
