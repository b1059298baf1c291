// Fleet-wide reads on a node of a cluster (docs/api.md, "A cluster's fleet-wide reads"): every
// node answers for the tasks it holds, so a listing is this node's tasks and the others' parts,
// asked at once, and says which nodes answered. Handlers::AdoptFor, AskOthers, GatherTasks,
// Unsure.
#include <algorithm>
#include <map>
#include <tuple>

#include "server/http/handlers.h"

namespace a3p::server {

std::int64_t Handlers::AdoptFor(Request& q, const std::optional<std::string>& robot,
                                const std::optional<std::string>& task) {
  if (service_->ownership() == nullptr || q.forwarded) return 0;
  return static_cast<std::int64_t>(service_->AdoptUnheld(robot, task, q.cancelled));
}

std::optional<wire::ClusterReport> Handlers::AskOthers(
    Request& q, const std::string& path, const std::multimap<std::string, std::string>& query,
    const std::function<bool(const std::string& body)>& use) {
  Ownership* own = service_->ownership();
  if (own == nullptr || q.forwarded) return std::nullopt;
  wire::ClusterReport report;
  report.node = own->node();
  const Ownership::View view = own->Cluster();
  if (view.known) report.membership_age_s = view.age_s;
  const std::vector<PeerAnswer> answers =
      q.ask_peers ? q.ask_peers(path, query) : std::vector<PeerAnswer>{};
  report.nodes = 1 + static_cast<std::int64_t>(answers.size());
  for (const PeerAnswer& a : answers) {
    if (a.status == 200 && use(a.body)) continue;
    report.missing.push_back(
        {a.node, a.url,
         a.status == 0 ? a.body
                       : "answered " + std::to_string(a.status) +
                             (a.status == 200 ? " with a body that is not its part" : "")});
  }
  return report;
}

bool Handlers::Unsure(const std::optional<wire::ClusterReport>& c) {
  return c && (!c->missing.empty() || c->unloaded > 0 || !c->membership_age_s);
}

Handlers::Gathered Handlers::GatherTasks(Request& q, const std::optional<std::string>& robot,
                                         const std::string& path, const char* member) {
  Gathered g;
  // Taken first: what this node takes is then in its own part.
  const std::int64_t unloaded = AdoptFor(q, robot, std::nullopt);
  std::vector<TaskSummary> theirs;
  static const std::multimap<std::string, std::string> kWhole;  // a part is never paged
  g.cluster = AskOthers(q, path, kWhole, [&](const std::string& body) {
    StatusOr<std::vector<TaskSummary>> part = wire::DecodeTaskSummaries(body, member);
    if (!part.ok()) return false;
    for (TaskSummary& s : *part) {
      if (!robot || s.robot == *robot) theirs.push_back(std::move(s));
    }
    return true;
  });
  if (g.cluster) g.cluster->unloaded = unloaded;
  g.tasks = service_->Tasks(robot);
  if (theirs.empty()) return g;
  // One per task: two nodes answer for one while it changes hands, and the one that saw more
  // outcomes is the newer.
  for (TaskSummary& s : theirs) g.tasks.push_back(std::move(s));
  std::stable_sort(g.tasks.begin(), g.tasks.end(), [](const TaskSummary& a, const TaskSummary& b) {
    return std::tie(a.robot, a.task, b.outcomes) < std::tie(b.robot, b.task, a.outcomes);
  });
  g.tasks.erase(std::unique(g.tasks.begin(), g.tasks.end(),
                            [](const TaskSummary& a, const TaskSummary& b) {
                              return a.robot == b.robot && a.task == b.task;
                            }),
                g.tasks.end());
  return g;
}

}  // namespace a3p::server
