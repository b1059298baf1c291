// The answers dashboards draw: history, the fleet view and the live change stream.
#include <cstdio>
#include <cstdlib>

#include "server/wire/wire.h"
#include "server/wire/wire_parts.h"

namespace a3p::server::wire {
namespace {

using parts::ojson;

// A float as the shortest decimal that reads back as the same float, as a double: 12.3, not
// 12.300000190734863.
double Widen(float f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(f));
  for (int digits = 6; digits < 9; ++digits) {
    char shorter[32];
    std::snprintf(shorter, sizeof shorter, "%.*g", digits, static_cast<double>(f));
    if (std::strtof(shorter, nullptr) == f) return std::strtod(shorter, nullptr);
  }
  return std::strtod(buf, nullptr);
}

ojson PointJson(const History& h, const HistoryPoint& p) {
  ojson pairs = ojson::array();
  for (const PairSample& s : p.pairs) {
    ojson modes = ojson::array();
    for (const ModeSample& m : s.modes) {
      modes.push_back({{"mean", Widen(m.mean)},
                       {"sd", Widen(m.sd)},
                       {"probability", Widen(m.probability)},
                       {"outlier", m.outlier}});
    }
    const auto& [state, approach] = h.pairs()[s.pair];
    pairs.push_back({{"state", state},
                     {"approach", approach},
                     {"n", s.n},
                     {"q", Widen(s.q)},
                     {"modes", std::move(modes)}});
  }
  ojson policies = ojson::array();
  for (const PolicySample& ps : p.policies) {
    ojson choices = ojson::object();
    for (const std::uint32_t c : ps.choices) choices[h.pairs()[c].first] = h.pairs()[c].second;
    policies.push_back({{"risk", Widen(ps.risk)},
                        {"expected_time", Widen(ps.expected_time)},
                        {"cvar", Widen(ps.cvar)},
                        {"policy", std::move(choices)}});
  }
  return {{"at", Rfc3339(p.at_ms)},
          {"received_at", Rfc3339(p.received_ms)},
          {"log_id", p.log_id},
          {"outcomes", p.outcomes},
          {"entries", p.entries},
          {"pairs", std::move(pairs)},
          {"policies", std::move(policies)}};
}

ojson HistoryEventJson(const HistoryEvent& e) {
  ojson j = {{"at", Rfc3339(e.at_ms)}, {"log_id", e.log_id}};
  if (e.definition) {
    j["kind"] = "definition";
    j["entries"] = e.event.entries;
  } else {
    j.update(parts::EventJson(e.event));
  }
  return j;
}

}  // namespace

std::string EncodeHistory(const TaskState& t, const HistoryPage& page) {
  const History& h = t.history;
  ojson j = parts::TaskHeader(t);
  j["stride"] = h.stride();
  j["policies_pending"] = h.PendingCount();
  const auto wanted = [&](std::int64_t at_ms, std::int64_t log_id) {
    return log_id > page.after && (!page.since_ms || at_ms >= *page.since_ms);
  };
  ojson points = ojson::array();
  std::optional<std::int64_t> last;  // the log id of the last point given, when some are left
  for (const HistoryPoint& p : h.points()) {
    if (!wanted(p.at_ms, p.log_id)) continue;
    if (points.size() == page.limit) {
      last = points.back()["log_id"].get<std::int64_t>();
      break;
    }
    points.push_back(PointJson(h, p));
  }
  j["points"] = std::move(points);
  ojson events = ojson::array();
  for (const HistoryEvent& e : h.events()) {
    if (wanted(e.at_ms, e.log_id) && (!last || e.log_id <= *last))
      events.push_back(HistoryEventJson(e));
  }
  j["events"] = std::move(events);
  ojson recent = ojson::array();
  const std::vector<std::vector<float>> durations = h.recent();
  for (std::size_t p = 0; p < durations.size(); ++p) {
    ojson values = ojson::array();
    for (const float d : durations[p]) values.push_back(Widen(d));
    recent.push_back({{"state", h.pairs()[p].first},
                      {"approach", h.pairs()[p].second},
                      {"durations", std::move(values)}});
  }
  j["recent"] = std::move(recent);
  if (last) j["next_cursor"] = std::to_string(*last);
  return j.dump();
}

std::string EncodeFleet(const std::string& task, double risk, bool complete,
                        const std::vector<FleetRow>& rows, const std::optional<std::string>& next) {
  ojson list = ojson::array();
  for (const FleetRow& r : rows) {
    const TaskSummary& s = r.summary;
    ojson row = {
        {"robot", s.robot},   {"outcomes", s.outcomes},        {"entries", s.entries},
        {"states", s.states}, {"last_at", Rfc3339(s.last_ms)}, {"drift_events", s.drift_events}};
    if (r.model && r.policy) {
      const core::TaskModel& m = *r.model;
      const core::StateModel& start = m.states[static_cast<std::size_t>(m.start)];
      const int a = r.policy->policy[static_cast<std::size_t>(m.start)];
      row["start"] = start.name;
      row["approach"] = start.approaches[static_cast<std::size_t>(a)].name;
      row["policy"] = parts::PolicyMap(m, r.policy->policy);
      row["figures"] = parts::ResultJson(*r.policy);
      row["method"] = r.policy->method;
    }
    list.push_back(std::move(row));
  }
  ojson j = {{"task", task}, {"risk", risk}, {"complete", complete}, {"robots", std::move(list)}};
  if (next) j["next_cursor"] = *next;
  return j.dump();
}

std::string EncodeChange(const Change& c, std::string_view run) {
  static constexpr const char* kNames[] = {"outcomes", "table-event", "definition",
                                           "deleted",  "history",     "reset"};
  if (c.kind == Change::Kind::kGap) return "event: reset\ndata: {}\n\n";
  ojson j = {{"robot", c.robot}, {"task", c.task}, {"at", Rfc3339(c.at_ms)}};
  if (c.kind != Change::Kind::kDeleted) {
    j["outcomes"] = c.outcomes;
    j["entries"] = c.entries;
  }
  if (c.event) j["event"] = parts::EventJson(*c.event);
  return "id: " + std::string(run) + "." + std::to_string(c.seq) +
         "\nevent: " + kNames[static_cast<int>(c.kind)] + "\ndata: " + j.dump() + "\n\n";
}

}  // namespace a3p::server::wire
