// Auth: who may do what (docs/ops.md, "Securing a3pd"). Bearer tokens (`Authorization: Bearer
// a3p_...`), stored hashed (storage/token_store.h) and kept in memory by hash, so that checking
// one is a SHA-256 and a map lookup, and a revocation takes effect at once.
//
// Roles: `admin` (everything, tokens included); `reader` (every GET: dashboards, scrapers);
// `robot:ID` (reads and writes of robot ID's tasks, and imports of its rows; nothing else).
// Tokens are enforced once one exists; before that only a daemon on a loopback address may run
// (server/daemon/main.cc refuses a wider one without a token unless told --insecure-no-auth).
//
// On a node of a cluster the tokens live in the database the nodes share; each node reads them
// again every second (Follow), so a token made or revoked through any node holds on all of them
// within a second.
//
// Thread safety: all methods are safe to call from any thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include "a3p/status.h"
#include "server/service/clock.h"
#include "storage/token_store.h"

namespace a3p::server {

struct Principal {
  enum class Role { kAdmin, kReader, kRobot } role = Role::kReader;
  std::string robot;  // kRobot: the robot it acts for
  std::string token_id;
};

struct TokenInfo {
  std::string id, role, name;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> revoked_ms;
};

// The role of "admin", "reader" or "robot:ID"; nullopt when it is none of them.
std::optional<Principal> ParseRole(std::string_view role);

class Auth {
 public:
  // `store` null: tokens are never enforced (the daemon was told --insecure-no-auth).
  static StatusOr<std::unique_ptr<Auth>> Open(std::unique_ptr<storage::TokenStore> store,
                                              Clock clock = SystemNowMs);

  // Makes a token; its info and its secret, which is shown this once and never again.
  StatusOr<std::pair<TokenInfo, std::string>> Create(std::string_view role, std::string name);
  // Stores a given secret (a3pd --admin-token-file): InvalidArgument when it is too short;
  // nothing changes when that secret is stored already: then `stored` (when given) is the token
  // as stored, whose role or revocation may differ from what was asked.
  Status Adopt(std::string_view secret, std::string_view role, std::string name,
               std::optional<TokenInfo>* stored = nullptr);
  std::vector<TokenInfo> List() const;
  Status Revoke(const std::string& id);

  // The principal a bearer token stands for; nullopt when unknown or revoked.
  std::optional<Principal> Check(std::string_view secret) const;
  // Whether requests need a token: a token exists, and auth was not switched off.
  bool enforced() const;

  // Reads the tokens again every `every` from `other` (a connection of its own to the same
  // database, so that no check waits on the query), until destroyed. A read that fails keeps the
  // tokens as they were. No-op when tokens are off.
  void Follow(std::unique_ptr<storage::TokenStore> other, std::chrono::milliseconds every);
  ~Auth();

 private:
  Auth(std::unique_ptr<storage::TokenStore> store, Clock clock)
      : store_(std::move(store)), clock_(clock) {}
  Status Load();
  // The tokens as `all` says. REQUIRES: mu_ held exclusively, or no other thread yet.
  Status Apply(std::vector<storage::TokenRecord> all);

  std::unique_ptr<storage::TokenStore> store_;
  Clock clock_;
  mutable std::shared_mutex mu_;
  std::vector<storage::TokenRecord> tokens_;           // as stored
  std::unordered_map<std::string, Principal> active_;  // by hash
  std::uint64_t loads_ = 0;  // Load()s (this node's own changes), under mu_

  std::unique_ptr<storage::TokenStore> follow_store_;  // the follower's own
  std::mutex follow_mu_;
  std::condition_variable follow_cv_;
  bool follow_stop_ = false;  // under follow_mu_
  std::thread follower_;
};

// SHA-256 of `text`, lowercase hex.
std::string Sha256Hex(std::string_view text);

}  // namespace a3p::server
