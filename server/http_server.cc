#include "server/http_server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <unordered_map>

#include "core/explore.h"
#include "core/policy.h"
#include "server/csv.h"
#include "server/validate.h"

namespace a3p::server {
namespace {

using Clock = std::chrono::steady_clock;

// Per-request facts for the access log and metrics (one request per thread at a time).
thread_local Clock::time_point t_start;
thread_local const char* t_route = "unmatched";

struct Ctx {
  const httplib::Request& req;
  const httplib::ContentReader* reader;  // POST/PUT only
  std::vector<std::string> params;       // path ids, in pattern order
  std::string body;                      // read by the dispatcher unless the route streams
};

struct Reply {
  int status = 200;
  std::string body;
  std::string type = "application/json";
  bool close = false;  // the request's body was not read to its end: close the connection
};

void ReplyProblem(Reply& r, const wire::Problem& p) {
  r.status = p.http;
  r.type = "application/problem+json";
  r.body = wire::EncodeProblem(p);
}

void ReplyStatus(Reply& r, const Status& s) { ReplyProblem(r, wire::ProblemFrom(s)); }

wire::Problem Simple(int http, StatusCode code, const char* title, std::string detail,
                     std::vector<wire::FieldError> errors = {}) {
  wire::Problem p;
  p.http = http;
  p.code = code;
  p.title = title;
  p.detail = std::move(detail);
  p.errors = std::move(errors);
  return p;
}

bool ContentTypeIs(const httplib::Request& req, std::string_view want) {
  std::string ct = req.get_header_value("Content-Type");
  const auto semi = ct.find(';');
  if (semi != std::string::npos) ct.resize(semi);
  while (!ct.empty() && ct.back() == ' ') ct.pop_back();
  for (char& c : ct) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ct == want;
}

// Typed query parameters; every problem is collected with a /query/NAME pointer.
class Query {
 public:
  Query(const httplib::Request& req, std::initializer_list<const char*> known) : req_(req) {
    for (const auto& [k, v] : req.params) {
      bool ok = false;
      for (const char* n : known) ok |= k == n;
      if (!ok) errors_.push_back({"/query/" + k, "is not a parameter of this route"});
      if (req.get_param_value_count(k) > 1)
        errors_.push_back({"/query/" + k, "is given more than once"});
    }
  }
  std::optional<std::string> Id(const char* name, bool required) {
    if (!req_.has_param(name)) {
      if (required) errors_.push_back({std::string("/query/") + name, "is required"});
      return std::nullopt;
    }
    std::string v = req_.get_param_value(name);
    if (!ValidId(v)) {
      errors_.push_back({std::string("/query/") + name, kIdRule});
      return std::nullopt;
    }
    return v;
  }
  std::optional<double> Number(const char* name, bool required, double lo, double hi, bool open_lo,
                               const char* rule) {
    if (!req_.has_param(name)) {
      if (required) errors_.push_back({std::string("/query/") + name, "is required"});
      return std::nullopt;
    }
    const auto v = ParseNumber(req_.get_param_value(name));
    if (!v || *v < lo || *v > hi || (open_lo && *v == lo)) {
      errors_.push_back({std::string("/query/") + name, rule});
      return std::nullopt;
    }
    return v;
  }
  std::optional<bool> Bool(const char* name) {
    if (!req_.has_param(name)) return std::nullopt;
    const std::string v = req_.get_param_value(name);
    if (v == "true" || v == "1") return true;
    if (v == "false" || v == "0") return false;
    errors_.push_back({std::string("/query/") + name, "must be true or false"});
    return std::nullopt;
  }
  // Replies 400 and returns false when any parameter was wrong.
  bool OkOrReply(Reply& r) {
    if (errors_.empty()) return true;
    ReplyProblem(
        r, wire::BadRequest(errors_.size() == 1 ? errors_[0].pointer + " " + errors_[0].message
                                                : "invalid query parameters",
                            errors_));
    return false;
  }

 private:
  const httplib::Request& req_;
  std::vector<wire::FieldError> errors_;
};

}  // namespace

struct HttpServer::Impl {
  using Handler = void (Impl::*)(Ctx&, Reply&);
  struct Route {
    const char* method;
    const char* pattern;  // segments; {name} is a path id
    Handler handler;
    const char* request_schema;   // schemas/<name>.json, or nullptr
    const char* response_schema;  // idem
    bool streams_body = false;
    bool cacheable =
        false;  // a pure query of one task: its answer depends only on the task's version
    std::vector<std::string> segments{};
  };

  Service* service;
  HttpOptions options;
  // Answers of the pure queries (table, decision without exploration, policy, risk curve,
  // history), keyed by the request and valid while the task's version is unchanged: robots ask
  // the same question many times between two updates of a table.
  struct CachedAnswer {
    std::uint64_t version = 0;
    std::string body;
  };
  std::mutex cache_mu;
  std::unordered_map<std::string, CachedAnswer> cache;
  static constexpr std::size_t kCacheEntries = 4096;
  httplib::Server http;
  Metrics metrics;
  std::vector<Route> routes;
  int listen_fd = -1;

  Impl(Service* s, HttpOptions o) : service(s), options(std::move(o)) {
    // The route table: the whole v1 API.
    routes = {
        {"GET", "/healthz", &Impl::Healthz, nullptr, "health"},
        {"GET", "/readyz", &Impl::Readyz, nullptr, "health"},
        {"GET", "/metrics", &Impl::MetricsText, nullptr, nullptr},
        {"GET", "/v1/robots", &Impl::Robots, nullptr, "robots"},
        {"GET", "/v1/summary", &Impl::Summary, nullptr, "summary"},
        {"POST", "/v1/import", &Impl::Import, "import-row", "import-result", true},
        {"GET", "/v1/robots/{robot}/tasks", &Impl::TaskList, nullptr, "task-list"},
        {"PUT", "/v1/robots/{robot}/tasks/{task}", &Impl::PutTask, "task-definition", "task"},
        {"GET", "/v1/robots/{robot}/tasks/{task}", &Impl::GetTask, nullptr, "task"},
        {"DELETE", "/v1/robots/{robot}/tasks/{task}", &Impl::DeleteTask, nullptr, nullptr},
        {"POST", "/v1/robots/{robot}/tasks/{task}/outcomes", &Impl::PostOutcomes,
         "outcomes-request", "ingest-result"},
        {"POST", "/v1/robots/{robot}/tasks/{task}/episodes", &Impl::PostEpisode, "episode-request",
         "ingest-result"},
        {"GET", "/v1/robots/{robot}/tasks/{task}/table", &Impl::GetTable, nullptr, "table"},
        {"GET", "/v1/robots/{robot}/tasks/{task}/decision", &Impl::GetDecision, nullptr,
         "decision"},
        {"GET", "/v1/robots/{robot}/tasks/{task}/explore", &Impl::GetExplore, nullptr, "explore"},
        {"GET", "/v1/robots/{robot}/tasks/{task}/policy", &Impl::GetPolicy, nullptr, "policy"},
        {"GET", "/v1/robots/{robot}/tasks/{task}/risk-curve", &Impl::GetRiskCurve, nullptr,
         "risk-curve"},
        {"GET", "/v1/robots/{robot}/tasks/{task}/history", &Impl::GetHistory, nullptr, "history"},
    };
    for (Route& r : routes) {
      r.segments = Split(r.pattern);
      r.cacheable = r.handler == &Impl::GetTable || r.handler == &Impl::GetDecision ||
                    r.handler == &Impl::GetPolicy || r.handler == &Impl::GetRiskCurve ||
                    r.handler == &Impl::GetHistory;
    }
  }

  static std::vector<std::string> Split(std::string_view path) {
    std::vector<std::string> out;
    std::size_t i = 0;
    while (i < path.size()) {
      if (path[i] == '/') {
        ++i;
        continue;
      }
      const std::size_t j = path.find('/', i);
      out.emplace_back(
          path.substr(i, j == std::string_view::npos ? std::string_view::npos : j - i));
      if (j == std::string_view::npos) break;
      i = j;
    }
    return out;
  }

  // ---------------------------------------------------------------------------------------
  // Dispatch: route match, path ids, body size and content type; then the handler.

  void Dispatch(const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader* reader) {
    Reply reply;
    reply.close = reader != nullptr;  // until the body is read: a refusal leaves it on the wire
    const std::vector<std::string> segs = Split(req.path);
    const Route* found = nullptr;
    bool path_matched = false;
    std::vector<std::string> params;
    for (const Route& r : routes) {
      if (r.segments.size() != segs.size()) continue;
      bool ok = true;
      std::vector<std::string> ps;
      for (std::size_t i = 0; i < segs.size() && ok; ++i) {
        if (r.segments[i].front() == '{') {
          ps.push_back(segs[i]);
        } else {
          ok = r.segments[i] == segs[i];
        }
      }
      if (!ok) continue;
      path_matched = true;
      if (req.method == r.method) {
        found = &r;
        params = std::move(ps);
        break;
      }
    }
    if (found == nullptr) {
      t_route = path_matched ? "method_not_allowed" : "not_found";
      ReplyProblem(reply, path_matched
                              ? Simple(405, StatusCode::kInvalidArgument, "Method Not Allowed",
                                       req.method + " is not allowed on " + req.path)
                              : Simple(404, StatusCode::kNotFound, "Not Found",
                                       "no route " + req.method + " " + req.path));
      return Send(reply, res);
    }
    t_route = found->pattern;
    std::vector<wire::FieldError> bad_ids;
    for (std::size_t i = 0, k = 0; i < found->segments.size(); ++i) {
      if (found->segments[i].front() != '{') continue;
      if (!ValidId(params[k])) {
        bad_ids.push_back(
            {"/path/" + found->segments[i].substr(1, found->segments[i].size() - 2), kIdRule});
      }
      ++k;
    }
    if (!bad_ids.empty()) {
      ReplyProblem(reply, wire::BadRequest(bad_ids[0].pointer + " " + bad_ids[0].message, bad_ids));
      return Send(reply, res);
    }
    Ctx ctx{req, reader, std::move(params), {}};
    if (reader != nullptr && !found->streams_body) {
      if (!ContentTypeIs(req, "application/json")) {
        ReplyProblem(reply, Simple(415, StatusCode::kInvalidArgument, "Unsupported Media Type",
                                   "the body must be application/json",
                                   {{"/headers/content-type", "must be application/json"}}));
        return Send(reply, res);
      }
      if (!ReadBody(req, *reader, &ctx.body)) {
        ReplyProblem(reply, Simple(413, StatusCode::kResourceExhausted, "Payload Too Large",
                                   "the body is larger than " + std::to_string(options.max_body) +
                                       " bytes"));
        return Send(reply, res);
      }
      reply.close = false;
    }
    if (found->cacheable &&
        !(req.has_param("explore") && req.get_param_value("explore") != "false")) {
      return Cached(ctx, *found, reply, res);
    }
    (this->*found->handler)(ctx, reply);
    Send(reply, res);
  }

  void Cached(Ctx& ctx, const Route& route, Reply& reply, httplib::Response& res) {
    const StatusOr<std::uint64_t> version = service->Version(ctx.params[0], ctx.params[1]);
    std::string key;
    if (version.ok()) {
      key = ctx.req.path;
      for (const auto& [k, v] : ctx.req.params) key += "\n" + k + "=" + v;  // params are sorted
      std::lock_guard<std::mutex> l(cache_mu);
      const auto it = cache.find(key);
      if (it != cache.end() && it->second.version == *version) {
        reply.body = it->second.body;
        return Send(reply, res);
      }
    }
    (this->*route.handler)(ctx, reply);
    if (version.ok() && reply.status == 200) {
      std::lock_guard<std::mutex> l(cache_mu);
      if (cache.size() >= kCacheEntries) cache.clear();
      cache[key] = {*version, reply.body};
    }
    Send(reply, res);
  }

  bool ReadBody(const httplib::Request& req, const httplib::ContentReader& reader,
                std::string* body) {
    if (req.has_header("Content-Length")) {
      const auto n = ParseNumber(req.get_header_value("Content-Length"));
      if (n && *n > static_cast<double>(options.max_body)) return false;
    }
    bool too_big = false;
    reader([&](const char* data, std::size_t n) {
      if (body->size() + n > options.max_body) {
        too_big = true;
        return false;
      }
      body->append(data, n);
      return true;
    });
    return !too_big;
  }

  static void Send(Reply& r, httplib::Response& res) {
    // A request whose body is still on the wire cannot be followed by another on this connection.
    if (r.close) res.set_header("Connection", "close");
    res.status = r.status;
    res.set_content(std::move(r.body), r.type.c_str());
  }

  // ---------------------------------------------------------------------------------------
  // Handlers. Each one answers its own errors (ReplyStatus / ReplyProblem).

  void Healthz(Ctx&, Reply& r) { r.body = wire::EncodeHealth(true, "alive"); }

  void Readyz(Ctx&, Reply& r) {
    const bool ready = service->ready();
    r.status = ready ? 200 : 503;
    r.body = wire::EncodeHealth(ready, ready ? "database open, tables loaded" : "loading");
  }

  void MetricsText(Ctx&, Reply& r) {
    Service::Stats s = service->TakeStats();
    for (std::size_t i = 0; i < s.commit_seconds.size(); ++i)
      metrics.Commit(s.commit_seconds[i], s.group_rows[i]);
    const std::vector<TaskSummary> tasks = service->Tasks();
    std::int64_t entries = 0;
    for (const TaskSummary& t : tasks) entries += t.entries;
    r.type = "text/plain; version=0.0.4";
    r.body = metrics.Render({
        {"a3p_outcomes_ingested_total", "Outcomes committed since start.",
         static_cast<double>(s.outcomes_ingested)},
        {"a3p_commits_total", "Group commits since start.", static_cast<double>(s.commits)},
        {"a3p_tasks", "Tasks held in memory.", static_cast<double>(tasks.size())},
        {"a3p_table_entries", "Counted outcome modes over all tables.",
         static_cast<double>(entries)},
    });
  }

  void Robots(Ctx& c, Reply& r) {
    Query q(c.req, {});
    if (!q.OkOrReply(r)) return;
    r.body = wire::EncodeRobots(service->Tasks());
  }

  void Summary(Ctx& c, Reply& r) {
    Query q(c.req, {});
    if (!q.OkOrReply(r)) return;
    r.body = wire::EncodeSummary(service->Tasks());
  }

  void TaskList(Ctx& c, Reply& r) {
    const std::vector<TaskSummary> tasks = service->Tasks(c.params[0]);
    if (tasks.empty()) {
      return ReplyStatus(r, NotFoundError("no robot '" + c.params[0] + "'"));
    }
    r.body = wire::EncodeTaskList(c.params[0], tasks);
  }

  void PutTask(Ctx& c, Reply& r) {
    TaskDefinition def;
    std::string canonical;
    if (auto p = wire::ParseDefinition(c.body, options.limits, &def, &canonical))
      return ReplyProblem(r, *p);
    if (Status s = service->PutDefinition(c.params[0], c.params[1], std::move(def), canonical);
        !s.ok()) {
      return ReplyStatus(r, s);
    }
    GetTask(c, r);
  }

  void GetTask(Ctx& c, Reply& r) {
    Status s = service->WithTask(c.params[0], c.params[1],
                                 [&](const TaskState& t) { r.body = wire::EncodeTaskInfo(t); });
    if (!s.ok()) ReplyStatus(r, s);
  }

  void DeleteTask(Ctx& c, Reply& r) {
    if (Status s = service->DeleteTask(c.params[0], c.params[1]); !s.ok()) return ReplyStatus(r, s);
    r.status = 204;
    r.type = "application/json";
  }

  void PostOutcomes(Ctx& c, Reply& r) {
    std::vector<StepIn> steps;
    if (auto p = wire::ParseOutcomes(c.body, options.limits, &steps)) return ReplyProblem(r, *p);
    Ingest(c, std::move(steps), r);
  }

  void PostEpisode(Ctx& c, Reply& r) {
    std::vector<StepIn> steps;
    if (auto p = wire::ParseEpisode(c.body, options.limits, &steps)) return ReplyProblem(r, *p);
    Ingest(c, std::move(steps), r);
  }

  void Ingest(Ctx& c, std::vector<StepIn> steps, Reply& r) {
    StatusOr<IngestResult> res = service->Ingest(c.params[0], c.params[1], std::move(steps));
    if (!res.ok()) return ReplyStatus(r, res.status());
    r.body = wire::EncodeIngest(*res);
  }

  void GetTable(Ctx& c, Reply& r) {
    Query q(c.req, {});
    if (!q.OkOrReply(r)) return;
    Status s = service->WithTask(c.params[0], c.params[1],
                                 [&](const TaskState& t) { r.body = wire::EncodeTable(t); });
    if (!s.ok()) ReplyStatus(r, s);
  }

  void GetHistory(Ctx& c, Reply& r) {
    Query q(c.req, {});
    if (!q.OkOrReply(r)) return;
    Status s = service->WithTask(c.params[0], c.params[1],
                                 [&](const TaskState& t) { r.body = wire::EncodeHistory(t); });
    if (!s.ok()) ReplyStatus(r, s);
  }

  // The task's model, taken under its lock; the policy maths then runs without it.
  StatusOr<core::TaskModel> Model(const Ctx& c, std::optional<TaskDefinition>* def = nullptr) {
    StatusOr<core::TaskModel> model = FailedPreconditionError("no outcomes yet");
    Status s = service->WithTask(c.params[0], c.params[1], [&](const TaskState& t) {
      std::optional<std::string> start;
      if (t.definition && t.definition->start && !t.table->states().empty()) {
        for (const auto& [name, a] : t.table->states()) {
          if (name == *t.definition->start) start = name;
        }
      }
      model = core::ModelFromTable(*t.table, start);
      if (def != nullptr) *def = t.definition;
    });
    if (!s.ok()) return s;
    if (!model.ok()) {
      return FailedPreconditionError("task " + c.params[0] + "/" + c.params[1] + ": " +
                                     model.status().message());
    }
    return model;
  }

  void GetDecision(Ctx& c, Reply& r) {
    Query q(c.req, {"state", "risk", "deadline", "explore"});
    const auto state = q.Id("state", true);
    const auto risk = q.Number("risk", true, 0.0, 1.0, false, "must be a number in [0, 1]");
    const auto deadline = q.Number("deadline", false, 0.0, kMaxDuration * 1e3, true,
                                   "must be a number of seconds > 0");
    const auto explore = q.Bool("explore");
    if (!q.OkOrReply(r)) return;
    std::optional<TaskDefinition> def;
    StatusOr<core::TaskModel> model = Model(c, &def);
    if (!model.ok()) return ReplyStatus(r, model.status());
    const int s = model->Index(*state);
    if (s < 0 || model->states[static_cast<std::size_t>(s)].approaches.empty()) {
      return ReplyStatus(r, NotFoundError("no outcomes reported for state '" + *state + "'"));
    }
    wire::DecisionAnswer d;
    d.state = *state;
    d.risk = *risk;
    d.deadline = deadline;
    d.result = core::Decide(*model, s, *risk, deadline);
    d.chosen = d.result.approach;
    const auto& approaches = model->states[static_cast<std::size_t>(s)].approaches;
    if (explore.value_or(false)) {
      std::vector<std::string> names;
      for (const auto& a : approaches) names.push_back(a.name);
      if (def) {
        for (const StateDefinition& sd : def->states) {
          if (sd.state != *state) continue;
          for (const std::string& a : sd.approaches) {
            if (std::find(names.begin(), names.end(), a) == names.end()) names.push_back(a);
          }
        }
      }
      const auto [u1, u2] = service->Uniforms();
      core::ExploreChoice choice;
      (void)service->WithTask(c.params[0], c.params[1], [&](const TaskState& t) {
        choice = core::Explore(*t.table, *state, names,
                               approaches[static_cast<std::size_t>(d.chosen)].name, u1, u2);
      });
      d.explored = choice.explored;
      for (std::size_t a = 0; a < approaches.size(); ++a) {
        if (approaches[a].name == choice.approach) d.chosen = static_cast<int>(a);
      }
      if (choice.explored &&
          approaches[static_cast<std::size_t>(d.chosen)].name != choice.approach) {
        d.untried = choice.approach;
      }
    }
    for (const core::Component& m : approaches[static_cast<std::size_t>(d.chosen)].duration) {
      if (m.outlier) d.outliers.push_back({m.mean, m.sd, 0, m.weight, true, false});
    }
    r.body = wire::EncodeDecision(*model, d);
  }

  // The behaviour decision of a learning robot: the greedy approach (least Q, the paper's
  // Q-learning, or the policy's at risk r) and the exploration rule applied to it. `approaches`
  // fixes the candidates and their order (untried ones have Q = 0 and urgency 1); `u1`, `u2` are
  // the rule's two uniforms, for a client that wants its runs reproducible. An unknown task is an
  // empty table: a robot's first episode needs this answer too.
  void GetExplore(Ctx& c, Reply& r) {
    Query q(c.req, {"state", "approaches", "greedy", "risk", "u1", "u2"});
    const auto state = q.Id("state", true);
    const auto risk = q.Number("risk", false, 0.0, 1.0, false, "must be a number in [0, 1]");
    const auto u1 = q.Number("u1", false, 0.0, 1.0, false, "must be a number in [0, 1)");
    const auto u2 = q.Number("u2", false, 0.0, 1.0, false, "must be a number in [0, 1)");
    std::vector<wire::FieldError> errors;
    const std::string greedy = c.req.has_param("greedy") ? c.req.get_param_value("greedy") : "q";
    if (greedy != "q" && greedy != "risk") errors.push_back({"/query/greedy", "must be q or risk"});
    if (greedy == "risk" && !risk)
      errors.push_back({"/query/risk", "is required with greedy=risk"});
    if ((u1 && *u1 >= 1.0) || (u2 && *u2 >= 1.0) || (u1.has_value() != u2.has_value())) {
      errors.push_back({"/query/u1", "u1 and u2 go together, each in [0, 1)"});
    }
    std::vector<std::string> names;
    if (c.req.has_param("approaches")) {
      const std::string list = c.req.get_param_value("approaches");
      std::size_t at = 0;
      while (at <= list.size()) {
        const std::size_t comma = std::min(list.find(',', at), list.size());
        const std::string a = list.substr(at, comma - at);
        if (!ValidId(a) || std::find(names.begin(), names.end(), a) != names.end()) {
          errors.push_back({"/query/approaches", "must be distinct ids separated by commas"});
          break;
        }
        names.push_back(a);
        at = comma + 1;
      }
      if (names.size() > 256) errors.push_back({"/query/approaches", "at most 256 approaches"});
    }
    if (!q.OkOrReply(r)) return;
    if (!errors.empty()) {
      return ReplyProblem(r, wire::BadRequest(errors[0].pointer + " " + errors[0].message, errors));
    }
    std::optional<std::string> risk_choice;
    if (greedy == "risk") {
      StatusOr<core::TaskModel> model = Model(c);
      const int s = model.ok() ? model->Index(*state) : -1;
      if (s >= 0 && !model->states[static_cast<std::size_t>(s)].approaches.empty()) {
        const core::DecisionResult d = core::Decide(*model, s, *risk);
        risk_choice = model->states[static_cast<std::size_t>(s)]
                          .approaches[static_cast<std::size_t>(d.approach)]
                          .name;
      }
    }
    const auto uniforms = u1 ? std::make_pair(*u1, *u2) : service->Uniforms();
    wire::ExploreAnswer answer;
    answer.state = *state;
    answer.greedy_rule = greedy;
    auto decide = [&](const core::Table& table, const std::optional<TaskDefinition>& def) {
      if (names.empty()) {
        const auto it = table.states().find(*state);
        if (it != table.states().end()) {
          for (const auto& [a, p] : it->second) names.push_back(a);
        }
        if (def) {
          for (const StateDefinition& sd : def->states) {
            if (sd.state != *state) continue;
            for (const std::string& a : sd.approaches) {
              if (std::find(names.begin(), names.end(), a) == names.end()) names.push_back(a);
            }
          }
        }
      }
      if (names.empty()) return;
      std::string greedy_name = names.front();
      if (risk_choice && std::find(names.begin(), names.end(), *risk_choice) != names.end()) {
        greedy_name = *risk_choice;
      } else if (greedy == "q") {
        double best = 0.0;
        bool first = true;
        for (const std::string& a : names) {
          const core::PairEntry* p = table.Find(*state, a);
          const double qv = p == nullptr ? 0.0 : p->q();  // untried: 0, optimistic
          if (first || qv < best) {
            best = qv;
            greedy_name = a;
            first = false;
          }
        }
      }
      const core::ExploreChoice choice =
          core::Explore(table, *state, names, greedy_name, uniforms.first, uniforms.second);
      answer.greedy = greedy_name;
      answer.approach = choice.approach;
      answer.explored = choice.explored;
      for (const std::string& a : names) {
        answer.urgency.emplace_back(a, core::ExplorationUrgency(table, *state, a));
      }
    };
    const Status s = service->WithTask(c.params[0], c.params[1],
                                       [&](const TaskState& t) { decide(*t.table, t.definition); });
    if (!s.ok()) {
      static const core::Table kEmpty(core::Profile::kRobust);
      decide(kEmpty, std::nullopt);
    }
    if (names.empty()) {
      return ReplyStatus(r, NotFoundError("no approaches known for state '" + *state +
                                          "': name them with ?approaches="));
    }
    r.body = wire::EncodeExplore(answer);
  }

  void GetPolicy(Ctx& c, Reply& r) {
    Query q(c.req, {"risk", "deadline"});
    const auto risk = q.Number("risk", true, 0.0, 1.0, false, "must be a number in [0, 1]");
    const auto deadline = q.Number("deadline", false, 0.0, kMaxDuration * 1e3, true,
                                   "must be a number of seconds > 0");
    if (!q.OkOrReply(r)) return;
    StatusOr<core::TaskModel> model = Model(c);
    if (!model.ok()) return ReplyStatus(r, model.status());
    const core::PolicyResult p = core::BestPolicy(*model, model->start, *risk, deadline);
    r.body = wire::EncodePolicy(*model, *risk, p);
  }

  void GetRiskCurve(Ctx& c, Reply& r) {
    Query q(c.req, {"steps", "deadline"});
    const auto steps = q.Number("steps", false, 2, 1001, false, "must be an integer in [2, 1001]");
    const auto deadline = q.Number("deadline", false, 0.0, kMaxDuration * 1e3, true,
                                   "must be a number of seconds > 0");
    if (steps && *steps != static_cast<double>(static_cast<int>(*steps))) {
      ReplyProblem(r, wire::BadRequest("/query/steps must be an integer in [2, 1001]",
                                       {{"/query/steps", "must be an integer in [2, 1001]"}}));
      return;
    }
    if (!q.OkOrReply(r)) return;
    StatusOr<core::TaskModel> model = Model(c);
    if (!model.ok()) return ReplyStatus(r, model.status());
    const core::RiskCurve curve =
        core::ComputeRiskCurve(*model, static_cast<int>(steps.value_or(21)), deadline);
    r.body = wire::EncodeRiskCurve(*model, curve);
  }

  // POST /v1/import: the body is streamed line by line, never held whole.
  void Import(Ctx& c, Reply& r) {
    Query q(c.req, {"mode"});
    std::string mode = c.req.has_param("mode") ? c.req.get_param_value("mode") : "strict";
    r.close = true;  // until the body has been read to its end
    if (mode != "strict" && mode != "skip") {
      ReplyProblem(r, wire::BadRequest("/query/mode must be strict or skip",
                                       {{"/query/mode", "must be strict or skip"}}));
      return;
    }
    if (!q.OkOrReply(r)) return;
    const bool csv = ContentTypeIs(c.req, "text/csv");
    if (!csv && !ContentTypeIs(c.req, "application/x-ndjson")) {
      ReplyProblem(r,
                   Simple(415, StatusCode::kInvalidArgument, "Unsupported Media Type",
                          "an import is text/csv or application/x-ndjson",
                          {{"/headers/content-type", "must be text/csv or application/x-ndjson"}}));
      return;
    }
    if (c.reader == nullptr) {
      ReplyProblem(r, wire::BadRequest("an import needs a body"));
      return;
    }
    constexpr std::size_t kMaxLine = 1 << 16;
    constexpr std::size_t kListed = 1000;
    wire::ImportAnswer answer;
    answer.mode = mode;
    std::unique_ptr<ImportSession> session = service->BeginImport();
    std::optional<CsvLayout> layout;
    std::optional<wire::Problem> fatal;
    Status store_error;
    std::string partial;
    std::int64_t line_no = 0;
    auto reject = [&](std::string field, std::string reason) {
      ++answer.rejected_count;
      if (answer.rejected.size() < kListed)
        answer.rejected.push_back({line_no, std::move(field), std::move(reason)});
    };
    auto line = [&](std::string_view l) {
      ++line_no;
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      if (l.empty()) return;
      if (csv && !layout) {
        CsvLayout parsed;
        if (auto why = CsvLayout::Parse(l, &parsed)) {
          fatal = wire::BadRequest("line 1: " + *why, {{"/line/1", *why}});
          return;
        }
        layout = parsed;
        return;
      }
      ++answer.rows;
      ImportRow row;
      if (csv) {
        std::string field, reason;
        if (!layout->Row(l, &row, &field, &reason))
          return reject(std::move(field), std::move(reason));
      } else if (auto e = wire::ParseImportLine(l, options.limits, &row)) {
        return reject(e->pointer, e->message);
      }
      if (mode == "strict" && answer.rejected_count > 0) return;  // nothing will be stored
      if (Status s = session->Add(std::move(row)); !s.ok()) store_error = s;
    };
    (*c.reader)([&](const char* data, std::size_t n) {
      std::string_view chunk(data, n);
      while (!chunk.empty() && !fatal && store_error.ok()) {
        const auto nl = chunk.find('\n');
        if (nl == std::string_view::npos) {
          partial.append(chunk);
          if (partial.size() > kMaxLine) {
            ++line_no;
            fatal = wire::BadRequest("line " + std::to_string(line_no) + " is longer than 64 KiB");
          }
          break;
        }
        if (partial.empty()) {
          line(chunk.substr(0, nl));
        } else {
          partial.append(chunk.substr(0, nl));
          line(partial);
          partial.clear();
        }
        chunk.remove_prefix(nl + 1);
      }
      return !fatal && store_error.ok();
    });
    const bool read_to_end = !fatal && store_error.ok();
    if (read_to_end && !partial.empty()) line(partial);
    r.close = !read_to_end;
    if (!fatal && csv && !layout)
      fatal = wire::BadRequest("the file is empty: it needs a header line");
    if (fatal) {
      session->Abort();
      return ReplyProblem(r, *fatal);
    }
    if (!store_error.ok()) {
      session->Abort();
      return ReplyStatus(r, store_error);
    }
    if (mode == "strict" && answer.rejected_count > 0) {
      session->Abort();
      std::vector<wire::FieldError> errors;
      for (const auto& x : answer.rejected) {
        if (errors.size() >= 100) break;
        errors.push_back(
            {"/line/" + std::to_string(x.line) +
                 (x.field.empty() ? "" : (x.field[0] == '/' ? x.field : "/" + x.field)),
             x.reason});
      }
      wire::Problem p =
          wire::BadRequest(std::to_string(answer.rejected_count) +
                               " rows are invalid; nothing was imported (mode=strict)",
                           std::move(errors));
      return ReplyProblem(r, p);
    }
    StatusOr<ImportResult> done = session->Finish();
    if (!done.ok()) return ReplyStatus(r, done.status());
    answer.accepted = done->accepted;
    answer.duplicates = done->duplicates;
    answer.tasks = done->tasks;
    r.body = wire::EncodeImport(answer);
  }
};

HttpServer::HttpServer(Service* service, HttpOptions options)
    : impl_(std::make_unique<Impl>(service, std::move(options))) {
  Impl& m = *impl_;
  httplib::Server& s = m.http;
  const int threads = std::max(1, m.options.threads);
  s.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<std::size_t>(threads));
  };
  s.set_tcp_nodelay(true);
  s.set_keep_alive_max_count(std::numeric_limits<std::size_t>::max() / 2);
  s.set_keep_alive_timeout(m.options.keep_alive_seconds);
  s.set_read_timeout(30, 0);
  s.set_write_timeout(30, 0);
  // The body limit is enforced per route by the dispatcher (imports are streamed, unbounded).
  s.set_payload_max_length(std::numeric_limits<std::size_t>::max() / 2);
  s.set_socket_options([&m](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    m.listen_fd = sock;
  });
  s.set_pre_routing_handler([](const httplib::Request&, httplib::Response&) {
    t_start = Clock::now();
    t_route = "unmatched";
    return httplib::Server::HandlerResponse::Unhandled;
  });
  s.set_logger([&m](const httplib::Request& req, const httplib::Response& res) {
    const double secs = std::chrono::duration<double>(Clock::now() - t_start).count();
    m.metrics.Request(t_route, req.method, res.status, secs);
    if (!m.options.log_requests) return;
    char line[768];
    const int n =
        std::snprintf(line, sizeof line,
                      "{\"ts\":\"%s\",\"method\":\"%s\",\"route\":\"%s\",\"status\":%d,"
                      "\"ms\":%.3f,\"bytes_in\":%zu,\"bytes_out\":%zu,\"remote\":\"%s\"}\n",
                      wire::Rfc3339(NowMs()).c_str(), req.method.c_str(), t_route, res.status,
                      secs * 1e3, req.body.size(), res.body.size(), req.remote_addr.c_str());
    if (n > 0)
      std::fwrite(line, 1, static_cast<std::size_t>(std::min<int>(n, sizeof line - 1)), stderr);
  });
  auto plain = [&m](const httplib::Request& req, httplib::Response& res) {
    m.Dispatch(req, res, nullptr);
  };
  auto with_body = [&m](const httplib::Request& req, httplib::Response& res,
                        const httplib::ContentReader& reader) { m.Dispatch(req, res, &reader); };
  s.Get(".*", plain);
  s.Delete(".*", plain);
  s.Post(".*", with_body);
  s.Put(".*", with_body);
  s.Patch(".*", with_body);
  s.Options(".*", plain);
}

HttpServer::~HttpServer() = default;

StatusOr<int> HttpServer::Bind() {
  Impl& m = *impl_;
  int port = m.options.port;
  if (port == 0) {
    port = m.http.bind_to_any_port(m.options.host);
    if (port <= 0) return UnavailableError("cannot bind " + m.options.host);
  } else if (!m.http.bind_to_port(m.options.host, port)) {
    return UnavailableError("cannot bind " + m.options.host + ":" + std::to_string(port));
  }
  // cpp-httplib listens with a backlog of 5 (fixed in Debian's build); Linux takes a second
  // listen() on the same socket as a new backlog.
  if (m.listen_fd >= 0) ::listen(m.listen_fd, 1024);
  return port;
}

Status HttpServer::Run() {
  if (!impl_->http.listen_after_bind())
    return UnavailableError("the listener stopped with an error");
  return OkStatus();
}

void HttpServer::Stop() { impl_->http.stop(); }

std::vector<HttpServer::RouteInfo> HttpServer::Routes() const {
  std::vector<RouteInfo> out;
  for (const Impl::Route& r : impl_->routes) {
    out.push_back({r.method, r.pattern, r.request_schema ? r.request_schema : "",
                   r.response_schema ? r.response_schema : ""});
  }
  return out;
}

}  // namespace a3p::server
