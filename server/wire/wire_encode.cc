#include <cmath>
#include <ctime>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "server/wire/wire.h"
#include "server/wire/wire_parts.h"

namespace a3p::server::wire {
namespace parts {

using nlohmann::json;

ojson Figures(const core::RiskFigures& f, const std::vector<core::Component>& mixture) {
  ojson j;
  j["expected_time"] = f.expected_time;
  j["cvar"] = f.cvar;
  j["var"] = f.var;
  j["outlier_probability"] = f.outlier_probability;
  if (f.deadline_probability) j["deadline_probability"] = *f.deadline_probability;
  ojson mix = ojson::array();
  for (const core::Component& c : mixture) {
    mix.push_back({{"weight", c.weight}, {"mean", c.mean}, {"sd", c.sd}});
  }
  j["mixture"] = std::move(mix);
  return j;
}

ojson PolicyMap(const core::TaskModel& m, const core::Policy& p) {
  ojson j = ojson::object();
  for (std::size_t s = 0; s < p.size(); ++s) {
    if (p[s] < 0) continue;
    j[m.states[s].name] = m.states[s].approaches[static_cast<std::size_t>(p[s])].name;
  }
  return j;
}

// An interval, or null where there is none (core/uncertainty.h: a state with one duration).
ojson Pair(const core::Interval& i) { return i.known() ? ojson::array({i.lo, i.hi}) : ojson(); }

// 95 % intervals (core/uncertainty.h); absent when a figure is not finite (nothing learned).
void AddIntervals(const core::FigureIntervals& i, ojson& j) {
  if (std::isinf(i.expected_time.lo) || std::isinf(i.cvar.hi)) return;
  j["intervals"] = {{"level", i.level},
                    {"effective_n", std::isfinite(i.effective_n) ? ojson(i.effective_n) : ojson()},
                    {"expected_time", Pair(i.expected_time)},
                    {"var", Pair(i.var)},
                    {"cvar", Pair(i.cvar)},
                    {"outlier_probability", Pair(i.outlier_probability)}};
  if (!i.unknown.empty()) j["intervals"]["unknown"] = i.unknown;
  // Whether the tail figures are the model's beyond what was seen (docs/learning.md, "r = 0").
  j["extrapolated"] = i.extrapolated;
  if (std::isfinite(i.largest_observed)) j["largest_observed"] = i.largest_observed;
}

ojson RegimeJson(const core::RegimeSummary& s) {
  return {{"n", s.n}, {"mean", s.mean}, {"sd", s.sd}};
}

ojson DriftJson(const core::DriftInfo& d) {
  return {{"at", d.at},
          {"direction", d.direction > 0 ? "slower" : "faster"},
          {"adapted", d.adapted},
          {"before", RegimeJson(d.before)},
          {"after", RegimeJson(d.after)}};
}

ojson ResultJson(const core::PolicyResult& r) {
  ojson j = Figures(r.figures, r.distribution.mixture);
  AddIntervals(r.intervals, j);
  if (r.distribution.pruned + r.distribution.unfinished > 0.0) {
    j["unaccounted_probability"] = r.distribution.pruned + r.distribution.unfinished;
  }
  return j;
}

ojson SummaryJson(const TaskSummary& s) {
  return {{"robot", s.robot},
          {"task", s.task},
          {"profile", s.profile},
          {"outcomes", s.outcomes},
          {"entries", s.entries},
          {"states", s.states},
          {"created_at", Rfc3339(s.created_ms)},
          {"last_at", Rfc3339(s.last_ms)},
          {"drift_events", s.drift_events}};
}

ojson EventJson(const core::Event& e) {
  ojson j = {{"kind", core::EventKindName(e.kind)},
             {"state", e.state},
             {"approach", e.approach},
             {"mean", e.mean},
             {"entries", e.entries}};
  if (e.drift) j["drift"] = DriftJson(*e.drift);
  return j;
}

// The members every answer about one task opens with.
ojson TaskHeader(const TaskState& t) {
  ojson j;
  j["robot"] = t.robot;
  j["task"] = t.task;
  j["profile"] = core::ProfileName(t.table->profile());
  j["outcomes"] = t.table->outcomes();
  j["entries"] = t.table->entries();
  return j;
}

}  // namespace parts

using namespace parts;

std::string Rfc3339(std::int64_t ms) {
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(ms % 1000));
  return buf;
}

std::string EncodeIngest(const IngestResult& r) {
  if (r.events.empty()) {  // nearly every answer: written as dump() would, without the tree
    return "{\"accepted\":" + std::to_string(r.accepted) +
           ",\"duplicates\":" + std::to_string(r.duplicates) + ",\"events\":[]}";
  }
  ojson j;
  j["accepted"] = r.accepted;
  j["duplicates"] = r.duplicates;
  ojson ev = ojson::array();
  for (const core::Event& e : r.events) {
    ev.push_back(EventJson(e));
  }
  j["events"] = std::move(ev);
  return j.dump();
}

std::string EncodeTable(const TaskState& t) {
  ojson j = TaskHeader(t);
  ojson states = ojson::array();
  for (const auto& [state, approaches] : t.table->states()) {
    ojson as = ojson::array();
    for (const auto& [name, pair] : approaches) {
      ojson modes = ojson::array();
      for (const core::ModeInfo& m : pair.modes()) {
        modes.push_back({{"mean", m.mean},
                         {"sd", m.sd},
                         {"n", m.n},
                         {"probability", m.probability},
                         {"outlier", m.outlier},
                         {"tentative", m.tentative}});
      }
      ojson next = ojson::object();
      for (const auto& [s, p] : pair.next_probabilities()) next[s == core::kEnd ? "$end" : s] = p;
      ojson a = {{"approach", name},
                 {"n", pair.n()},
                 {"q", pair.q()},
                 {"modes", std::move(modes)},
                 {"next_states", std::move(next)}};
      if (const double r = pair.learner().Resolution(); r > 0.0) a["resolution"] = r;
      if (const auto d = pair.learner().LastDrift()) a["last_change"] = DriftJson(*d);
      as.push_back(std::move(a));
    }
    states.push_back({{"state", state}, {"approaches", std::move(as)}});
  }
  j["states"] = std::move(states);
  return j.dump();
}

std::string EncodeTaskInfo(const TaskState& t) {
  ojson j = TaskHeader(t);
  j["created_at"] = Rfc3339(t.created_ms);
  if (t.definition) {
    ojson d;
    d["profile"] = core::ProfileName(t.definition->profile);
    if (t.definition->start) d["start"] = *t.definition->start;
    if (t.definition->resolution) d["resolution"] = *t.definition->resolution;
    d["drift"] = core::DriftModeName(t.definition->drift);
    ojson states = ojson::array();
    for (const StateDefinition& s : t.definition->states) {
      states.push_back(
          {{"state", s.state}, {"approaches", s.approaches}, {"terminal", s.terminal}});
    }
    d["states"] = std::move(states);
    j["definition"] = std::move(d);
  } else {
    j["definition"] = nullptr;
  }
  return j.dump();
}

std::string EncodeTaskList(const std::optional<std::string>& next_cursor,
                           const std::optional<std::string>& robot,
                           const std::vector<TaskSummary>& tasks) {
  ojson j;
  if (robot) j["robot"] = *robot;
  ojson list = ojson::array();
  for (const TaskSummary& s : tasks) list.push_back(SummaryJson(s));
  j["tasks"] = std::move(list);
  if (next_cursor) j["next_cursor"] = *next_cursor;
  return j.dump();
}

std::string EncodeRobots(const std::vector<RobotRow>& page,
                         const std::optional<std::string>& next) {
  ojson list = ojson::array();
  for (const RobotRow& r : page) {
    list.push_back({{"robot", r.robot}, {"tasks", r.tasks}, {"outcomes", r.outcomes}});
  }
  ojson j{{"robots", std::move(list)}};
  if (next) j["next_cursor"] = *next;
  return j.dump();
}

std::string EncodeSummary(const std::vector<TaskSummary>& all, const std::vector<TaskSummary>& page,
                          const std::optional<std::string>& next) {
  std::set<std::string> robots;
  std::int64_t outcomes = 0, entries = 0;
  for (const TaskSummary& s : all) {
    robots.insert(s.robot);
    outcomes += s.outcomes;
    entries += s.entries;
  }
  ojson list = ojson::array();
  for (const TaskSummary& s : page) list.push_back(SummaryJson(s));
  ojson j{{"robots", robots.size()},
          {"tasks", all.size()},
          {"outcomes", outcomes},
          {"entries", entries},
          {"task_list", std::move(list)}};
  if (next) j["next_cursor"] = *next;
  return j.dump();
}

std::string EncodeDecision(const DecisionAnswer& d) {
  const core::TaskModel& m = d.model;
  const int s = m.Index(d.state);
  const auto& approaches = m.states[static_cast<std::size_t>(s)].approaches;
  const core::PolicyResult& best = d.result.alternatives[static_cast<std::size_t>(d.chosen)];
  ojson j;
  j["state"] = d.state;
  j["risk"] = d.risk;
  if (d.deadline) j["deadline"] = *d.deadline;
  j["approach"] = d.untried ? *d.untried : approaches[static_cast<std::size_t>(d.chosen)].name;
  j["explored"] = d.explored;
  if (d.explored) j["why"] = d.why;
  if (!d.settled.empty()) j["settled"] = d.settled;
  if (d.untried) {
    // Nobody has tried it: no figures to give (the alternatives are the tried approaches').
    j["untried"] = true;
  } else {
    j["method"] = best.method;
    j.update(ResultJson(best));
  }
  ojson outliers = ojson::array();
  for (const core::ModeInfo& o : d.outliers) {
    outliers.push_back({{"mean", o.mean}, {"sd", o.sd}, {"probability", o.probability}});
  }
  j["outliers"] = std::move(outliers);
  ojson alts = ojson::array();
  for (std::size_t a = 0; a < approaches.size(); ++a) {
    ojson alt = {{"approach", approaches[a].name}};
    alt.update(ResultJson(d.result.alternatives[a]));
    alt["policy"] = PolicyMap(m, d.result.alternatives[a].policy);
    alts.push_back(std::move(alt));
  }
  j["alternatives"] = std::move(alts);
  if (!d.untried) j["policy"] = PolicyMap(m, best.policy);
  return j.dump();
}

std::string EncodePolicy(const core::TaskModel& m, double risk, const core::PolicyResult& p) {
  ojson j;
  j["risk"] = risk;
  j["start"] = m.states[static_cast<std::size_t>(m.start)].name;
  j["policy"] = PolicyMap(m, p.policy);
  j["method"] = p.method;
  j.update(ResultJson(p));
  return j.dump();
}

std::string EncodeRiskCurve(const core::TaskModel& m, const core::RiskCurve& c) {
  ojson j;
  j["start"] = m.states[static_cast<std::size_t>(m.start)].name;
  ojson points = ojson::array();
  for (const core::CurvePoint& p : c.points) {
    ojson pt = {{"risk", p.risk}, {"policy", PolicyMap(m, p.result.policy)}};
    pt.update(ResultJson(p.result));
    points.push_back(std::move(pt));
  }
  j["points"] = std::move(points);
  ojson sw = ojson::array();
  for (const core::SwitchPoint& s : c.switch_points) {
    sw.push_back({{"risk", s.risk}, {"from", PolicyMap(m, s.from)}, {"to", PolicyMap(m, s.to)}});
  }
  j["switch_points"] = std::move(sw);
  return j.dump();
}

std::string EncodeExplore(const ExploreAnswer& a) {
  ojson u = ojson::object();
  for (const auto& [name, v] : a.urgency) u[name] = v;
  const char* rule = a.greedy_rule == GreedyRule::kRisk ? "risk" : "q";
  ojson j{{"state", a.state},   {"approach", a.approach}, {"explored", a.explored},
          {"greedy", a.greedy}, {"rule", rule},           {"urgency", std::move(u)}};
  if (a.explored) j["why"] = a.why;
  j["settled"] = a.settled;
  return j.dump();
}

std::string EncodeImport(const ImportAnswer& a) {
  ojson j;
  j["mode"] = a.mode;
  j["rows"] = a.rows;
  j["accepted"] = a.stored.accepted;
  j["duplicates"] = a.stored.duplicates;
  j["conflicts"] = a.stored.conflicts;
  j["rejected_count"] = a.rejected_count;
  j["tasks"] = a.stored.tasks;
  j["episodes_refused"] = a.stored.episodes_refused;
  j["episode_rows_refused"] = a.stored.episode_rows_refused;
  j["unkeyed"] = a.stored.unkeyed;
  j["ignored_columns"] = a.ignored_columns;
  ojson r = ojson::array();
  for (const auto& x : a.rejected) {
    ojson e = {{"line", x.line}, {"reason", x.reason}};
    if (!x.field.empty()) e["field"] = x.field;
    r.push_back(std::move(e));
  }
  j["rejected"] = std::move(r);
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string EncodeHealth(bool ok, std::string_view what) {
  return ojson{{"status", ok ? "ok" : "unavailable"}, {"detail", what}}.dump();
}

}  // namespace a3p::server::wire
