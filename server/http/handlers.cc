#include "server/http/handlers.h"

#include <algorithm>
#include <tuple>

#include "a3p/version.h"
#include "schemas/openapi_embed.h"
#include "server/http/process_metrics.h"
#include "server/service/validate.h"
#include "server/wire/query_params.h"
#include "server/wire/wire.h"

namespace a3p::server {

void Reply::Problem(const server::Problem& p) {
  status = p.http;
  type = "application/problem+json";
  body = EncodeProblem(p);
  // Both say "again, later" (docs/api.md, "Errors"): when, so that clients need not guess. One
  // second is a polling interval, not a promise: a write queue drains within it, a database's
  // failover takes several (docs/ops.md, "Running a cluster"), and a robot asks again meanwhile.
  const bool again = p.http == 429 || p.http == 503;
  const auto named = [](const auto& h) { return h.first == "Retry-After"; };
  if (again && std::none_of(headers.begin(), headers.end(), named)) {
    headers.emplace_back("Retry-After", "1");
  }
}

void Handlers::Healthz(Request&, Reply& r) { r.body = wire::EncodeHealth(true, "alive"); }

void Handlers::Readyz(Request&, Reply& r) {
  const bool ready = service_->ready();
  r.status = ready ? 200 : 503;
  if (!ready) r.headers.emplace_back("Retry-After", "1");
  r.body = wire::EncodeHealth(ready, ready ? "database open, tables loaded" : "loading");
}

void Handlers::OpenApi(Request&, Reply& r) {
  r.type = "application/json";
  r.body = std::string(schemas::OpenApiJson());
}

void Handlers::MetricsText(Request&, Reply& r) {
  WriteStats s = service_->TakeStats();
  for (std::size_t i = 0; i < s.commit_seconds.size(); ++i)
    metrics_->Commit(s.commit_seconds[i], s.group_rows[i]);
  const std::vector<TaskSummary> tasks = service_->Tasks();
  std::int64_t entries = 0, pending = 0;
  for (const TaskSummary& t : tasks) {
    entries += t.entries;
    pending += t.policies_pending;
  }
  const Metrics::Connections conns = metrics_->connections();
  const Ownership::Counters own =
      service_->ownership() ? service_->ownership()->counters() : Ownership::Counters{};
  r.type = "text/plain; version=0.0.4";
  r.body = metrics_->Render({
      {"a3p_steps_logged_total", "Steps committed to the log since start (docs/api.md, \"Words\").",
       static_cast<double>(s.steps_logged)},
      {"a3p_commits_total", "Group commits since start.", static_cast<double>(s.commits)},
      {"a3p_snapshot_failures_total", "Snapshots that could not be written (retried later).",
       static_cast<double>(s.snapshot_failures)},
      {"a3p_database_reconnects_total",
       "Sessions with the database server opened again after one was lost (a failover, a "
       "restart, a broken link; 0 on SQLite).",
       static_cast<double>(s.store.reconnects)},
      {"a3p_commits_in_doubt_total",
       "Commits whose answer was lost, each settled by its token before any client was answered.",
       static_cast<double>(s.store.commits_in_doubt)},
      {"a3p_cluster_leases_held",
       "Task leases this node of a cluster holds now (0 on a daemon alone: docs/ops.md, "
       "\"Running a cluster\").",
       static_cast<double>(own.leases_held)},
      {"a3p_cluster_lease_takes_total",
       "Task leases this node took (a task new to the cluster, or one whose node stopped or "
       "died).",
       static_cast<double>(own.takes)},
      {"a3p_cluster_take_seconds_total",
       "Time this node spent taking task leases and loading their tasks (snapshot and tail), "
       "for the takes that loaded one: what a task's move costs past its lease.",
       own.take_seconds},
      {"a3p_cluster_leases_lost_total",
       "Task leases this node lost while it held the task (lapsed unrenewed, or taken over).",
       static_cast<double>(own.losses)},
      {"a3p_cluster_forwards_total",
       "Requests this node forwarded to the node that holds their task.",
       static_cast<double>(own.forwards)},
      {"a3p_drift_events_total",
       "Changes of a pair's duration distribution found (docs/learning.md).",
       static_cast<double>(s.drift_events)},
      {"a3p_tasks", "Tasks held in memory (on a node of a cluster: those it answers for).",
       static_cast<double>(tasks.size())},
      {"a3p_table_entries", "Counted outcome modes over all tables.", static_cast<double>(entries)},
      {"a3p_history_policies_pending",
       "History points whose policies the background search has still to find.",
       static_cast<double>(pending)},
      {"a3p_event_streams", "Open GET /v1/events streams.",
       static_cast<double>(streams_.load(std::memory_order_relaxed))},
      {"a3p_http_requests_in_flight", "Requests being handled now (this scrape included).",
       static_cast<double>(metrics_->in_flight())},
      {"a3p_answer_warming_pending",
       "Changed tasks whose dashboard answers are still to be computed ahead.",
       static_cast<double>(metrics_->warming())},
      {"a3p_connections_open", "Connections open now (idle keep-alive ones included).",
       static_cast<double>(conns.open)},
      {"a3p_connections_idle", "Open connections held by the event loop, with no request served.",
       static_cast<double>(conns.idle)},
      {"a3p_connections_max",
       "Open connections at most (--max-connections, or what the "
       "open-file limit allows).",
       static_cast<double>(conns.max)},
      {"a3p_connections_shed_total",
       "Idle connections closed to make room for new ones at --max-connections.",
       static_cast<double>(conns.shed)},
  });
  // Per-task series for the tasks with the most outcomes only: one per task of a large fleet
  // would swamp the scraper (--metrics-tasks).
  std::vector<Metrics::TaskSeries> top;
  for (const TaskSummary& t : tasks) top.push_back({t.robot, t.task, t.outcomes, t.entries});
  const std::size_t n = std::min(top.size(), limits_.metrics_tasks);
  std::partial_sort(top.begin(), top.begin() + static_cast<std::ptrdiff_t>(n), top.end(),
                    [](const Metrics::TaskSeries& a, const Metrics::TaskSeries& b) {
                      return std::tie(b.outcomes, a.robot, a.task) <
                             std::tie(a.outcomes, b.robot, b.task);
                    });
  top.resize(n);
  Metrics::RenderTasks(top, &r.body);
  r.body += Metrics::BuildInfo(kVersion, kCompiler);
  AppendProcessMetrics(&r.body);
}

namespace {

// A listing's page: `limit` (1..10000, default 1000) rows after `cursor` (the last key of the
// page before, as the answer's next_cursor gave it: ids joined by '/'). nullopt after a problem.
struct Page {
  std::size_t limit = 1000;
  std::vector<std::string> after;  // the key parts; empty: from the first
};

std::optional<Page> PageOrReply(const Request& q, std::size_t parts, Reply& r) {
  QueryParams p(*q.query);
  Page page;
  page.limit = static_cast<std::size_t>(p.Int("limit", 1, 10000).value_or(1000));
  if (const std::string* c = p.Raw("cursor")) {
    std::size_t at = 0;
    while (at <= c->size()) {
      const std::size_t slash = std::min(c->find('/', at), c->size());
      page.after.push_back(c->substr(at, slash - at));
      at = slash + 1;
    }
    bool valid = page.after.size() == parts;
    for (const std::string& id : page.after) valid = valid && ValidId(id);
    if (!valid) p.Error("cursor", "is not a cursor this listing gave (next_cursor)");
  }
  if (auto problem = p.Problems()) {
    r.Problem(*problem);
    return std::nullopt;
  }
  return page;
}

}  // namespace

// A cluster's fleet-wide listings are made of every node's tasks, as each lists them in its
// summary (docs/api.md, "A cluster's fleet-wide reads").
static constexpr const char* kSummaryPath = "/v1/summary";

void Handlers::Robots(Request& q, Reply& r) {
  const std::optional<Page> page = PageOrReply(q, 1, r);
  if (!page) return;
  const Gathered g = GatherTasks(q, std::nullopt, kSummaryPath, "task_list");
  std::vector<wire::RobotRow> rows;
  std::optional<std::string> next;
  for (const TaskSummary& s : g.tasks) {  // in (robot, task) order
    if (!page->after.empty() && s.robot <= page->after[0]) continue;
    if (rows.empty() || rows.back().robot != s.robot) {
      if (rows.size() == page->limit) {
        next = rows.back().robot;
        break;
      }
      rows.push_back({s.robot, 0, 0});
    }
    ++rows.back().tasks;
    rows.back().outcomes += s.outcomes;
  }
  r.body = wire::EncodeRobots(rows, next);
  if (g.cluster) wire::AddCluster(&r.body, *g.cluster);
}

void Handlers::Summary(Request& q, Reply& r) {
  const std::optional<Page> page = PageOrReply(q, 2, r);
  if (!page) return;
  const Gathered g = GatherTasks(q, std::nullopt, kSummaryPath, "task_list");
  const std::vector<TaskSummary>& all = g.tasks;
  // Another node's part of a fleet-wide read: every task of this node's, in one page.
  const std::size_t limit = q.forwarded ? all.size() : page->limit;
  std::vector<TaskSummary> rows;
  std::optional<std::string> next;
  for (const TaskSummary& s : all) {
    if (!page->after.empty() &&
        std::tie(s.robot, s.task) <= std::tie(page->after[0], page->after[1])) {
      continue;
    }
    if (rows.size() == limit) {
      next = rows.back().robot + "/" + rows.back().task;
      break;
    }
    rows.push_back(s);
  }
  r.body = wire::EncodeSummary(all, rows, next);
  if (g.cluster) wire::AddCluster(&r.body, *g.cluster);
}

void Handlers::TaskList(Request& q, Reply& r) {
  const std::optional<Page> page = PageOrReply(q, 1, r);
  if (!page) return;
  const Gathered g = GatherTasks(q, q.ids[0], q.path, "tasks");
  const std::vector<TaskSummary>& tasks = g.tasks;
  // Another node's part of a fleet-wide read may be empty, and a cluster's listing that may
  // lack tasks proves nothing.
  if (tasks.empty() && !q.forwarded) {
    if (Unsure(g.cluster)) {
      return r.Error(UnavailableError("robot '" + q.ids[0] +
                                      "' has no task on the nodes that answered, and some did "
                                      "not (or hold tasks not yet loaded); ask again"));
    }
    return r.Error(NotFoundError("no robot '" + q.ids[0] + "'"));
  }
  // A part is the node's every task of the robot, in one page.
  const std::size_t limit = q.forwarded ? tasks.size() : page->limit;
  std::vector<TaskSummary> rows;
  std::optional<std::string> next;
  for (const TaskSummary& s : tasks) {
    if (!page->after.empty() && s.task <= page->after[0]) continue;
    if (rows.size() == limit) {
      next = rows.back().task;
      break;
    }
    rows.push_back(s);
  }
  r.body = wire::EncodeTaskList(next, q.ids[0], rows);
  if (g.cluster) wire::AddCluster(&r.body, *g.cluster);
}

void Handlers::PutTask(Request& q, Reply& r) {
  TaskDefinition def;
  if (auto p = wire::ParseDefinition(q.body, limits_, &def)) return r.Problem(*p);
  const Status s =
      service_->PutDefinition(q.ids[0], q.ids[1], std::move(def),
                              [&](const TaskState& t) { r.body = wire::EncodeTaskInfo(t); });
  if (!s.ok()) r.Error(s);
}

void Handlers::GetTask(Request& q, Reply& r) {
  const Status s = service_->WithTask(
      q.ids[0], q.ids[1], [&](const TaskState& t) { r.body = wire::EncodeTaskInfo(t); });
  if (!s.ok()) r.Error(s);
}

void Handlers::DeleteTask(Request& q, Reply& r) {
  if (Status s = service_->DeleteTask(q.ids[0], q.ids[1]); !s.ok()) return r.Error(s);
  r.status = 204;  // no content, so no content type
  r.type.clear();
}

void Handlers::PostOutcomes(Request& q, Reply& r) {
  std::vector<StepIn> steps;
  if (auto p = wire::ParseOutcomes(q.body, limits_, &steps)) return r.Problem(*p);
  Ingest(q, std::move(steps), /*episode=*/false, r);
}

void Handlers::PostEpisode(Request& q, Reply& r) {
  std::vector<StepIn> steps;
  if (auto p = wire::ParseEpisode(q.body, limits_, &steps)) return r.Problem(*p);
  Ingest(q, std::move(steps), /*episode=*/true, r);
}

void Handlers::Ingest(Request& q, std::vector<StepIn> steps, bool episode, Reply& r) {
  StatusOr<IngestResult> res = service_->Ingest(q.ids[0], q.ids[1], std::move(steps));
  if (!res.ok()) return r.Error(res.status());
  if (res->conflict) {
    const std::string at = wire::StepPointer(q.body, episode, *res->conflict, "report_id");
    const char* why = "was logged before with another outcome";
    return r.Problem(MakeProblem(http_errors::kAlreadyExists,
                                 at + " " + why +
                                     ": nothing of this request was stored (a resend repeats its "
                                     "outcome; another outcome needs another report id)",
                                 {{at, why}}));
  }
  r.body = wire::EncodeIngest(*res);
}

void Handlers::GetTable(Request& q, Reply& r) {
  const Status s = service_->WithTask(q.ids[0], q.ids[1],
                                      [&](const TaskState& t) { r.body = wire::EncodeTable(t); });
  if (!s.ok()) r.Error(s);
}

}  // namespace a3p::server
