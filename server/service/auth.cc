#include "server/service/auth.h"

#include <openssl/evp.h>
#include <openssl/rand.h>

#include <algorithm>

#include "server/service/validate.h"

namespace a3p::server {
namespace {

constexpr std::string_view kPrefix = "a3p_";
constexpr std::size_t kMinSecret = 32;  // characters of a token given to --admin-token-file

// 32 random bytes, base64url without padding (43 characters).
std::string RandomSecret() {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return "";
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  std::string out;
  unsigned bits = 0, have = 0;
  for (unsigned char b : bytes) {
    bits = (bits << 8) | b;
    have += 8;
    while (have >= 6) {
      have -= 6;
      out += kAlphabet[(bits >> have) & 63];
    }
  }
  if (have > 0) out += kAlphabet[(bits << (6 - have)) & 63];
  return out;
}

TokenInfo InfoOf(const storage::TokenRecord& t) {
  return {t.id, t.role, t.name, t.created_ms, t.revoked_ms};
}

}  // namespace

std::string Sha256Hex(std::string_view text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(text.data(), text.size(), digest, &n, EVP_sha256(), nullptr);
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

std::optional<Principal> ParseRole(std::string_view role) {
  if (role == "admin") return Principal{Principal::Role::kAdmin, "", ""};
  if (role == "reader") return Principal{Principal::Role::kReader, "", ""};
  if (role.rfind("robot:", 0) == 0 && ValidId(role.substr(6)))
    return Principal{Principal::Role::kRobot, std::string(role.substr(6)), ""};
  return std::nullopt;
}

StatusOr<std::unique_ptr<Auth>> Auth::Open(std::unique_ptr<storage::TokenStore> store,
                                           Clock clock) {
  std::unique_ptr<Auth> a(new Auth(std::move(store), clock));
  if (a->store_) RETURN_IF_ERROR(a->Load());
  return a;
}

// REQUIRES: mu_ held exclusively, or no other thread yet.
Status Auth::Load() {
  ASSIGN_OR_RETURN(std::vector<storage::TokenRecord> all, store_->All());
  ++loads_;
  return Apply(std::move(all));
}

Status Auth::Apply(std::vector<storage::TokenRecord> all) {
  std::unordered_map<std::string, Principal> active;
  for (const storage::TokenRecord& t : all) {
    if (t.revoked_ms) continue;
    std::optional<Principal> p = ParseRole(t.role);
    if (!p) return DataLossError("token " + t.id + " has an unknown role '" + t.role + "'");
    p->token_id = t.id;
    active[t.hash] = std::move(*p);
  }
  tokens_ = std::move(all);
  active_ = std::move(active);
  return OkStatus();
}

void Auth::Follow(std::unique_ptr<storage::TokenStore> other, std::chrono::milliseconds every) {
  if (!store_ || follower_.joinable()) return;
  follow_store_ = std::move(other);
  follower_ = std::thread([this, every] {
    std::unique_lock<std::mutex> l(follow_mu_);
    while (!follow_cv_.wait_for(l, every, [&] { return follow_stop_; })) {
      l.unlock();
      const std::uint64_t before = [&] {
        std::shared_lock<std::shared_mutex> r(mu_);
        return loads_;
      }();
      StatusOr<std::vector<storage::TokenRecord>> all = follow_store_->All();
      std::unique_lock<std::shared_mutex> w(mu_);
      // A change made here meanwhile read the tokens after this read did: this one is older.
      if (all.ok() && loads_ == before) {
        (void)Apply(std::move(all).value());  // a bad row: the tokens stay as they were
      }
      w.unlock();
      l.lock();
    }
  });
}

Auth::~Auth() {
  if (!follower_.joinable()) return;
  {
    std::lock_guard<std::mutex> l(follow_mu_);
    follow_stop_ = true;
  }
  follow_cv_.notify_all();
  follower_.join();
}

StatusOr<std::pair<TokenInfo, std::string>> Auth::Create(std::string_view role, std::string name) {
  if (!store_) return FailedPreconditionError("tokens are off (--insecure-no-auth)");
  if (!ParseRole(role))
    return InvalidArgumentError("a role is admin, reader or robot:ID, not '" + std::string(role) +
                                "'");
  const std::string secret = RandomSecret();
  if (secret.empty()) return InternalError("no randomness for a token");
  std::unique_lock<std::shared_mutex> l(mu_);
  const std::string hash = Sha256Hex(std::string(kPrefix) + secret);
  storage::TokenRecord t{hash.substr(0, 12), hash,     std::string(role),
                         std::move(name),    clock_(), std::nullopt};
  RETURN_IF_ERROR(store_->Insert(t));
  RETURN_IF_ERROR(Load());
  return std::make_pair(InfoOf(t), std::string(kPrefix) + secret);
}

Status Auth::Adopt(std::string_view secret, std::string_view role, std::string name,
                   std::optional<TokenInfo>* stored) {
  if (!store_) return FailedPreconditionError("tokens are off (--insecure-no-auth)");
  if (secret.size() < kMinSecret)
    return InvalidArgumentError("a token must be at least 32 characters");
  for (char c : secret) {
    if (c <= ' ' || c > '~') return InvalidArgumentError("a token is printable ASCII, no spaces");
  }
  std::unique_lock<std::shared_mutex> l(mu_);
  const std::string hash = Sha256Hex(secret);
  for (const storage::TokenRecord& t : tokens_) {
    if (t.hash != hash) continue;
    if (stored != nullptr) *stored = InfoOf(t);
    return OkStatus();
  }
  storage::TokenRecord t{hash.substr(0, 12), hash,     std::string(role),
                         std::move(name),    clock_(), std::nullopt};
  RETURN_IF_ERROR(store_->Insert(t));
  return Load();
}

std::vector<TokenInfo> Auth::List() const {
  std::shared_lock<std::shared_mutex> l(mu_);
  std::vector<TokenInfo> out;
  for (const storage::TokenRecord& t : tokens_) out.push_back(InfoOf(t));
  return out;
}

Status Auth::Revoke(const std::string& id) {
  if (!store_) return FailedPreconditionError("tokens are off (--insecure-no-auth)");
  std::unique_lock<std::shared_mutex> l(mu_);
  RETURN_IF_ERROR(store_->Revoke(id, clock_()));
  // Refused from now on, even should the tokens not be read again below.
  std::erase_if(active_, [&](const auto& a) { return a.second.token_id == id; });
  return Load();
}

std::optional<Principal> Auth::Check(std::string_view secret) const {
  const std::string hash = Sha256Hex(secret);
  std::shared_lock<std::shared_mutex> l(mu_);
  const auto it = active_.find(hash);
  if (it == active_.end()) return std::nullopt;
  return it->second;
}

bool Auth::enforced() const {
  if (!store_) return false;
  std::shared_lock<std::shared_mutex> l(mu_);
  return !tokens_.empty();
}

}  // namespace a3p::server
