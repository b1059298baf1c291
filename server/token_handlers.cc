// The token routes (docs/api.md, "Tokens"): POST /v1/tokens makes one and answers its secret
// this once; GET lists them without secrets; DELETE revokes one at once. Admin only (the route
// table's Access::kAdmin), and before the first token exists, anyone the loopback-only daemon
// serves: that is how the first admin token is made (server/auth.h).
#include <nlohmann/json.hpp>

#include "server/auth.h"
#include "server/handlers.h"
#include "server/json_fields.h"
#include "server/wire.h"

namespace a3p::server {
namespace {

nlohmann::ordered_json TokenJson(const TokenInfo& t) {
  nlohmann::ordered_json j = {{"id", t.id},
                              {"role", t.role},
                              {"name", t.name},
                              {"created_at", wire::Rfc3339(t.created_ms)}};
  if (t.revoked_ms) j["revoked_at"] = wire::Rfc3339(*t.revoked_ms);
  return j;
}

}  // namespace

void Handlers::CreateToken(Request& q, Reply& r) {
  if (auth_ == nullptr)
    return r.Error(FailedPreconditionError("tokens are off (--insecure-no-auth)"));
  wire::json body;
  if (auto p = wire::ParseJson(q.body, limits_, &body)) return r.Problem(*p);
  if (!body.is_object())
    return r.Problem(BadRequest("the body must be an object", {{"", "must be an object"}}));
  std::vector<FieldError> errors;
  wire::Fields f(body, "", &errors);
  f.Only({"role", "name"});
  const auto role = f.String(
      "role", true, [](std::string_view s) { return ParseRole(s).has_value(); },
      "must be admin, reader or robot:ID");
  const auto name = f.String(
      "name", false, [](std::string_view s) { return ValidReportId(s) || s.empty(); },
      "must be 0-128 printable ASCII characters without spaces");
  if (!errors.empty()) return r.Problem(InvalidFields(std::move(errors)));
  StatusOr<std::pair<TokenInfo, std::string>> made = auth_->Create(*role, name.value_or(""));
  if (!made.ok()) return r.Error(made.status());
  nlohmann::ordered_json j = TokenJson(made->first);
  j["token"] = made->second;  // the one time the secret leaves the daemon
  r.status = 201;
  r.no_store = true;
  r.body = j.dump();
}

void Handlers::ListTokens(Request&, Reply& r) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  if (auth_ != nullptr) {
    for (const TokenInfo& t : auth_->List()) list.push_back(TokenJson(t));
  }
  r.body = nlohmann::ordered_json{{"tokens", list}}.dump();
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
