// a3p: the command-line client of a3pd, for people and scripts (docs/clients.md). Each command
// is one request (listings follow their pages); the answer is printed for people, or as it is
// with --json; failures are told by clients/tools/cli_output.h, with its exit codes.
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "a3p/client.h"
#include "a3p/command_line.h"
#include "clients/tools/cli_ops.h"
#include "clients/tools/cli_output.h"
#include "clients/tools/import_source.h"
#include "clients/tools/print_table.h"

namespace {

using namespace a3p;
using namespace a3p::tools;
using nlohmann::json;

constexpr const char* kAbout =
    "a3p: the command-line client of a3pd (docs/clients.md)\n"
    "exit codes: 0 done; 2 usage; 3 daemon unreachable; 4 request refused (4xx); 5 daemon "
    "error (5xx); 6 local file unreadable; 7 import done, rows left out (skip mode)";

void PrintFigures(const json& f) {
  std::printf("expected %.2f s, VaR %.2f s, CVaR %.2f s, outlier probability %.4f",
              f.value("expected_time", 0.0), f.value("var", 0.0), f.value("cvar", 0.0),
              f.value("outlier_probability", 0.0));
  if (f.contains("deadline_probability")) {
    std::printf(", P(on time) %.4f", f["deadline_probability"].get<double>());
  }
  std::printf("\n");
}

std::string PolicyText(const json& p) {
  std::string s;
  for (const auto& [state, approach] : p.items()) {
    s += (s.empty() ? "" : ", ") + state + ": " + approach.get<std::string>();
  }
  return s;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// The path of a task, or of one of its resources.
struct TaskArgs {
  std::string robot, task;
  std::string Path(const std::string& tail = "") const {
    return "/v1/robots/" + client::UrlEncode(robot) + "/tasks/" + client::UrlEncode(task) + tail;
  }
};
void AddTask(CLI::App* cmd, TaskArgs* t) {
  cmd->add_option("--robot", t->robot, "robot id")->required();
  cmd->add_option("--task", t->task, "task id")->required();
}

// Reads a whole local file ("-": stdin).
std::optional<std::string> Slurp(const std::string& path) {
  std::ostringstream s;
  if (path == "-") {
    s << std::cin.rdbuf();
    return s.str();
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  s << in.rdbuf();
  return s.str();
}

// The import command: streams the file, then lists what the daemon refused.
int Import(client::Client& c, Output& out, const std::string& file, const std::string& format,
           const std::string& mode) {
  StatusOr<ImportInput> in = OpenImport(file, format);
  if (!in.ok()) return out.FileError(file == "-" ? "stdin" : file, in.status().message());
  const bool tty = isatty(STDERR_FILENO) != 0;
  auto progress = [tty](std::uint64_t sent, std::uint64_t total) {
    if (!tty) return;
    if (total == 0)
      return (void)std::fprintf(stderr, "\r  %.1f MB", static_cast<double>(sent) / 1e6);
    const int width = 40;
    const int filled = static_cast<int>(width * sent / total);
    std::fprintf(stderr, "\r  [%s%s] %3d%%  %.1f/%.1f MB",
                 std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), ' ').c_str(),
                 static_cast<int>(100 * sent / total), static_cast<double>(sent) / 1e6,
                 static_cast<double>(total) / 1e6);
  };
  StatusOr<client::ImportAnswer> r =
      c.Import(std::move(in->body), in->content_type, mode, progress);
  if (tty) std::fputc('\n', stderr);
  if (!r.ok()) return out.Fail(r.status());
  out.Answer(r->json, [&] {
    std::printf("%lld rows read, %lld accepted, %lld duplicates, %lld rejected\n",
                static_cast<long long>(r->rows), static_cast<long long>(r->accepted),
                static_cast<long long>(r->duplicates), static_cast<long long>(r->rejected_count));
    for (const auto& x : r->rejected) {
      std::printf("  line %lld%s%s: %s\n", static_cast<long long>(x.line),
                  x.field.empty() ? "" : " ", x.field.c_str(), x.reason.c_str());
    }
    const auto listed = static_cast<std::int64_t>(r->rejected.size());
    if (r->rejected_count > listed) {
      std::printf("  ... and %lld more rejected rows\n",
                  static_cast<long long>(r->rejected_count - listed));
    }
  });
  return r->rejected_count > 0 ? kPartial : kDone;
}

// Prints every page of a listing (`key`: its array), following next_cursor; with --json, the
// one page asked for.
int Listing(client::Client& c, Output& out, const std::string& path, const char* key,
            std::optional<int> limit, const std::string& cursor,
            const std::function<void(const json&)>& row,
            const std::function<void(const json&)>& head = {}) {
  std::string next = cursor;
  for (bool first = true;; first = false) {
    std::string q = path + "?";
    if (limit) q += "limit=" + std::to_string(*limit) + "&";
    if (!next.empty()) q += "cursor=" + client::UrlEncode(next);
    StatusOr<std::string> body = c.Send("GET", q);
    if (!body.ok()) return out.Fail(body.status());
    if (out.json()) return out.Answer(*body, [] {});
    const json j = json::parse(*body);
    if (first && head) head(j);
    for (const json& r : j.value(key, json::array())) row(r);
    next = j.value("next_cursor", "");
    if (next.empty()) return kDone;
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string server = "http://127.0.0.1:7433";
  bool as_json = false;
  CLI::App app{kAbout, "a3p"};
  app.fallthrough();  // --server, --json, --token may follow the command
  app.require_subcommand(1);
  CLI::Option* server_flag =
      app.add_option("--server", server,
                     "the daemon (not given: the URL in $A3P_ADDRESS_FILE, else $A3P_LISTEN)")
          ->envname("A3P_SERVER")
          ->capture_default_str();
  app.add_flag("--json", as_json,
               "print the daemon's JSON answer as it is (errors: problem+json, on stdout)");
  client::ClientOptions options;
  app.add_option("--token", options.token, "bearer token (docs/ops.md, \"Securing a3pd\")")
      ->envname("A3P_TOKEN");
  app.add_option("--ca-file", options.ca_file, "https: PEM CA bundle to verify the daemon with")
      ->envname("A3P_CA_FILE");

  // Tokens.
  std::string role, token_name, token_id;
  CLI::App* token = app.add_subcommand("token", "make, list or revoke tokens (admin)");
  token->require_subcommand(1);
  CLI::App* token_create = token->add_subcommand("create", "make a token; prints its secret once");
  token_create->add_option("--role", role, "admin, reader or robot:ID")->required();
  token_create->add_option("--name", token_name, "what it is for (shown in listings)");
  CLI::App* token_list = token->add_subcommand("list", "the tokens, without their secrets");
  CLI::App* token_revoke = token->add_subcommand("revoke", "refuse a token from now on");
  token_revoke->add_option("ID", token_id, "the token's id (a3p token list)")->required();

  // Operations.
  double health_timeout = 3;
  CLI::App* health = app.add_subcommand(
      "health", "is the daemon ready? (the container's probe: exit 0 ready, 3 no answer, 5 not)");
  health->add_option("--timeout", health_timeout, "seconds to wait for the answer")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  std::string backup_out;
  CLI::App* backup = app.add_subcommand(
      "backup", "write a consistent copy of the daemon's database to a file (admin)");
  backup->add_option("--out", backup_out, "the file to write (must not exist)")->required();

  // Reporting.
  std::string file, mode = "strict", format = "auto";
  CLI::App* import =
      app.add_subcommand("import", "stream a CSV or NDJSON file of logged durations");
  import->add_option("FILE", file, "the file; - for stdin")->required();
  import
      ->add_option("--mode", mode,
                   "strict: one bad row and nothing is imported; skip: bad rows are left out "
                   "and listed (exit 7)")
      ->check(CLI::IsMember({"strict", "skip"}))
      ->capture_default_str();
  import
      ->add_option("--format", format,
                   "auto: by the extension (.csv; .ndjson .jsonl .json), else by the content")
      ->check(CLI::IsMember({"auto", "csv", "ndjson"}))
      ->capture_default_str();

  TaskArgs task_args;
  std::string state, approach, report_id, episode, next_state;
  double duration = 0;
  bool end = false;
  CLI::App* report = app.add_subcommand("report", "report one outcome: the time an approach took");
  AddTask(report, &task_args);
  report->add_option("--state", state, "the state")->required();
  report->add_option("--approach", approach, "the approach (none: a plain state, with --episode)");
  report->add_option("--duration", duration, "seconds")->required()->check(CLI::PositiveNumber);
  report->add_option("--report-id", report_id, "makes a resend harmless (counted once)");
  report->add_option("--episode", episode, "the episode it belongs to");
  report->add_option("--next-state", next_state, "the state it led to");
  report->add_flag("--end", end, "the last step of its episode");

  // Deciding.
  double risk = 1.0;
  std::optional<double> deadline;
  bool explore_rule = false;
  int steps = 21;
  auto risk_option = [&](CLI::App* cmd) {
    return cmd->add_option("--risk", risk, "risk level in [0, 1]")->check(CLI::Range(0.0, 1.0));
  };
  CLI::App* decision = app.add_subcommand("decision", "the approach to take in a state at risk r");
  AddTask(decision, &task_args);
  decision->add_option("--state", state, "the state")->required();
  risk_option(decision)->required();
  decision->add_option("--deadline", deadline, "seconds; adds P(on time)");
  decision->add_flag("--explore", explore_rule, "apply the exploration rule");
  std::string approaches;
  std::optional<double> greedy_risk;
  CLI::App* explore = app.add_subcommand("explore", "what a learning robot should run in a state");
  AddTask(explore, &task_args);
  explore->add_option("--state", state, "the state")->required();
  explore->add_option("--approaches", approaches, "candidates in order, comma-separated");
  explore->add_option("--risk", greedy_risk, "greedy by the policy at this risk (default: least Q)")
      ->check(CLI::Range(0.0, 1.0));
  CLI::App* policy = app.add_subcommand("policy", "the whole-task policy at risk r");
  AddTask(policy, &task_args);
  risk_option(policy)->required();
  policy->add_option("--deadline", deadline, "seconds; adds P(on time)");
  CLI::App* curve = app.add_subcommand("risk-curve", "policies and figures over a grid of r");
  AddTask(curve, &task_args);
  curve->add_option("--steps", steps, "grid points")
      ->check(CLI::Range(2, 1001))
      ->capture_default_str();

  // Looking.
  CLI::App* table = app.add_subcommand("table", "the learned A3P table");
  AddTask(table, &task_args);
  CLI::App* history = app.add_subcommand("history", "how a task learned over time");
  AddTask(history, &task_args);
  std::optional<int> limit;
  std::string cursor;
  auto page_options = [&](CLI::App* cmd) {
    cmd->add_option("--limit", limit, "rows per page (with --json: the one page printed)")
        ->check(CLI::Range(1, 10000));
    cmd->add_option("--cursor", cursor, "start after this next_cursor");
  };
  CLI::App* robots = app.add_subcommand("robots", "the robots, with their task and outcome counts");
  page_options(robots);
  CLI::App* summary = app.add_subcommand("summary", "the fleet: every task's counts");
  page_options(summary);

  // Task definitions.
  std::string definition_file;
  CLI::App* task_cmd = app.add_subcommand("task", "get, store or delete a task's definition");
  task_cmd->require_subcommand(1);
  CLI::App* task_get = task_cmd->add_subcommand("get", "the task: profile, counts, definition");
  AddTask(task_get, &task_args);
  CLI::App* task_put = task_cmd->add_subcommand("put", "store a definition (docs/api.md)");
  AddTask(task_put, &task_args);
  task_put->add_option("--file", definition_file, "the definition's JSON; - for stdin")->required();
  CLI::App* task_delete = task_cmd->add_subcommand("delete", "drop the task with its log");
  AddTask(task_delete, &task_args);

  ParseOrExit(app, argc, argv);

  Output out(as_json);
  options.server = DaemonUrl(server_flag->count() > 0, server);
  if (health->parsed()) return Health(options, health_timeout, out);
  options.on_problem = [&out](int status, const std::string& body) { out.Problem(status, body); };
  client::Client c(options);
  auto send = [&](const std::string& method, const std::string& path,
                  const std::function<void(const json&)>& text, const std::string& body = "") {
    StatusOr<std::string> answer = c.Send(method, path, body);
    if (!answer.ok()) return out.Fail(answer.status());
    return out.Answer(*answer, [&] { text(answer->empty() ? json() : json::parse(*answer)); });
  };

  if (token_create->parsed()) {
    // Not retried (Send posts once): a retry after a lost answer would make a second token.
    StatusOr<std::string> answer = c.CreateToken(role, token_name);
    if (!answer.ok()) return out.Fail(answer.status());
    return out.Answer(*answer, [&] {
      const json j = json::parse(*answer);
      std::printf("%s\n", j.value("token", "").c_str());
      std::fprintf(stderr, "token %s (%s): shown this once, keep it\n", j.value("id", "").c_str(),
                   j.value("role", "").c_str());
    });
  }
  if (token_list->parsed()) {
    return send("GET", "/v1/tokens", [](const json& j) {
      for (const json& t : j["tokens"]) {
        std::printf("%-12s  %-20s  %-24s  %s%s\n", t.value("id", "").c_str(),
                    t.value("role", "").c_str(), t.value("created_at", "").c_str(),
                    t.value("name", "").c_str(), t.contains("revoked_at") ? "  (revoked)" : "");
      }
    });
  }
  if (token_revoke->parsed()) {
    return send("DELETE", "/v1/tokens/" + client::UrlEncode(token_id),
                [&](const json&) { std::printf("revoked %s\n", token_id.c_str()); });
  }
  if (import->parsed()) return Import(c, out, file, format, mode);
  if (backup->parsed()) return Backup(c, out, backup_out);

  const TaskArgs& t = task_args;
  const std::string name = t.robot + "/" + t.task;
  if (report->parsed()) {
    json o = {{"state", state}, {"duration", duration}};
    if (!approach.empty()) o["approach"] = approach;
    if (!report_id.empty()) o["report_id"] = report_id;
    if (!episode.empty()) o["episode"] = episode;
    if (!next_state.empty()) o["next_state"] = next_state;
    if (end) o["end"] = true;
    return send(
        "POST", t.Path("/outcomes"),
        [](const json& j) {
          std::printf("%d accepted, %d duplicates\n", j.value("accepted", 0),
                      j.value("duplicates", 0));
          for (const json& e : j.value("events", json::array())) {
            std::printf("  %s: %s %s\n", e.value("kind", "").c_str(), e.value("state", "").c_str(),
                        e.value("approach", "").c_str());
          }
        },
        json{{"outcomes", json::array({o})}}.dump());
  }
  if (decision->parsed()) {
    std::string q =
        t.Path("/decision") + "?state=" + client::UrlEncode(state) + "&risk=" + Num(risk);
    if (deadline) q += "&deadline=" + Num(*deadline);
    if (explore_rule) q += "&explore=true";
    return send("GET", q, [&](const json& d) {
      std::printf("in %s at r = %g: %s%s%s\n", state.c_str(), risk, d.value("approach", "").c_str(),
                  d.value("explored", false) ? " (explored)" : "",
                  d.value("untried", false) ? ", untried: no figures yet" : "");
      if (!d.value("untried", false)) {
        std::printf("  ");
        PrintFigures(d);
      }
      for (const json& a : d.value("alternatives", json::array())) {
        std::printf("  %-10s ", a.value("approach", "").c_str());
        PrintFigures(a);
      }
    });
  }
  if (explore->parsed()) {
    std::string q = t.Path("/explore") + "?state=" + client::UrlEncode(state);
    if (!approaches.empty()) q += "&approaches=" + client::UrlEncode(approaches);
    if (greedy_risk) q += "&greedy=risk&risk=" + Num(*greedy_risk);
    return send("GET", q, [&](const json& e) {
      std::printf("in %s: %s (greedy %s%s)\n", state.c_str(), e.value("approach", "").c_str(),
                  e.value("greedy", "").c_str(), e.value("explored", false) ? ", explored" : "");
    });
  }
  if (policy->parsed()) {
    std::string q = t.Path("/policy") + "?risk=" + Num(risk);
    if (deadline) q += "&deadline=" + Num(*deadline);
    return send("GET", q, [&](const json& p) {
      std::printf("policy at r = %g from %s (%s): %s\n  ", risk, p.value("start", "").c_str(),
                  p.value("method", "").c_str(), PolicyText(p["policy"]).c_str());
      PrintFigures(p);
    });
  }
  if (curve->parsed()) {
    return send(
        "GET", t.Path("/risk-curve") + "?steps=" + std::to_string(steps), [](const json& rc) {
          std::printf("  %6s %10s %10s %8s  policy\n", "risk", "expected", "CVaR", "P(out)");
          for (const json& pt : rc["points"]) {
            std::printf("  %6.3f %10.2f %10.2f %8.4f  %s\n", pt.value("risk", 0.0),
                        pt.value("expected_time", 0.0), pt.value("cvar", 0.0),
                        pt.value("outlier_probability", 0.0), PolicyText(pt["policy"]).c_str());
          }
          for (const json& sw : rc["switch_points"]) {
            std::printf("switch at r = %.3f: {%s} -> {%s}\n", sw.value("risk", 0.0),
                        PolicyText(sw["from"]).c_str(), PolicyText(sw["to"]).c_str());
          }
        });
  }
  if (table->parsed()) {
    StatusOr<client::TableView> v = c.Table(t.robot, t.task);
    if (!v.ok()) return out.Fail(v.status());
    return out.Answer(v->json, [&] {
      std::printf("%s (%s): %lld outcomes, %lld entries\n", name.c_str(), v->profile.c_str(),
                  static_cast<long long>(v->outcomes), static_cast<long long>(v->entries));
      tools::PrintTable(*v);
    });
  }
  if (history->parsed()) {
    return send("GET", t.Path("/history"), [&](const json& h) {
      std::printf("%s: %d outcomes, %d entries\n  %-24s %10s %8s\n", name.c_str(),
                  h.value("outcomes", 0), h.value("entries", 0), "at", "outcomes", "entries");
      for (const json& p : h.value("points", json::array())) {
        std::printf("  %-24s %10d %8d\n", p.value("at", "").c_str(), p.value("outcomes", 0),
                    p.value("entries", 0));
      }
    });
  }
  if (robots->parsed()) {
    return Listing(c, out, "/v1/robots", "robots", limit, cursor, [](const json& r) {
      std::printf("%-24s %4d tasks %10lld outcomes\n", r.value("robot", "").c_str(),
                  r.value("tasks", 0), static_cast<long long>(r.value("outcomes", 0LL)));
    });
  }
  if (summary->parsed()) {
    return Listing(
        c, out, "/v1/summary", "task_list", limit, cursor,
        [](const json& s) {
          std::printf("  %-24s %-16s %-7s %10lld outcomes %5d entries  last %s\n",
                      s.value("robot", "").c_str(), s.value("task", "").c_str(),
                      s.value("profile", "").c_str(),
                      static_cast<long long>(s.value("outcomes", 0LL)), s.value("entries", 0),
                      s.value("last_at", "").c_str());
        },
        [](const json& j) {
          std::printf("%d robots, %d tasks, %lld outcomes, %lld entries\n", j.value("robots", 0),
                      j.value("tasks", 0), static_cast<long long>(j.value("outcomes", 0LL)),
                      static_cast<long long>(j.value("entries", 0LL)));
        });
  }
  if (task_get->parsed()) {
    return send("GET", t.Path(), [&](const json& j) {
      std::printf("%s (%s): %d outcomes, %d entries, since %s\n", name.c_str(),
                  j.value("profile", "").c_str(), j.value("outcomes", 0), j.value("entries", 0),
                  j.value("created_at", "").c_str());
      if (j.contains("definition") && !j["definition"].is_null()) {
        std::printf("%s\n", j["definition"].dump(2).c_str());
      } else {
        std::printf("no definition stored (a3p task put)\n");
      }
    });
  }
  if (task_put->parsed()) {
    const std::optional<std::string> body = Slurp(definition_file);
    if (!body) return out.FileError(definition_file, "cannot open it");
    return send(
        "PUT", t.Path(),
        [&](const json& j) {
          std::printf("stored %s (%s)\n", name.c_str(), j.value("profile", "").c_str());
        },
        *body);
  }
  if (task_delete->parsed()) {
    return send("DELETE", t.Path(),
                [&](const json&) { std::printf("deleted %s\n", name.c_str()); });
  }
  return kUsage;  // require_subcommand(1): not reached
}
