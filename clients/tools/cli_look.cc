// a3p table, history, robots, summary, and task get | put | delete: what the daemon has learned
// and the tasks' definitions.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "clients/tools/cli_command.h"
#include "clients/tools/print_table.h"

namespace a3p::tools {
namespace {

using nlohmann::json;

int Table(Context& ctx, const TaskArgs& t) {
  StatusOr<client::TableView> v = ctx.client.Table(t.robot, t.task);
  if (!v.ok()) return ctx.out.Fail(v.status());
  return ctx.out.Answer(v->json, [&] {
    std::printf("%s (%s): %lld outcomes, %lld entries\n", t.Name().c_str(), v->profile.c_str(),
                static_cast<long long>(v->outcomes), static_cast<long long>(v->entries));
    PrintTable(*v);
  });
}

int History(Context& ctx, const TaskArgs& t) {
  return SendAndPrint(ctx, "GET", t.Path("/history"), [&](const std::string& body) {
    const json h = json::parse(body);
    std::printf("%s: %d outcomes, %d entries\n  %-24s %10s %8s\n", t.Name().c_str(),
                h.value("outcomes", 0), h.value("entries", 0), "at", "outcomes", "entries");
    for (const json& p : h.value("points", json::array())) {
      std::printf("  %-24s %10d %8d\n", p.value("at", "").c_str(), p.value("outcomes", 0),
                  p.value("entries", 0));
    }
  });
}

struct PageArgs {
  std::optional<int> limit;
  std::string cursor;
};

// Prints every page of a listing (`key`: its array), following next_cursor; with --json, the
// one page asked for.
int Listing(Context& ctx, const std::string& path, const char* key, const PageArgs& page,
            const std::function<void(const json&)>& row,
            const std::function<void(const json&)>& head = {}) {
  std::string next = page.cursor;
  for (bool first = true;; first = false) {
    std::string q = path + "?";
    if (page.limit) q += "limit=" + std::to_string(*page.limit) + "&";
    if (!next.empty()) q += "cursor=" + client::UrlEncode(next);
    StatusOr<std::string> body = ctx.client.Send("GET", q);
    if (!body.ok()) return ctx.out.Fail(body.status());
    if (ctx.out.json()) return ctx.out.Answer(*body, [] {});
    const json j = json::parse(*body);
    if (first && head) head(j);
    for (const json& r : j.value(key, json::array())) row(r);
    next = j.value("next_cursor", "");
    if (next.empty()) return kDone;
  }
}

int Robots(Context& ctx, const PageArgs& page) {
  return Listing(ctx, "/v1/robots", "robots", page, [](const json& r) {
    std::printf("%-24s %4d tasks %10lld outcomes\n", r.value("robot", "").c_str(),
                r.value("tasks", 0), static_cast<long long>(r.value("outcomes", 0LL)));
  });
}

int Summary(Context& ctx, const PageArgs& page) {
  return Listing(
      ctx, "/v1/summary", "task_list", page,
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

int TaskGet(Context& ctx, const TaskArgs& t) {
  return SendAndPrint(ctx, "GET", t.Path(), [&](const std::string& body) {
    const json j = json::parse(body);
    std::printf("%s (%s): %d outcomes, %d entries, since %s\n", t.Name().c_str(),
                j.value("profile", "").c_str(), j.value("outcomes", 0), j.value("entries", 0),
                j.value("created_at", "").c_str());
    if (j.contains("definition") && !j["definition"].is_null()) {
      std::printf("%s\n", j["definition"].dump(2).c_str());
    } else {
      std::printf("no definition stored (a3p task put)\n");
    }
  });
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

struct PutArgs {
  TaskArgs task;
  std::string file;
};

int TaskPut(Context& ctx, const PutArgs& a) {
  const std::optional<std::string> body = Slurp(a.file);
  if (!body) return ctx.out.FileError(a.file, "cannot open it");
  return SendAndPrint(
      ctx, "PUT", a.task.Path(),
      [&](const std::string& answer) {
        std::printf("stored %s (%s)\n", a.task.Name().c_str(),
                    json::parse(answer).value("profile", "").c_str());
      },
      *body);
}

int TaskDelete(Context& ctx, const TaskArgs& t) {
  return SendAndPrint(ctx, "DELETE", t.Path(),
                      [&](const std::string&) { std::printf("deleted %s\n", t.Name().c_str()); });
}

// A command of one task: --robot and --task, then `run`.
void AddTaskCommand(Commands& c, CLI::App* parent, const std::string& name, const std::string& help,
                    int (*run)(Context&, const TaskArgs&)) {
  auto t = std::make_shared<TaskArgs>();
  AddTaskFlags(c.Add(parent, name, help, [t, run](Context& ctx) { return run(ctx, *t); }), t.get());
}

void AddPageFlags(CLI::App* cmd, PageArgs* p) {
  cmd->add_option("--limit", p->limit, "rows per page (with --json: the one page printed)")
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--cursor", p->cursor, "start after this next_cursor");
}

}  // namespace

void AddLookCommands(Commands& c) {
  AddTaskCommand(c, nullptr, "table", "the learned A3P table", Table);
  AddTaskCommand(c, nullptr, "history", "how a task learned over time", History);

  auto robots = std::make_shared<PageArgs>();
  AddPageFlags(c.Add(nullptr, "robots", "the robots, with their task and outcome counts",
                     [robots](Context& ctx) { return Robots(ctx, *robots); }),
               robots.get());
  auto summary = std::make_shared<PageArgs>();
  AddPageFlags(c.Add(nullptr, "summary", "the fleet: every task's counts",
                     [summary](Context& ctx) { return Summary(ctx, *summary); }),
               summary.get());

  CLI::App* task = c.Group("task", "get, store or delete a task's definition");
  AddTaskCommand(c, task, "get", "the task: profile, counts, definition", TaskGet);
  auto put = std::make_shared<PutArgs>();
  CLI::App* cmd = c.Add(task, "put", "store a definition (docs/api.md)",
                        [put](Context& ctx) { return TaskPut(ctx, *put); });
  AddTaskFlags(cmd, &put->task);
  cmd->add_option("--file", put->file, "the definition's JSON; - for stdin")->required();
  AddTaskCommand(c, task, "delete", "drop the task with its log", TaskDelete);
}

}  // namespace a3p::tools
