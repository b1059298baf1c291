#include "server/http/routes.h"

namespace a3p::server {

Access AccessOf(const Route& r) {
  if (r.pattern == "/healthz" || r.pattern == "/readyz" || r.pattern == "/v1/openapi.json") {
    return Access::kPublic;  // probes, and the API's description (nothing in it is secret)
  }
  if (r.pattern.rfind("/v1/tokens", 0) == 0) return Access::kAdmin;
  if (r.pattern == "/v1/backup") return Access::kAdmin;  // every table, and the tokens' hashes
  if (r.pattern == "/v1/import") return Access::kImport;
  const bool one_robot = r.pattern.find("{robot}") != std::string_view::npos;
  if (r.method == "GET") return one_robot ? Access::kRobotRead : Access::kFleetRead;
  return one_robot ? Access::kRobotWrite : Access::kAdmin;
}

RouteTable::RouteTable() {
  using H = Handlers;
  const BodyKind json = BodyKind::kJson;
  const char* const task = "/v1/robots/{robot}/tasks/{task}";
  auto under = [&](std::string_view tail) { return std::string(task) + std::string(tail); };
  static const std::string table = under("/table"), decision = under("/decision"),
                           explore = under("/explore"), policy = under("/policy"),
                           risk_curve = under("/risk-curve"), history = under("/history"),
                           outcomes = under("/outcomes"), episodes = under("/episodes");
  routes_ = {
      {"GET", "/healthz", &H::Healthz, {}, {}, false, true, {}, "health"},
      {"GET", "/readyz", &H::Readyz, {}, {}, false, true, {}, "health"},
      {"GET", "/metrics", &H::MetricsText, {}, {}, false, true, {}, {}},
      {"GET", "/v1/openapi.json", &H::OpenApi, {}, {}, false, true, {}, {}},
      {"GET", "/v1/robots", &H::Robots, {"limit", "cursor"}, {}, false, false, {}, "robots"},
      {"GET", "/v1/summary", &H::Summary, {"limit", "cursor"}, {}, false, false, {}, "summary"},
      {"POST",
       "/v1/import",
       &H::Import,
       {"mode"},
       BodyKind::kStream,
       false,
       false,
       "import-row",
       "import-result"},
      {"GET",
       "/v1/robots/{robot}/tasks",
       &H::TaskList,
       {"limit", "cursor"},
       {},
       false,
       false,
       {},
       "task-list"},
      {"PUT", task, &H::PutTask, {}, json, false, false, "task-definition", "task"},
      {"GET", task, &H::GetTask, {}, {}, false, false, {}, "task"},
      {"DELETE", task, &H::DeleteTask, {}, {}, false, false, {}, {}},
      {"POST",
       outcomes,
       &H::PostOutcomes,
       {},
       json,
       false,
       false,
       "outcomes-request",
       "ingest-result"},
      {"POST",
       episodes,
       &H::PostEpisode,
       {},
       json,
       false,
       false,
       "episode-request",
       "ingest-result"},
      {"GET", table, &H::GetTable, {}, {}, true, false, {}, "table"},
      {"GET",
       decision,
       &H::GetDecision,
       {"state", "risk", "deadline", "explore"},
       {},
       true,
       false,
       {},
       "decision"},
      {"GET",
       explore,
       &H::GetExplore,
       {"state", "approaches", "greedy", "risk", "u1", "u2"},
       {},
       false,
       false,
       {},
       "explore"},
      {"GET", policy, &H::GetPolicy, {"risk", "deadline"}, {}, true, false, {}, "policy"},
      {"GET",
       risk_curve,
       &H::GetRiskCurve,
       {"steps", "deadline"},
       {},
       true,
       false,
       {},
       "risk-curve"},
      {"GET",
       history,
       &H::GetHistory,
       {"since", "limit", "cursor"},
       {},
       true,
       false,
       {},
       "history"},
      {"GET",
       "/v1/tasks/{task}/fleet",
       &H::GetFleet,
       {"risk", "limit", "cursor"},
       {},
       false,
       false,
       {},
       "fleet"},
      {"GET", "/v1/events", &H::Events, {"robot", "task"}, {}, false, false, {}, {}},
      {"POST", "/v1/tokens", &H::CreateToken, {}, json, false, false, "token-request", "token"},
      {"GET", "/v1/tokens", &H::ListTokens, {}, {}, false, false, {}, "token-list"},
      {"DELETE", "/v1/tokens/{id}", &H::RevokeToken, {}, {}, false, false, {}, {}},
      {"GET", "/v1/backup", &H::Backup, {}, {}, false, false, {}, {}},
  };
  for (Route& r : routes_) {
    segments_.push_back(SplitPath(r.pattern));
    r.access = AccessOf(r);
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
