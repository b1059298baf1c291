// a3p: the command-line client of a3pd, for people and scripts (docs/contract.md §7).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "a3p/client.h"
#include "a3p/command_line.h"
#include "clients/tools/print_table.h"

namespace {

using namespace a3p;

int Fail(const Status& s) {
  std::fprintf(stderr, "a3p: %s\n", s.ToString().c_str());
  switch (s.code()) {
    case StatusCode::kUnavailable:
      return 3;
    case StatusCode::kInvalidArgument:
    case StatusCode::kNotFound:
    case StatusCode::kFailedPrecondition:
    case StatusCode::kResourceExhausted:
    case StatusCode::kAlreadyExists:
    case StatusCode::kOutOfRange:
      return 4;
    default:
      return 5;
  }
}

void PrintFigures(const client::Figures& f) {
  std::printf("expected %.2f s, VaR %.2f s, CVaR %.2f s, outlier probability %.4f", f.expected_time,
              f.var, f.cvar, f.outlier_probability);
  if (f.deadline_probability) std::printf(", P(on time) %.4f", *f.deadline_probability);
  std::printf("\n");
}

std::string PolicyText(const std::map<std::string, std::string>& p) {
  std::string s;
  for (const auto& [state, approach] : p) s += (s.empty() ? "" : ", ") + state + ": " + approach;
  return s;
}

// The options shared by the commands that name a task.
struct TaskArgs {
  std::string robot, task;
};
void AddTask(CLI::App* cmd, TaskArgs* t) {
  cmd->add_option("--robot", t->robot, "robot id")->required();
  cmd->add_option("--task", t->task, "task id")->required();
}

}  // namespace

int main(int argc, char** argv) {
  std::string server = "http://127.0.0.1:7433";
  bool as_json = false;
  CLI::App app{
      "a3p: the command-line client of a3pd (docs/clients.md)\n"
      "exit codes: 0 done; 2 usage; 3 daemon unreachable; 4 request refused (4xx); "
      "5 daemon error",
      "a3p"};
  app.fallthrough();  // --server and --json may follow the command
  app.require_subcommand(1);
  app.add_option("--server", server, "the daemon")->envname("A3P_SERVER")->capture_default_str();
  app.add_flag("--json", as_json, "print the daemon's JSON answer as it is");
  client::ClientOptions options;
  app.add_option("--token", options.token, "bearer token (docs/ops.md, \"Securing a3pd\")")
      ->envname("A3P_TOKEN");
  app.add_option("--ca-file", options.ca_file, "https: PEM CA bundle to verify the daemon with")
      ->envname("A3P_CA_FILE");

  std::string role, token_name, token_id;
  CLI::App* token = app.add_subcommand("token", "make, list or revoke tokens (admin)");
  token->require_subcommand(1);
  CLI::App* token_create = token->add_subcommand("create", "make a token; prints its secret once");
  token_create->add_option("--role", role, "admin, reader or robot:ID")->required();
  token_create->add_option("--name", token_name, "what it is for (shown in listings)");
  CLI::App* token_list = token->add_subcommand("list", "the tokens, without their secrets");
  CLI::App* token_revoke = token->add_subcommand("revoke", "refuse a token from now on");
  token_revoke->add_option("ID", token_id, "the token's id (a3p token list)")->required();

  std::string file, mode = "strict";
  CLI::App* import =
      app.add_subcommand("import", "stream a .csv or .ndjson file of logged durations");
  import->add_option("FILE", file, "the file")->required();
  import
      ->add_option("--mode", mode,
                   "strict: one bad row and nothing is imported; skip: bad rows "
                   "are listed")
      ->check(CLI::IsMember({"strict", "skip"}))
      ->capture_default_str();

  TaskArgs task_args;
  std::string state;
  double risk = 1.0;
  std::optional<double> deadline;
  int steps = 21;
  CLI::App* table = app.add_subcommand("table", "the learned A3P table");
  AddTask(table, &task_args);
  CLI::App* decision = app.add_subcommand("decision", "the approach to take in a state at risk r");
  AddTask(decision, &task_args);
  decision->add_option("--state", state, "the state")->required();
  decision->add_option("--risk", risk, "risk level in [0, 1]")
      ->required()
      ->check(CLI::Range(0.0, 1.0));
  decision->add_option("--deadline", deadline, "seconds; adds P(on time)");
  CLI::App* policy = app.add_subcommand("policy", "the whole-task policy at risk r");
  AddTask(policy, &task_args);
  policy->add_option("--risk", risk, "risk level in [0, 1]")
      ->required()
      ->check(CLI::Range(0.0, 1.0));
  policy->add_option("--deadline", deadline, "seconds; adds P(on time)");
  CLI::App* curve = app.add_subcommand("risk-curve", "policies and figures over a grid of r");
  AddTask(curve, &task_args);
  curve->add_option("--steps", steps, "grid points")
      ->check(CLI::Range(2, 1001))
      ->capture_default_str();
  ParseOrExit(app, argc, argv);

  options.server = server;
  client::Client c(options);

  if (token->parsed()) {
    if (token_revoke->parsed()) {
      if (Status s = c.RevokeToken(token_id); !s.ok()) return Fail(s);
      std::printf("revoked %s\n", token_id.c_str());
      return 0;
    }
    StatusOr<std::string> answer =
        token_create->parsed() ? c.CreateToken(role, token_name) : c.ListTokens();
    if (!answer.ok()) return Fail(answer.status());
    const nlohmann::json j = nlohmann::json::parse(*answer, nullptr, false);
    if (as_json || !j.is_object()) return std::printf("%s\n", answer->c_str()) < 0 ? 5 : 0;
    if (token_create->parsed()) {
      std::printf("%s\n", j.value("token", "").c_str());
      std::fprintf(stderr, "token %s (%s): shown this once, keep it\n", j.value("id", "").c_str(),
                   j.value("role", "").c_str());
      return 0;
    }
    for (const auto& t : j["tokens"]) {
      std::printf("%-12s  %-20s  %-24s  %s%s\n", t.value("id", "").c_str(),
                  t.value("role", "").c_str(), t.value("created_at", "").c_str(),
                  t.value("name", "").c_str(), t.contains("revoked_at") ? "  (revoked)" : "");
    }
    (void)token_list;
    return 0;
  }

  if (import->parsed()) {
    const bool ndjson = file.size() > 7 && (file.ends_with(".ndjson") || file.ends_with(".jsonl"));
    const bool tty = isatty(STDERR_FILENO) != 0;
    auto progress = [tty](std::uint64_t sent, std::uint64_t total) {
      if (!tty || total == 0) return;
      const int width = 40;
      const int filled = static_cast<int>(width * sent / total);
      std::fprintf(stderr, "\r  [%s%s] %3d%%  %.1f/%.1f MB",
                   std::string(static_cast<std::size_t>(filled), '#').c_str(),
                   std::string(static_cast<std::size_t>(width - filled), ' ').c_str(),
                   static_cast<int>(100 * sent / total), static_cast<double>(sent) / 1e6,
                   static_cast<double>(total) / 1e6);
    };
    StatusOr<client::ImportAnswer> r =
        c.Import(file, ndjson ? "application/x-ndjson" : "text/csv", mode, progress);
    if (tty) std::fputc('\n', stderr);
    if (!r.ok()) return Fail(r.status());
    if (as_json) {
      std::printf("%s\n", r->json.c_str());
      return 0;
    }
    std::printf("%lld rows read, %lld accepted, %lld duplicates, %lld rejected\n",
                static_cast<long long>(r->rows), static_cast<long long>(r->accepted),
                static_cast<long long>(r->duplicates), static_cast<long long>(r->rejected_count));
    for (const auto& x : r->rejected) {
      std::printf("  line %lld%s%s: %s\n", static_cast<long long>(x.line),
                  x.field.empty() ? "" : " ", x.field.c_str(), x.reason.c_str());
    }
    return 0;
  }

  const std::string& robot = task_args.robot;
  const std::string& task = task_args.task;
  if (table->parsed()) {
    StatusOr<client::TableView> t = c.Table(robot, task);
    if (!t.ok()) return Fail(t.status());
    if (as_json) return std::printf("%s\n", t->json.c_str()) < 0 ? 5 : 0;
    std::printf("%s/%s (%s): %lld outcomes, %lld entries\n", robot.c_str(), task.c_str(),
                t->profile.c_str(), static_cast<long long>(t->outcomes),
                static_cast<long long>(t->entries));
    tools::PrintTable(*t);
    return 0;
  }
  if (decision->parsed()) {
    StatusOr<client::Decision> d = c.Decide(robot, task, state, risk, deadline);
    if (!d.ok()) return Fail(d.status());
    if (as_json) return std::printf("%s\n", d->json.c_str()) < 0 ? 5 : 0;
    std::printf("in %s at r = %g: %s\n  ", state.c_str(), risk, d->approach.c_str());
    PrintFigures(d->figures);
    for (const auto& [a, f] : d->alternatives) {
      std::printf("  %-10s ", a.c_str());
      PrintFigures(f);
    }
    return 0;
  }
  if (policy->parsed()) {
    StatusOr<client::PolicyAnswer> p = c.Policy(robot, task, risk, deadline);
    if (!p.ok()) return Fail(p.status());
    if (as_json) return std::printf("%s\n", p->json.c_str()) < 0 ? 5 : 0;
    std::printf("policy at r = %g from %s (%s): %s\n  ", risk, p->start.c_str(), p->method.c_str(),
                PolicyText(p->policy).c_str());
    PrintFigures(p->figures);
    return 0;
  }
  if (curve->parsed()) {
    StatusOr<client::RiskCurveAnswer> rc = c.RiskCurve(robot, task, steps);
    if (!rc.ok()) return Fail(rc.status());
    if (as_json) return std::printf("%s\n", rc->json.c_str()) < 0 ? 5 : 0;
    std::printf("  %6s %10s %10s %8s  policy\n", "risk", "expected", "CVaR", "P(out)");
    for (const auto& pt : rc->points) {
      std::printf("  %6.3f %10.2f %10.2f %8.4f  %s\n", pt.risk, pt.figures.expected_time,
                  pt.figures.cvar, pt.figures.outlier_probability, PolicyText(pt.policy).c_str());
    }
    for (const auto& sw : rc->switch_points) {
      std::printf("switch at r = %.3f: {%s} -> {%s}\n", sw.risk, PolicyText(sw.from).c_str(),
                  PolicyText(sw.to).c_str());
    }
    return 0;
  }
  return kUsageExit;  // require_subcommand(1): not reached
}
