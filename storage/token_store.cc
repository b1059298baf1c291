#include "storage/token_store.h"

#include "storage/sqlite_stmt.h"

namespace a3p::storage {

StatusOr<std::unique_ptr<TokenStore>> TokenStore::Open(const std::string& path) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr);
  if (rc != SQLITE_OK) {
    Status s = FromSqlite(rc, db, "open tokens");
    sqlite3_close(db);
    return s;
  }
  sqlite3_busy_timeout(db, 5000);
  return std::unique_ptr<TokenStore>(new TokenStore(db));
}

TokenStore::~TokenStore() { sqlite3_close(db_); }

Status TokenStore::Insert(const TokenRecord& t) {
  Stmt s;
  RETURN_IF_ERROR(s.Prepare(db_,
                            "INSERT INTO tokens(id, hash, role, name, created_ms, revoked_ms) "
                            "VALUES (?, ?, ?, ?, ?, NULL)"));
  s.Bind(1, std::string_view(t.id))
      .Bind(2, std::string_view(t.hash))
      .Bind(3, std::string_view(t.role))
      .Bind(4, std::string_view(t.name))
      .Bind(5, t.created_ms);
  return s.Run("insert token");
}

StatusOr<std::vector<TokenRecord>> TokenStore::All() {
  Stmt s;
  RETURN_IF_ERROR(s.Prepare(
      db_,
      "SELECT id, hash, role, name, created_ms, revoked_ms FROM tokens ORDER BY created_ms, id"));
  std::vector<TokenRecord> out;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) {
    TokenRecord t{s.Text(0), s.Text(1), s.Text(2), s.Text(3), s.Int(4), std::nullopt};
    if (!s.Null(5)) t.revoked_ms = s.Int(5);
    out.push_back(std::move(t));
  }
  if (rc != SQLITE_DONE) return FromSqlite(rc, db_, "tokens");
  return out;
}

Status TokenStore::Revoke(const std::string& id, std::int64_t now_ms) {
  Stmt s;
  RETURN_IF_ERROR(
      s.Prepare(db_, "UPDATE tokens SET revoked_ms = coalesce(revoked_ms, ?) WHERE id = ?"));
  s.Bind(1, now_ms).Bind(2, std::string_view(id));
  RETURN_IF_ERROR(s.Run("revoke token"));
  if (sqlite3_changes(db_) == 0) return NotFoundError("no token '" + id + "'");
  return OkStatus();
}

}  // namespace a3p::storage
