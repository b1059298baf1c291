#include "server/http/routes.h"

#include <cstdio>
#include <cstdlib>

namespace a3p::server {

RouteTable::RouteTable() {
  using H = Handlers;
  using enum Access;
  constexpr BodyKind kJsonBody = BodyKind::kJson;
  routes_ = {
      // Probes, scrapers and the description.
      {.method = "GET",
       .pattern = "/healthz",
       .handler = &H::Healthz,
       .access = kPublic,
       .lenient_query = true,
       .response_schema = "health"},
      {.method = "GET",
       .pattern = "/readyz",
       .handler = &H::Readyz,
       .access = kPublic,
       .lenient_query = true,
       .response_schema = "health"},
      {.method = "GET",
       .pattern = "/metrics",
       .handler = &H::MetricsText,
       .access = kFleetRead,
       .lenient_query = true},
      {.method = "GET",
       .pattern = "/v1/openapi.json",
       .handler = &H::OpenApi,
       .access = kPublic,
       .lenient_query = true},
      // The fleet.
      {.method = "GET",
       .pattern = "/v1/robots",
       .handler = &H::Robots,
       .access = kFleetRead,
       .params = {"limit", "cursor"},
       .response_schema = "robots"},
      {.method = "GET",
       .pattern = "/v1/summary",
       .handler = &H::Summary,
       .access = kFleetRead,
       .params = {"limit", "cursor"},
       .response_schema = "summary"},
      {.method = "GET",
       .pattern = "/v1/tasks/{task}/fleet",
       .handler = &H::GetFleet,
       .access = kFleetRead,
       .params = {"risk", "limit", "cursor"},
       .response_schema = "fleet"},
      {.method = "GET",
       .pattern = "/v1/events",
       .handler = &H::Events,
       .access = kFleetRead,
       .params = {"robot", "task"}},
      // Reporting.
      {.method = "POST",
       .pattern = "/v1/import",
       .handler = &H::Import,
       .access = kImport,
       .params = {"mode", "source", "columns"},
       .body = BodyKind::kStream,
       .request_schema = "import-row",
       .response_schema = "import-result"},
      {.method = "POST",
       .pattern = "/v1/robots/{robot}/tasks/{task}/outcomes",
       .handler = &H::PostOutcomes,
       .access = kRobotWrite,
       .body = kJsonBody,
       .request_schema = "outcomes-request",
       .response_schema = "ingest-result"},
      {.method = "POST",
       .pattern = "/v1/robots/{robot}/tasks/{task}/episodes",
       .handler = &H::PostEpisode,
       .access = kRobotWrite,
       .body = kJsonBody,
       .request_schema = "episode-request",
       .response_schema = "ingest-result"},
      // Tasks.
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks",
       .handler = &H::TaskList,
       .access = kRobotRead,
       .params = {"limit", "cursor"},
       .response_schema = "task-list"},
      {.method = "PUT",
       .pattern = "/v1/robots/{robot}/tasks/{task}",
       .handler = &H::PutTask,
       .access = kRobotWrite,
       .body = kJsonBody,
       .request_schema = "task-definition",
       .response_schema = "task"},
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}",
       .handler = &H::GetTask,
       .access = kRobotRead,
       .response_schema = "task"},
      {.method = "DELETE",
       .pattern = "/v1/robots/{robot}/tasks/{task}",
       .handler = &H::DeleteTask,
       .access = kRobotWrite},
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}/table",
       .handler = &H::GetTable,
       .access = kRobotRead,
       .cacheable = true,
       .response_schema = "table"},
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}/history",
       .handler = &H::GetHistory,
       .access = kRobotRead,
       .params = {"since", "limit", "cursor"},
       .cacheable = true,
       .shows_history = true,
       .response_schema = "history"},
      // Deciding.
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}/decision",
       .handler = &H::GetDecision,
       .access = kRobotRead,
       .params = {"state", "risk", "deadline", "explore"},
       .cacheable = true,
       .response_schema = "decision"},
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}/explore",
       .handler = &H::GetExplore,
       .access = kRobotRead,
       .params = {"state", "approaches", "greedy", "risk", "u1", "u2"},
       .response_schema = "explore"},
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}/policy",
       .handler = &H::GetPolicy,
       .access = kRobotRead,
       .params = {"risk", "deadline"},
       .cacheable = true,
       .response_schema = "policy"},
      {.method = "GET",
       .pattern = "/v1/robots/{robot}/tasks/{task}/risk-curve",
       .handler = &H::GetRiskCurve,
       .access = kRobotRead,
       .params = {"steps", "deadline"},
       .cacheable = true,
       .response_schema = "risk-curve"},
      // Tokens and backups: every table, and the tokens' hashes.
      {.method = "POST",
       .pattern = "/v1/tokens",
       .handler = &H::CreateToken,
       .access = kAdmin,
       .body = kJsonBody,
       .request_schema = "token-request",
       .response_schema = "token"},
      {.method = "GET",
       .pattern = "/v1/tokens",
       .handler = &H::ListTokens,
       .access = kAdmin,
       .response_schema = "token-list"},
      {.method = "DELETE",
       .pattern = "/v1/tokens/{id}",
       .handler = &H::RevokeToken,
       .access = kAdmin},
      {.method = "GET", .pattern = "/v1/backup", .handler = &H::Backup, .access = kAdmin},
  };
  for (const Route& r : routes_) {
    if (r.access == kUnset) {
      std::fprintf(stderr, "a3pd: route %s %s declares no access\n", r.method.data(),
                   r.pattern.data());
      std::abort();
    }
    segments_.push_back(SplitPath(r.pattern));
  }
}

std::vector<std::string> SplitPath(std::string_view path) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') {
      ++i;
      continue;
    }
    const std::size_t j = std::min(path.find('/', i), path.size());
    out.emplace_back(path.substr(i, j - i));
    i = j;
  }
  return out;
}

RouteTable::Match RouteTable::Find(std::string_view method, std::string_view path) const {
  const std::vector<std::string> segs = SplitPath(path);
  Match m;
  for (std::size_t r = 0; r < routes_.size(); ++r) {
    const std::vector<std::string>& pattern = segments_[r];
    if (pattern.size() != segs.size()) continue;
    bool ok = true;
    for (std::size_t i = 0; i < segs.size() && ok; ++i) {
      ok = pattern[i].front() == '{' || pattern[i] == segs[i];
    }
    if (!ok) continue;
    if (routes_[r].method != method) {
      m.allowed.emplace_back(routes_[r].method);
      continue;
    }
    m.route = &routes_[r];
    m.allowed.clear();
    for (std::size_t i = 0; i < segs.size(); ++i) {
      if (pattern[i].front() != '{') continue;
      m.ids.push_back(segs[i]);
      m.id_names.push_back(pattern[i].substr(1, pattern[i].size() - 2));
    }
    return m;
  }
  return m;
}

}  // namespace a3p::server
