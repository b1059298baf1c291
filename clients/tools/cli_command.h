// The a3p CLI as a table of subcommands. Each file of clients/tools/cli_*.cc registers its
// commands — name, help, flags — beside the function that runs them; main (cli.cc) parses the
// command line and runs the one given. A command is one request (listings follow their pages);
// its answer is printed for people, or as it is with --json (clients/tools/cli_output.h).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "a3p/client.h"
#include "clients/tools/cli_output.h"

namespace a3p::tools {

// What a command runs with.
struct Context {
  const client::ClientOptions& options;  // resolved (clients/tools/client_flags.h)
  client::Client& client;
  Output& out;
};

using Run = std::function<int(Context&)>;

class Commands {
 public:
  explicit Commands(CLI::App* app) : app_(app) {}

  // A command (`parent` null: at the top); its flags go on the app returned, whose values must
  // outlive the parse (keep them in a struct the run function holds).
  CLI::App* Add(CLI::App* parent, const std::string& name, const std::string& help, Run run);
  // A group of commands (`a3p token create|list|revoke`): one of them must be given.
  CLI::App* Group(const std::string& name, const std::string& help);
  // The run function of the command given. REQUIRES: parsed; one command is required.
  const Run& Chosen() const;

 private:
  CLI::App* app_;
  std::vector<std::pair<CLI::App*, Run>> commands_;
};

// The commands, by file.
void AddTokenCommands(Commands& c);   // cli_tokens.cc: token create, list, revoke
void AddOpsCommands(Commands& c);     // cli_ops.cc: health, backup
void AddReportCommands(Commands& c);  // cli_report.cc: report, import
void AddDecideCommands(Commands& c);  // cli_decide.cc: decision, explore, policy, risk-curve
void AddLookCommands(Commands& c);    // cli_look.cc: table, history, robots, summary, task ...

// Shared by the commands' files.
struct TaskArgs {
  std::string robot, task;
  std::string Name() const { return robot + "/" + task; }
  // The path of the task, or of one of its resources.
  std::string Path(const std::string& tail = "") const;
};
void AddTaskFlags(CLI::App* cmd, TaskArgs* t);  // --robot, --task (both required)

// A request through Client::Send, its answer printed by `text` (the parsed JSON) or as it is.
int SendAndPrint(Context& ctx, const std::string& method, const std::string& path,
                 const std::function<void(const std::string& body)>& text,
                 const std::string& body = "");

}  // namespace a3p::tools
