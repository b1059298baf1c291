// a3p token create | list | revoke (admin; docs/ops.md, "Securing a3pd").
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "clients/tools/cli_command.h"

namespace a3p::tools {
namespace {

using nlohmann::json;

struct CreateArgs {
  std::string role, name;
};

int Create(Context& ctx, const CreateArgs& a) {
  // Not retried (CreateToken posts once): a retry after a lost answer would make a second token.
  StatusOr<std::string> answer = ctx.client.CreateToken(a.role, a.name);
  if (!answer.ok()) return ctx.out.Fail(answer.status());
  return ctx.out.Answer(*answer, [&] {
    const json j = json::parse(*answer);
    std::printf("%s\n", j.value("token", "").c_str());
    std::fprintf(stderr, "token %s (%s): shown this once, keep it\n", j.value("id", "").c_str(),
                 j.value("role", "").c_str());
  });
}

int List(Context& ctx) {
  return SendAndPrint(ctx, "GET", "/v1/tokens", [](const std::string& body) {
    const json list = json::parse(body);
    for (const json& t : list["tokens"]) {
      std::printf("%-12s  %-20s  %-24s  %s%s\n", t.value("id", "").c_str(),
                  t.value("role", "").c_str(), t.value("created_at", "").c_str(),
                  t.value("name", "").c_str(), t.contains("revoked_at") ? "  (revoked)" : "");
    }
  });
}

int Revoke(Context& ctx, const std::string& id) {
  return SendAndPrint(ctx, "DELETE", "/v1/tokens/" + client::UrlEncode(id),
                      [&](const std::string&) { std::printf("revoked %s\n", id.c_str()); });
}

}  // namespace

void AddTokenCommands(Commands& c) {
  CLI::App* token = c.Group("token", "make, list or revoke tokens (admin)");

  auto create = std::make_shared<CreateArgs>();
  CLI::App* cmd = c.Add(token, "create", "make a token; prints its secret once",
                        [create](Context& ctx) { return Create(ctx, *create); });
  cmd->add_option("--role", create->role, "admin, reader or robot:ID")->required();
  cmd->add_option("--name", create->name, "what it is for (shown in listings)");

  c.Add(token, "list", "the tokens, without their secrets", List);

  auto id = std::make_shared<std::string>();
  cmd = c.Add(token, "revoke", "refuse a token from now on",
              [id](Context& ctx) { return Revoke(ctx, *id); });
  cmd->add_option("ID", *id, "the token's id (a3p token list)")->required();
}

}  // namespace a3p::tools
