// The token routes (docs/api.md, "Tokens"): POST /v1/tokens makes one and answers its secret
// this once; GET lists them without secrets; DELETE revokes one at once. Admin only (the route
// table's Access::kAdmin), and before the first token exists, anyone the loopback-only daemon
// serves: that is how the first admin token is made (server/service/auth.h).
#include "server/http/handlers.h"
#include "server/service/auth.h"
#include "server/wire/wire.h"

namespace a3p::server {

void Handlers::CreateToken(Request& q, Reply& r) {
  if (auth_ == nullptr)
    return r.Error(FailedPreconditionError("tokens are off (--insecure-no-auth)"));
  wire::TokenRequest asked;
  if (auto p = wire::ParseTokenRequest(q.body, limits_, &asked)) return r.Problem(*p);
  // Tokens are enforced once one exists, and only an admin may list or make them: a first token
  // of another role would lock every admin route out until a restart.
  if (!auth_->enforced() && asked.role != "admin") {
    return r.Error(FailedPreconditionError(
        "the first token must be an admin token (tokens are enforced once one exists, and only "
        "an admin can make or list them): make one first, a3p token create --role admin, then "
        "make the " +
        asked.role + " token with it"));
  }
  StatusOr<std::pair<TokenInfo, std::string>> made = auth_->Create(asked.role, asked.name);
  if (!made.ok()) return r.Error(made.status());
  r.status = 201;
  r.no_store = true;
  r.body = wire::EncodeToken(made->first, made->second);
}

void Handlers::ListTokens(Request&, Reply& r) {
  r.body = wire::EncodeTokenList(auth_ != nullptr ? auth_->List() : std::vector<TokenInfo>{});
}

void Handlers::RevokeToken(Request& q, Reply& r) {
  if (auth_ == nullptr)
    return r.Error(FailedPreconditionError("tokens are off (--insecure-no-auth)"));
  if (Status s = auth_->Revoke(q.ids[0]); !s.ok()) return r.Error(s);
  r.status = 204;
  r.type.clear();
  r.body.clear();
}

}  // namespace a3p::server
