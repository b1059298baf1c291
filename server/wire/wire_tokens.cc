// The token routes' bodies (docs/api.md, "Tokens"): the request to make one, a token's info (its
// secret only in the answer that made it), the list.
#include <algorithm>

#include "server/wire/json_fields.h"
#include "server/wire/wire.h"
#include "server/wire/wire_parts.h"

namespace a3p::server::wire {
namespace {

using parts::ojson;

ojson TokenJson(const TokenInfo& t) {
  ojson j = {
      {"id", t.id}, {"role", t.role}, {"name", t.name}, {"created_at", Rfc3339(t.created_ms)}};
  if (t.revoked_ms) j["revoked_at"] = Rfc3339(*t.revoked_ms);
  return j;
}

}  // namespace

std::optional<Problem> ParseTokenRequest(std::string_view body, const Limits& limits,
                                         TokenRequest* out) {
  json j;
  if (auto p = ParseJson(body, limits, &j)) return p;
  if (!j.is_object()) return BadRequest("the body must be an object", {{"", "must be an object"}});
  std::vector<FieldError> errors;
  Fields f(j, "", &errors);
  f.Only({"role", "name"});
  const auto role = f.String(
      "role", true, [](std::string_view s) { return ParseRole(s).has_value(); },
      "must be admin, reader or robot:ID");
  const auto name = f.String(
      "name", false,
      [](std::string_view s) {
        return s.size() <= 128 &&
               std::all_of(s.begin(), s.end(), [](char c) { return c >= ' ' && c <= '~'; });
      },
      "must be 0-128 printable ASCII characters (\"pr2 in the lab\")");
  if (!errors.empty()) return InvalidFields(std::move(errors));
  out->role = *role;
  out->name = name.value_or("");
  return std::nullopt;
}

std::string EncodeToken(const TokenInfo& t, const std::string& secret) {
  ojson j = TokenJson(t);
  j["token"] = secret;
  return j.dump();
}

std::string EncodeTokenList(const std::vector<TokenInfo>& tokens) {
  ojson list = ojson::array();
  for (const TokenInfo& t : tokens) list.push_back(TokenJson(t));
  return ojson{{"tokens", std::move(list)}}.dump();
}

}  // namespace a3p::server::wire
