// The PostgreSQL implementation of TokenStore (table `tokens`, storage/pg_migrations.h).
#include "storage/pg_conn.h"
#include "storage/token_store.h"

namespace a3p::storage {
namespace {

class PostgresTokenStore final : public TokenStore {
 public:
  explicit PostgresTokenStore(std::unique_ptr<PgConn> db) : db_(std::move(db)) {}

  // After the server restarted or failed over: connected again, statements prepared again.
  Status Ready() {
    if (db_->up()) return OkStatus();
    RETURN_IF_ERROR(db_->Reconnect());
    Status s = Prepare();
    if (!s.ok()) db_->MarkBroken();
    return s;
  }

  Status Prepare() {
    RETURN_IF_ERROR(db_->Prepare("token_insert",
                                 "INSERT INTO tokens(id, hash, role, name, created_ms, revoked_ms) "
                                 "VALUES ($1, $2, $3, $4, $5, NULL)",
                                 "prepare tokens"));
    RETURN_IF_ERROR(db_->Prepare(
        "token_all",
        "SELECT id, hash, role, name, created_ms, revoked_ms FROM tokens ORDER BY created_ms, id",
        "prepare tokens"));
    return db_->Prepare("token_revoke",
                        "UPDATE tokens SET revoked_ms = coalesce(revoked_ms, $1) WHERE id = $2",
                        "prepare tokens");
  }

  Status Insert(const TokenRecord& t) override {
    RETURN_IF_ERROR(Ready());
    PgParams p;
    p.Add(std::string_view(t.id))
        .Add(std::string_view(t.hash))
        .Add(std::string_view(t.role))
        .Add(std::string_view(t.name))
        .Add(t.created_ms);
    return db_->Run("token_insert", p, "insert token").status();
  }

  StatusOr<std::vector<TokenRecord>> All() override {
    RETURN_IF_ERROR(Ready());
    ASSIGN_OR_RETURN(PgResult q, db_->Run("token_all", PgParams(), "tokens"));
    std::vector<TokenRecord> out;
    for (int i = 0; i < q.rows(); ++i) {
      TokenRecord t{std::string(q.Text(i, 0)),
                    std::string(q.Text(i, 1)),
                    std::string(q.Text(i, 2)),
                    std::string(q.Text(i, 3)),
                    q.Int(i, 4),
                    std::nullopt};
      if (!q.Null(i, 5)) t.revoked_ms = q.Int(i, 5);
      out.push_back(std::move(t));
    }
    return out;
  }

  Status Revoke(const std::string& id, std::int64_t now_ms) override {
    RETURN_IF_ERROR(Ready());
    PgParams p;
    p.Add(now_ms).Add(std::string_view(id));
    ASSIGN_OR_RETURN(PgResult r, db_->Run("token_revoke", p, "revoke token"));
    if (r.affected() == 0) return NotFoundError("no token '" + id + "'");
    return OkStatus();
  }

 private:
  std::unique_ptr<PgConn> db_;
};

}  // namespace

StatusOr<std::unique_ptr<TokenStore>> OpenPostgresTokenStore(const std::string& conninfo) {
  ASSIGN_OR_RETURN(std::unique_ptr<PgConn> db, PgConn::Connect(conninfo));
  auto store = std::make_unique<PostgresTokenStore>(std::move(db));
  RETURN_IF_ERROR(store->Prepare());
  return std::unique_ptr<TokenStore>(std::move(store));
}

}  // namespace a3p::storage
