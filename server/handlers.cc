#include "server/handlers.h"

#include "server/wire.h"

namespace a3p::server {

void Reply::Problem(const server::Problem& p) {
  status = p.http;
  type = "application/problem+json";
  body = EncodeProblem(p);
}

void Handlers::Healthz(Request&, Reply& r) { r.body = wire::EncodeHealth(true, "alive"); }

void Handlers::Readyz(Request&, Reply& r) {
  const bool ready = service_->ready();
  r.status = ready ? 200 : 503;
  r.body = wire::EncodeHealth(ready, ready ? "database open, tables loaded" : "loading");
}

void Handlers::MetricsText(Request&, Reply& r) {
  Service::Stats s = service_->TakeStats();
  for (std::size_t i = 0; i < s.commit_seconds.size(); ++i)
    metrics_->Commit(s.commit_seconds[i], s.group_rows[i]);
  const std::vector<TaskSummary> tasks = service_->Tasks();
  std::int64_t entries = 0;
  for (const TaskSummary& t : tasks) entries += t.entries;
  r.type = "text/plain; version=0.0.4";
  r.body = metrics_->Render({
      {"a3p_outcomes_ingested_total", "Outcomes committed since start.",
       static_cast<double>(s.outcomes_ingested)},
      {"a3p_commits_total", "Group commits since start.", static_cast<double>(s.commits)},
      {"a3p_snapshot_failures_total", "Snapshots that could not be written (retried later).",
       static_cast<double>(s.snapshot_failures)},
      {"a3p_drift_events_total",
       "Changes of a pair's duration distribution found (docs/learning.md).",
       static_cast<double>(s.drift_events)},
      {"a3p_tasks", "Tasks held in memory.", static_cast<double>(tasks.size())},
      {"a3p_table_entries", "Counted outcome modes over all tables.", static_cast<double>(entries)},
  });
}

void Handlers::Robots(Request&, Reply& r) { r.body = wire::EncodeRobots(service_->Tasks()); }

void Handlers::Summary(Request&, Reply& r) { r.body = wire::EncodeSummary(service_->Tasks()); }

void Handlers::TaskList(Request& q, Reply& r) {
  const std::vector<TaskSummary> tasks = service_->Tasks(q.ids[0]);
  if (tasks.empty()) return r.Error(NotFoundError("no robot '" + q.ids[0] + "'"));
  r.body = wire::EncodeTaskList(q.ids[0], tasks);
}

void Handlers::PutTask(Request& q, Reply& r) {
  TaskDefinition def;
  std::string canonical;
  if (auto p = wire::ParseDefinition(q.body, limits_, &def, &canonical)) return r.Problem(*p);
  if (Status s = service_->PutDefinition(q.ids[0], q.ids[1], std::move(def), canonical); !s.ok())
    return r.Error(s);
  GetTask(q, r);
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
  Ingest(q, std::move(steps), r);
}

void Handlers::PostEpisode(Request& q, Reply& r) {
  std::vector<StepIn> steps;
  if (auto p = wire::ParseEpisode(q.body, limits_, &steps)) return r.Problem(*p);
  Ingest(q, std::move(steps), r);
}

void Handlers::Ingest(Request& q, std::vector<StepIn> steps, Reply& r) {
  StatusOr<IngestResult> res = service_->Ingest(q.ids[0], q.ids[1], std::move(steps));
  if (!res.ok()) return r.Error(res.status());
  r.body = wire::EncodeIngest(*res);
}

void Handlers::GetTable(Request& q, Reply& r) {
  const Status s = service_->WithTask(q.ids[0], q.ids[1],
                                      [&](const TaskState& t) { r.body = wire::EncodeTable(t); });
  if (!s.ok()) r.Error(s);
}

void Handlers::GetHistory(Request& q, Reply& r) {
  const Status s = service_->WithTask(q.ids[0], q.ids[1],
                                      [&](const TaskState& t) { r.body = wire::EncodeHistory(t); });
  if (!s.ok()) r.Error(s);
}

}  // namespace a3p::server
