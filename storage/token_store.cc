#include "storage/token_store.h"

#include "storage/pg_conn.h"
#include "storage/sqlite_stmt.h"

namespace a3p::storage {
namespace {

class SqliteTokenStore final : public TokenStore {
 public:
  explicit SqliteTokenStore(sqlite3* db) : db_(db) {}
  ~SqliteTokenStore() override { sqlite3_close(db_); }
  SqliteTokenStore(const SqliteTokenStore&) = delete;
  SqliteTokenStore& operator=(const SqliteTokenStore&) = delete;
  Status Insert(const TokenRecord& token) override;
  StatusOr<std::vector<TokenRecord>> All() override;
  Status Revoke(const std::string& id, std::int64_t now_ms) override;

 private:
  sqlite3* db_;
};

}  // namespace

StatusOr<std::unique_ptr<TokenStore>> TokenStore::Open(const std::string& db) {
  return IsPostgres(db) ? OpenPostgresTokenStore(db) : OpenSqliteTokenStore(db);
}

StatusOr<std::unique_ptr<TokenStore>> OpenSqliteTokenStore(const std::string& path) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr);
  if (rc != SQLITE_OK) {
    Status s = FromSqlite(rc, db, "open tokens");
    sqlite3_close(db);
    return s;
  }
  sqlite3_busy_timeout(db, 5000);
  return std::unique_ptr<TokenStore>(new SqliteTokenStore(db));
}

Status SqliteTokenStore::Insert(const TokenRecord& t) {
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

StatusOr<std::vector<TokenRecord>> SqliteTokenStore::All() {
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

Status SqliteTokenStore::Revoke(const std::string& id, std::int64_t now_ms) {
  Stmt s;
  RETURN_IF_ERROR(
      s.Prepare(db_, "UPDATE tokens SET revoked_ms = coalesce(revoked_ms, ?) WHERE id = ?"));
  s.Bind(1, now_ms).Bind(2, std::string_view(id));
  RETURN_IF_ERROR(s.Run("revoke token"));
  if (sqlite3_changes(db_) == 0) return NotFoundError("no token '" + id + "'");
  return OkStatus();
}

}  // namespace a3p::storage
