// What dashboards read: a task's history, one task over the fleet, and the live change stream
// (docs/api.md, "Dashboards").
#include <chrono>
#include <future>
#include <tuple>

#include "server/http/handlers.h"
#include "server/service/validate.h"
#include "server/wire/query_params.h"
#include "server/wire/wire.h"

namespace a3p::server {

std::string Handlers::RunId() {
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  return std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(now).count());
}

void Handlers::GetHistory(Request& q, Reply& r) {
  QueryParams p(*q.query);
  wire::HistoryPage page;
  page.limit = static_cast<std::size_t>(p.Int("limit", 1, 10000).value_or(1000));
  if (const std::string* since = p.Raw("since")) {
    page.since_ms = TimestampMs(*since);
    if (!page.since_ms) p.Error("since", kTimestampRule);
  }
  if (const std::string* c = p.Raw("cursor")) {
    const std::optional<double> v = ParseNumber(*c);
    if (!v || *v < 0 || *v > kMaxExactInteger ||
        *v != static_cast<double>(static_cast<std::int64_t>(*v))) {
      p.Error("cursor", "is not a cursor this history gave (next_cursor)");
    } else {
      page.after = static_cast<std::int64_t>(*v);
    }
  }
  if (auto problem = p.Problems()) return r.Problem(*problem);
  const Status s = service_->WithTask(
      q.ids[0], q.ids[1], [&](const TaskState& t) { r.body = wire::EncodeHistory(t, page); });
  if (!s.ok()) r.Error(s);
}

std::optional<Handlers::FleetPolicy> Handlers::FleetPolicyOf(const std::string& robot,
                                                             const std::string& task, double risk,
                                                             const std::function<bool()>& cancelled,
                                                             bool search) {
  const auto key = std::make_tuple(robot, task, risk);
  const StatusOr<std::uint64_t> version = service_->Version(robot, task);
  if (!version.ok()) return std::nullopt;
  {
    std::lock_guard<std::mutex> l(fleet_mu_);
    const auto it = fleet_cache_.find(key);
    if (it != fleet_cache_.end() && it->second.version == *version) return it->second;
  }
  if (!search) return std::nullopt;
  StatusOr<core::TaskModel> m = service_->Model(robot, task);
  if (!m.ok()) return std::nullopt;
  core::PolicyOptions o;
  o.propagation.cancelled = cancelled;
  core::PolicyResult best = core::BestPolicy(*m, m->start, risk, std::nullopt, -1, o);
  if (cancelled && cancelled()) return std::nullopt;
  FleetPolicy found{*version, std::move(*m), std::move(best)};
  std::lock_guard<std::mutex> l(fleet_mu_);
  if (fleet_cache_.size() >= 4096) fleet_cache_.clear();
  fleet_cache_[key] = found;
  return found;
}

void Handlers::WarmFleet(const std::string& robot, const std::string& task, double risk,
                         const std::function<bool()>& cancelled) {
  (void)FleetPolicyOf(robot, task, risk, cancelled, true);
}

void Handlers::GetFleet(Request& q, Reply& r) {
  QueryParams p(*q.query);
  const auto risk = p.Number("risk", false, 0.0, 1.0, false, "must be a number in [0, 1]");
  const std::size_t limit = static_cast<std::size_t>(p.Int("limit", 1, 1000).value_or(100));
  const std::string* cursor = p.Raw("cursor");
  if (cursor != nullptr && !ValidId(*cursor))
    p.Error("cursor", "is not a cursor this listing gave (next_cursor)");
  if (auto problem = p.Problems()) return r.Problem(*problem);
  const std::string& task = q.ids[0];
  // A node of a cluster: the task's unheld rows taken first (they are in this node's part
  // then), and the other nodes asked for theirs of the same page while this node searches its
  // own policies.
  const std::int64_t unloaded = AdoptFor(q, std::nullopt, task);
  std::vector<std::string> theirs;
  std::future<std::optional<wire::ClusterReport>> asked = std::async(std::launch::async, [&] {
    return AskOthers(q, q.path, *q.query, [&](const std::string& body) {
      if (!wire::IsFleetPart(body)) return false;
      theirs.push_back(body);
      return true;
    });
  });
  std::vector<wire::FleetRow> rows;
  std::optional<std::string> next;
  // The policies share the request's budget: past it, the rows still come, without policies,
  // and the answer says it is incomplete (a dashboard shows the rest rather than nothing).
  bool complete = true;
  for (TaskSummary& s : service_->Tasks()) {  // in (robot, task) order
    if (s.task != task || (cursor != nullptr && s.robot <= *cursor)) continue;
    if (rows.size() == limit) {
      next = rows.back().summary.robot;
      break;
    }
    wire::FleetRow row{std::move(s), std::nullopt, std::nullopt};
    // Past the budget, only what is cached.
    if (std::optional<FleetPolicy> f =
            FleetPolicyOf(row.summary.robot, task, risk.value_or(1.0), q.cancelled, complete)) {
      row.model = std::move(f->model);
      row.policy = std::move(f->policy);
    } else if (q.Cancelled()) {
      complete = false;
    }
    rows.push_back(std::move(row));
  }
  r.body = wire::EncodeFleet(task, risk.value_or(1.0), complete, rows, next);
  std::size_t listed = rows.size();
  std::optional<wire::ClusterReport> cluster = asked.get();
  if (cluster) {
    cluster->unloaded = unloaded;
    const wire::MergedFleet merged =
        wire::MergeFleet(r.body, theirs, limit, cluster->missing.empty());
    r.body = merged.body;
    complete = merged.complete;
    listed = merged.rows;
    wire::AddCluster(&r.body, *cluster);
  }
  // Another node's part of a fleet-wide read may be empty, and a cluster's listing that may
  // lack rows proves nothing.
  if (listed == 0 && cursor == nullptr && !q.forwarded) {
    if (Unsure(cluster)) {
      return r.Error(UnavailableError("no robot has task '" + task +
                                      "' on the nodes that answered, and some did not (or hold "
                                      "tasks not yet loaded); ask again"));
    }
    return r.Error(NotFoundError("no robot has task '" + task + "'"));
  }
  r.no_store = !complete;
}

void Handlers::Events(Request& q, Reply& r) {
  QueryParams p(*q.query);
  const std::optional<std::string> robot = p.Id("robot", false);
  const std::optional<std::string> task = p.Id("task", false);
  if (auto problem = p.Problems()) return r.Problem(*problem);
  if (streams_.fetch_add(1) >= limits_.max_event_streams) {
    streams_.fetch_sub(1);
    r.headers.emplace_back("Retry-After", "5");
    return r.Problem(MakeProblem(http_errors::kUnavailable,
                                 "the daemon has " + std::to_string(limits_.max_event_streams) +
                                     " event streams open already (a3pd --max-event-streams)"));
  }
  // Resumes after the last change the client saw, when it was this run's and is still kept;
  // otherwise starts now and says "reset" (the client reloads what it shows).
  const ChangeFeed& feed = service_->changes();
  std::uint64_t after = feed.last();
  bool reset = q.last_event_id.has_value();
  if (q.last_event_id && q.last_event_id->rfind(run_ + ".", 0) == 0) {
    const std::optional<double> seq = ParseNumber(q.last_event_id->substr(run_.size() + 1));
    if (seq && *seq >= 0 && *seq <= static_cast<double>(after)) {
      after = static_cast<std::uint64_t>(*seq);
      reset = false;
    }
  }
  r.type = "text/event-stream";
  r.no_store = true;
  r.headers.emplace_back("X-Accel-Buffering", "no");  // nginx: pass frames through at once
  r.stream = [this, &feed, after, reset, robot, task](
                 const std::function<bool(std::string_view)>& write,
                 const std::function<bool()>& stop) mutable {
    struct Release {
      std::atomic<int>& n;
      ~Release() { n.fetch_sub(1); }
    } release{streams_};
    // retry: how long a browser's EventSource waits before reconnecting.
    std::string first = "retry: 2000\n\n";
    if (reset) first += "event: reset\ndata: {}\n\n";
    if (!write(first)) return;
    auto last_write = std::chrono::steady_clock::now();
    while (!stop()) {
      ChangeFeed::Batch b = feed.Since(after, std::chrono::milliseconds(250));
      std::string out;
      if (b.lost) out += "event: reset\ndata: {}\n\n";
      for (const Change& c : b.changes) {
        after = c.seq;
        const bool gap = c.kind == Change::Kind::kGap;  // about every task: never filtered
        if (!gap && ((robot && c.robot != *robot) || (task && c.task != *task))) continue;
        out += wire::EncodeChange(c, run_);
      }
      const auto now = std::chrono::steady_clock::now();
      if (out.empty() && now - last_write > std::chrono::seconds(15)) out = ": keep-alive\n\n";
      if (out.empty()) continue;
      if (!write(out)) return;
      last_write = now;
    }
  };
}

}  // namespace a3p::server
