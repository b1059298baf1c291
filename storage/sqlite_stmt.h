// The SQLite plumbing of storage/sqlite_store.cc: every SQLite result code mapped to a Status in
// one function, and a prepared statement that binds, steps and resets. Internal to storage/.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "a3p/status.h"

namespace a3p::storage {

inline Status FromSqlite(int rc, sqlite3* db, std::string_view what) {
  if (rc == SQLITE_OK || rc == SQLITE_DONE || rc == SQLITE_ROW) return OkStatus();
  std::string msg =
      std::string(what) + ": " + (db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_PROTOCOL:
      return UnavailableError(std::move(msg));
    case SQLITE_FULL:
      return {StatusCode::kResourceExhausted, std::move(msg)};
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return DataLossError(std::move(msg));
    case SQLITE_CONSTRAINT:
      return {StatusCode::kAlreadyExists, std::move(msg)};
    case SQLITE_READONLY:
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return FailedPreconditionError(std::move(msg));
    default:
      return InternalError(std::move(msg));
  }
}

// A prepared statement, reset after each use.
class Stmt {
 public:
  Stmt() = default;
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  ~Stmt() { sqlite3_finalize(s_); }

  Status Prepare(sqlite3* db, const char* sql) {
    db_ = db;
    return FromSqlite(sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &s_, nullptr), db,
                      "prepare");
  }
  Stmt& Bind(int i, std::int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& Bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  // The text must outlive the statement's next Step (true of every caller: bound, stepped, reset).
  Stmt& Bind(int i, std::string_view v) {
    sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC);
    return *this;
  }
  Stmt& Bind(int i, const std::optional<std::string>& v) {
    if (v) return Bind(i, std::string_view(*v));
    sqlite3_bind_null(s_, i);
    return *this;
  }
  // As text, not copied (a snapshot's blob is megabytes): the bytes must outlive the statement's
  // next Step (true of every caller: bound, stepped, reset).
  Stmt& BindBlob(int i, const void* p, std::size_t n) {
    sqlite3_bind_blob64(s_, i, p, n, SQLITE_STATIC);
    return *this;
  }
  // One step; SQLITE_ROW or SQLITE_DONE are OK.
  int Step() { return sqlite3_step(s_); }
  Status Run(std::string_view what) {
    const int rc = sqlite3_step(s_);
    Reset();
    return FromSqlite(rc, db_, what);
  }
  void Reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  std::int64_t Int(int c) const { return sqlite3_column_int64(s_, c); }
  double Double(int c) const { return sqlite3_column_double(s_, c); }
  bool Null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
  std::string Text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
    return p == nullptr ? std::string()
                        : std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, c)));
  }
  std::optional<std::string> OptText(int c) const {
    return Null(c) ? std::nullopt : std::optional<std::string>(Text(c));
  }
  // Into existing buffers, so a scan of millions of rows does not allocate per row.
  void TextInto(int c, std::string* out) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
    if (p == nullptr) {
      out->clear();
    } else {
      out->assign(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, c)));
    }
  }
  void OptTextInto(int c, std::optional<std::string>* out) const {
    if (Null(c)) {
      out->reset();
      return;
    }
    if (!out->has_value()) out->emplace();
    TextInto(c, &**out);
  }
  std::string_view Blob(int c) const {
    const auto* p = static_cast<const char*>(sqlite3_column_blob(s_, c));
    return p == nullptr
               ? std::string_view()
               : std::string_view(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, c)));
  }
  sqlite3* db() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
  sqlite3_stmt* s_ = nullptr;
};

}  // namespace a3p::storage
