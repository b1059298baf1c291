#include "clients/tools/cli_command.h"

namespace a3p::tools {

CLI::App* Commands::Add(CLI::App* parent, const std::string& name, const std::string& help,
                        Run run) {
  CLI::App* cmd = (parent != nullptr ? parent : app_)->add_subcommand(name, help);
  commands_.emplace_back(cmd, std::move(run));
  return cmd;
}

CLI::App* Commands::Group(const std::string& name, const std::string& help) {
  CLI::App* group = app_->add_subcommand(name, help);
  group->require_subcommand(1);
  return group;
}

const Run& Commands::Chosen() const {
  for (const auto& [cmd, run] : commands_) {
    if (cmd->parsed()) return run;
  }
  static const Run kNone = [](Context&) { return static_cast<int>(kUsage); };
  return kNone;  // not reached: the app requires a command
}

std::string TaskArgs::Path(const std::string& tail) const {
  return client::TaskPath(robot, task, tail);
}

void AddTaskFlags(CLI::App* cmd, TaskArgs* t) {
  cmd->add_option("--robot", t->robot, "robot id")->required();
  cmd->add_option("--task", t->task, "task id")->required();
}

int SendAndPrint(Context& ctx, const std::string& method, const std::string& path,
                 const std::function<void(const std::string& body)>& text,
                 const std::string& body) {
  StatusOr<std::string> answer = ctx.client.Send(method, path, body);
  if (!answer.ok()) return ctx.out.Fail(answer.status());
  return ctx.out.Answer(*answer, [&] { text(*answer); });
}

}  // namespace a3p::tools
