// TokenStore: the API tokens of a database (table `tokens`, migration 3). A token's secret is
// never stored: only its SHA-256 (hex), beside a public id, a role ("admin", "reader",
// "robot:ID"), a name, and when it was made and revoked. Its own connection to the database:
// token changes are rare and must not wait on, or hold up, the outcome writer.
//
// Thread safety: none; the owner (server/service/auth.h) serialises calls.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "a3p/status.h"

namespace a3p::storage {

struct TokenRecord {
  std::string id;    // public (the hash's first 12 hex digits): shown in listings, used to revoke
  std::string hash;  // SHA-256 of the secret, lowercase hex
  std::string role;
  std::string name;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> revoked_ms;
};

class TokenStore {
 public:
  // Opens the tokens of the database `db` (a SQLite path or a PostgreSQL connection string, as
  // OpenStore). REQUIRES: the database was migrated (OpenStore did it).
  static StatusOr<std::unique_ptr<TokenStore>> Open(const std::string& db);
  virtual ~TokenStore() = default;

  // AlreadyExists when the id or the hash is taken.
  virtual Status Insert(const TokenRecord& token) = 0;
  virtual StatusOr<std::vector<TokenRecord>> All() = 0;
  // NotFound for an unknown id; revoking twice keeps the first time.
  virtual Status Revoke(const std::string& id, std::int64_t now_ms) = 0;
};

StatusOr<std::unique_ptr<TokenStore>> OpenSqliteTokenStore(const std::string& path);
StatusOr<std::unique_ptr<TokenStore>> OpenPostgresTokenStore(const std::string& conninfo);

}  // namespace a3p::storage
