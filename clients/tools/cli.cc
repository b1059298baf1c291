// a3p: the command-line client of a3pd, for people and scripts (docs/clients.md). The commands
// are a table (clients/tools/cli_command.h), each registered beside its implementation in
// clients/tools/cli_*.cc; failures are told by clients/tools/cli_output.h, with its exit codes.
#include "a3p/client.h"
#include "a3p/command_line.h"
#include "clients/tools/cli_command.h"
#include "clients/tools/cli_output.h"
#include "clients/tools/client_flags.h"

namespace {

constexpr const char* kAbout =
    "a3p: the command-line client of a3pd (docs/clients.md)\n"
    "exit codes: 0 done; 2 usage; 3 daemon unreachable; 4 request refused (4xx); 5 daemon "
    "error (5xx); 6 local file unreadable; 7 import done, rows left out (skip mode)";

}  // namespace

int main(int argc, char** argv) {
  using namespace a3p::tools;
  CLI::App app{kAbout, "a3p"};
  app.fallthrough();  // --server, --json, --token may follow the command
  app.require_subcommand(1);
  ClientFlags flags;
  AddClientFlags(app, &flags);
  bool as_json = false;
  app.add_flag("--json", as_json,
               "print the daemon's JSON answer as it is (errors: problem+json, on stdout)");

  Commands commands(&app);
  AddTokenCommands(commands);
  AddOpsCommands(commands);
  AddReportCommands(commands);
  AddDecideCommands(commands);
  AddLookCommands(commands);
  a3p::ParseOrExit(app, argc, argv);

  Output out(as_json);
  a3p::client::ClientOptions options = flags.Resolved();
  options.on_problem = [&out](int status, const std::string& body) { out.Problem(status, body); };
  a3p::client::Client client(options);
  Context ctx{options, client, out};
  return commands.Chosen()(ctx);
}
