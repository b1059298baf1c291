#include "server/wire.h"

#include <cmath>
#include <ctime>
#include <nlohmann/json.hpp>
#include <set>

#include "server/validate.h"

namespace a3p::server::wire {
namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

// The deepest nesting of a JSON text, counted outside strings: checked before parsing, so a
// pathological body never reaches the recursive parser.
int Depth(std::string_view s) {
  int depth = 0, max = 0;
  bool in_string = false, escaped = false;
  for (char c : s) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      max = std::max(max, ++depth);
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return max;
}

std::optional<Problem> Parse(std::string_view body, const Limits& limits, json* out) {
  if (Depth(body) > limits.max_depth) {
    return BadRequest(
        "the JSON body nests deeper than " + std::to_string(limits.max_depth) + " levels",
        {{"", "too deeply nested"}});
  }
  *out = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (out->is_discarded())
    return BadRequest("the body is not valid JSON", {{"", "not valid JSON"}});
  return std::nullopt;
}

std::string Ptr(const std::string& base, std::string_view key) {
  std::string out = base + "/";
  for (char c : key) {  // RFC 6901 escaping
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

// Field readers: each records at most one error per field.
class Fields {
 public:
  Fields(const json& obj, std::string base, std::vector<FieldError>* errors)
      : obj_(obj), base_(std::move(base)), errors_(errors) {}

  // Rejects members not in `known` (typos must not pass silently).
  void Only(std::initializer_list<std::string_view> known) {
    for (const auto& [k, v] : obj_.items()) {
      bool ok = false;
      for (std::string_view n : known) ok |= k == n;
      if (!ok) Error(k, "is not a known field");
    }
  }
  std::optional<std::string> Id(std::string_view key, bool required) {
    return String(
        key, required, [](std::string_view s) { return ValidId(s); }, kIdRule);
  }
  std::optional<std::string> String(std::string_view key, bool required,
                                    bool (*valid)(std::string_view), const char* rule) {
    const auto it = obj_.find(key);
    if (it == obj_.end()) {
      if (required) Error(key, "is required");
      return std::nullopt;
    }
    if (!it->is_string()) {
      Error(key, "must be a string");
      return std::nullopt;
    }
    const std::string& s = it->get_ref<const std::string&>();
    if (!valid(s)) {
      Error(key, rule);
      return std::nullopt;
    }
    return s;
  }
  std::optional<double> Duration(std::string_view key) {
    const auto it = obj_.find(key);
    if (it == obj_.end()) {
      Error(key, "is required");
      return std::nullopt;
    }
    if (!it->is_number()) {
      Error(key, "must be a number of seconds");
      return std::nullopt;
    }
    const double d = it->get<double>();
    if (auto why = DurationProblem(d)) {
      Error(key, *why);
      return std::nullopt;
    }
    return d;
  }
  std::optional<bool> Bool(std::string_view key) {
    const auto it = obj_.find(key);
    if (it == obj_.end()) return std::nullopt;
    if (!it->is_boolean()) {
      Error(key, "must be true or false");
      return std::nullopt;
    }
    return it->get<bool>();
  }
  void Error(std::string_view key, std::string message) {
    errors_->push_back({Ptr(base_, key), std::move(message)});
  }
  const std::string& base() const { return base_; }

 private:
  const json& obj_;
  std::string base_;
  std::vector<FieldError>* errors_;
};

// Reads one outcome/step object. `episode_step`: a step of POST .../episodes (no episode, end or
// next_state of its own).
void ReadStep(const json& j, const std::string& at, bool episode_step, bool import_line,
              StepIn* out, std::vector<FieldError>* errors) {
  if (!j.is_object()) {
    errors->push_back({at, "must be an object"});
    return;
  }
  Fields f(j, at, errors);
  if (episode_step) {
    f.Only({"state", "approach", "duration", "report_id", "at"});
  } else if (import_line) {
    f.Only({"robot", "task", "state", "approach", "duration", "report_id", "episode", "next_state",
            "end", "at", "seq"});
  } else {
    f.Only({"state", "approach", "duration", "report_id", "episode", "next_state", "end", "at"});
  }
  const std::size_t before = errors->size();
  auto state = f.Id("state", true);
  auto approach = f.Id("approach", false);
  auto duration = f.Duration("duration");
  auto report = f.String("report_id", false, ValidReportId,
                         "must be 1-128 printable ASCII characters without spaces");
  auto ts = f.String("at", false, ValidTimestamp, "must be an RFC 3339 date-time");
  std::optional<std::string> episode, next;
  std::optional<bool> end;
  if (!episode_step) {
    episode = f.Id("episode", false);
    next = f.Id("next_state", false);
    end = f.Bool("end");
  }
  if (errors->size() != before) return;
  if (!approach && !episode && !episode_step) {
    f.Error("approach",
            "is required unless the outcome belongs to an episode (a plain state's "
            "time is added to the learning state before it)");
    return;
  }
  if (end.value_or(false) && next) {
    f.Error("next_state", "must be absent when end is true");
    return;
  }
  out->state = std::move(*state);
  out->approach = std::move(approach);
  out->duration = *duration;
  out->report_id = std::move(report);
  out->at = std::move(ts);
  out->episode = std::move(episode);
  out->next_state = std::move(next);
  out->end = end.value_or(false);
}

std::optional<Problem> Invalid(std::vector<FieldError> errors) {
  if (errors.empty()) return std::nullopt;
  std::string detail = errors.size() == 1 ? errors[0].pointer + " " + errors[0].message
                                          : std::to_string(errors.size()) + " fields are invalid";
  return BadRequest(std::move(detail), std::move(errors));
}

Problem TooMany(const std::string& what, std::size_t max) {
  Problem p;
  p.http = 413;
  p.code = StatusCode::kResourceExhausted;
  p.title = "Payload Too Large";
  p.detail = "at most " + std::to_string(max) + " " + what + " per request";
  p.errors = {{"/" + what, p.detail}};
  return p;
}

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

ojson ResultJson(const core::TaskModel& m, const core::PolicyResult& r) {
  ojson j = Figures(r.figures, r.distribution.mixture);
  if (r.distribution.pruned + r.distribution.unfinished > 0.0) {
    j["unaccounted_probability"] = r.distribution.pruned + r.distribution.unfinished;
  }
  (void)m;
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
          {"last_at", Rfc3339(s.last_ms)}};
}

}  // namespace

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

Problem BadRequest(std::string detail, std::vector<FieldError> errors) {
  Problem p;
  p.http = 400;
  p.code = StatusCode::kInvalidArgument;
  p.title = "Bad Request";
  p.detail = std::move(detail);
  p.errors = std::move(errors);
  return p;
}

Problem ProblemFrom(const Status& s) {
  Problem p;
  p.code = s.code();
  p.detail = s.message();
  switch (s.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange:
      p.http = 400, p.title = "Bad Request";
      break;
    case StatusCode::kNotFound:
      p.http = 404, p.title = "Not Found";
      break;
    case StatusCode::kAlreadyExists:
    case StatusCode::kFailedPrecondition:
      p.http = 409, p.title = "Conflict";
      break;
    case StatusCode::kResourceExhausted:
      p.http = 507, p.title = "Insufficient Storage";
      break;
    case StatusCode::kUnavailable:
      p.http = 503, p.title = "Service Unavailable";
      break;
    case StatusCode::kDeadlineExceeded:
      p.http = 504, p.title = "Gateway Timeout";
      break;
    case StatusCode::kUnimplemented:
      p.http = 501, p.title = "Not Implemented";
      break;
    default:
      p.http = 500, p.title = "Internal Server Error";
  }
  return p;
}

std::string EncodeProblem(const Problem& p) {
  ojson j;
  j["type"] = "urn:a3p:problem:" + std::string(StatusCodeName(p.code));
  j["title"] = p.title;
  j["status"] = p.http;
  j["detail"] = p.detail;
  j["code"] = StatusCodeName(p.code);
  if (!p.errors.empty()) {
    ojson e = ojson::array();
    for (const FieldError& f : p.errors)
      e.push_back({{"pointer", f.pointer}, {"message", f.message}});
    j["errors"] = std::move(e);
  }
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::optional<Problem> ParseOutcomes(std::string_view body, const Limits& limits,
                                     std::vector<StepIn>* out) {
  json j;
  if (auto p = Parse(body, limits, &j)) return p;
  std::vector<FieldError> errors;
  if (!j.is_object())
    return BadRequest("the body must be an outcome object or {\"outcomes\": [...]}",
                      {{"", "must be an object"}});
  if (j.contains("outcomes")) {
    Fields f(j, "", &errors);
    f.Only({"outcomes"});
    const json& list = j["outcomes"];
    if (!list.is_array()) {
      errors.push_back({"/outcomes", "must be an array"});
    } else if (list.empty()) {
      errors.push_back({"/outcomes", "must hold at least one outcome"});
    } else if (list.size() > limits.max_batch) {
      return TooMany("outcomes", limits.max_batch);
    } else {
      out->resize(list.size());
      for (std::size_t i = 0; i < list.size(); ++i) {
        ReadStep(list[i], "/outcomes/" + std::to_string(i), false, false, &(*out)[i], &errors);
      }
    }
  } else {
    out->resize(1);
    ReadStep(j, "", false, false, &(*out)[0], &errors);
  }
  if (!errors.empty()) out->clear();
  return Invalid(std::move(errors));
}

std::optional<Problem> ParseEpisode(std::string_view body, const Limits& limits,
                                    std::vector<StepIn>* out) {
  json j;
  if (auto p = Parse(body, limits, &j)) return p;
  if (!j.is_object())
    return BadRequest("the body must be {\"episode\", \"steps\"}", {{"", "must be an object"}});
  std::vector<FieldError> errors;
  Fields f(j, "", &errors);
  f.Only({"episode", "steps"});
  auto episode = f.Id("episode", true);
  const auto it = j.find("steps");
  if (it == j.end()) {
    errors.push_back({"/steps", "is required"});
  } else if (!it->is_array()) {
    errors.push_back({"/steps", "must be an array"});
  } else if (it->empty()) {
    errors.push_back({"/steps", "must hold at least one step"});
  } else if (it->size() > limits.max_batch) {
    return TooMany("steps", limits.max_batch);
  } else {
    out->resize(it->size());
    for (std::size_t i = 0; i < it->size(); ++i) {
      ReadStep((*it)[i], "/steps/" + std::to_string(i), true, false, &(*out)[i], &errors);
    }
    if (errors.empty() && !(*out)[0].approach) {
      errors.push_back(
          {"/steps/0/approach", "the first step of an episode must be a learning state's"});
    }
  }
  if (!errors.empty()) {
    out->clear();
    return Invalid(std::move(errors));
  }
  for (StepIn& s : *out) s.episode = *episode;
  out->back().end = true;
  return std::nullopt;
}

namespace {

std::optional<FieldError> DefinitionFrom(const json& j, TaskDefinition* def, ojson* canonical) {
  std::vector<FieldError> errors;
  if (!j.is_object()) return FieldError{"", "must be an object"};
  Fields f(j, "", &errors);
  f.Only({"profile", "start", "states"});
  if (!errors.empty()) return errors[0];
  *canonical = ojson::object();
  if (j.contains("profile")) {
    const auto p = j["profile"].is_string() ? core::ParseProfile(j["profile"].get<std::string>())
                                            : std::nullopt;
    if (!p) return FieldError{"/profile", "must be \"paper\" or \"robust\""};
    def->profile = *p;
  }
  (*canonical)["profile"] = core::ProfileName(def->profile);
  auto start = f.Id("start", false);
  if (!errors.empty()) return errors[0];
  def->start = start;
  std::set<std::string> names;
  if (j.contains("states")) {
    const json& states = j["states"];
    if (!states.is_array()) return FieldError{"/states", "must be an array"};
    if (states.size() > 1000) return FieldError{"/states", "at most 1000 states"};
    ojson cs = ojson::array();
    for (std::size_t i = 0; i < states.size(); ++i) {
      const std::string at = "/states/" + std::to_string(i);
      const json& s = states[i];
      if (!s.is_object()) return FieldError{at, "must be an object"};
      Fields sf(s, at, &errors);
      sf.Only({"state", "approaches", "terminal"});
      StateDefinition sd;
      auto name = sf.Id("state", true);
      auto terminal = sf.Bool("terminal");
      if (!errors.empty()) return errors[0];
      if (!names.insert(*name).second) return FieldError{at + "/state", "is repeated"};
      sd.state = *name;
      sd.terminal = terminal.value_or(false);
      if (s.contains("approaches")) {
        const json& as = s["approaches"];
        if (!as.is_array()) return FieldError{at + "/approaches", "must be an array"};
        if (as.size() > 256) return FieldError{at + "/approaches", "at most 256 approaches"};
        std::set<std::string> seen;
        for (std::size_t k = 0; k < as.size(); ++k) {
          const std::string aat = at + "/approaches/" + std::to_string(k);
          if (!as[k].is_string() || !ValidId(as[k].get<std::string>()))
            return FieldError{aat, kIdRule};
          if (!seen.insert(as[k].get<std::string>()).second) return FieldError{aat, "is repeated"};
          sd.approaches.push_back(as[k].get<std::string>());
        }
      }
      cs.push_back({{"state", sd.state}, {"approaches", sd.approaches}, {"terminal", sd.terminal}});
      def->states.push_back(std::move(sd));
    }
    (*canonical)["states"] = std::move(cs);
  }
  if (def->start) {
    if (!names.empty() && !names.contains(*def->start)) {
      return FieldError{"/start", "names no state of the definition"};
    }
    (*canonical)["start"] = *def->start;
  }
  return std::nullopt;
}

}  // namespace

std::optional<Problem> ParseDefinition(std::string_view body, const Limits& limits,
                                       TaskDefinition* out, std::string* canonical) {
  json j;
  if (auto p = Parse(body, limits, &j)) return p;
  ojson c;
  if (auto e = DefinitionFrom(j, out, &c)) return Invalid({*e});
  *canonical = c.dump();
  return std::nullopt;
}

StatusOr<TaskDefinition> ParseStoredDefinition(std::string_view text) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return DataLossError("stored definition is not JSON");
  TaskDefinition def;
  ojson c;
  if (auto e = DefinitionFrom(j, &def, &c))
    return DataLossError("stored definition: " + e->pointer + " " + e->message);
  return def;
}

std::optional<FieldError> ParseImportLine(std::string_view line, const Limits& limits,
                                          ImportRow* out) {
  if (Depth(line) > limits.max_depth) return FieldError{"", "too deeply nested"};
  const json j = json::parse(line, nullptr, false);
  if (j.is_discarded()) return FieldError{"", "not valid JSON"};
  std::vector<FieldError> errors;
  if (!j.is_object()) return FieldError{"", "must be an object"};
  Fields f(j, "", &errors);
  auto robot = f.Id("robot", true);
  auto task = f.Id("task", true);
  if (j.contains("seq") && !j["seq"].is_number_integer())
    errors.push_back({"/seq", "must be an integer"});
  if (!errors.empty()) return errors[0];
  ReadStep(j, "", false, true, &out->step, &errors);
  if (!errors.empty()) return errors[0];
  out->robot = std::move(*robot);
  out->task = std::move(*task);
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Responses

std::string EncodeIngest(const IngestResult& r) {
  ojson j;
  j["accepted"] = r.accepted;
  j["duplicates"] = r.duplicates;
  ojson ev = ojson::array();
  for (const core::Event& e : r.events) {
    ev.push_back({{"kind", core::EventKindName(e.kind)},
                  {"state", e.state},
                  {"approach", e.approach},
                  {"mean", e.mean},
                  {"entries", e.entries}});
  }
  j["events"] = std::move(ev);
  return j.dump();
}

std::string EncodeTable(const TaskState& t) {
  ojson j;
  j["robot"] = t.robot;
  j["task"] = t.task;
  j["profile"] = core::ProfileName(t.table->profile());
  j["entries"] = t.table->entries();
  j["outcomes"] = t.table->outcomes();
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
      as.push_back({{"approach", name},
                    {"n", pair.n()},
                    {"q", pair.q()},
                    {"modes", std::move(modes)},
                    {"next_states", std::move(next)}});
    }
    states.push_back({{"state", state}, {"approaches", std::move(as)}});
  }
  j["states"] = std::move(states);
  return j.dump();
}

std::string EncodeTaskInfo(const TaskState& t) {
  ojson j;
  j["robot"] = t.robot;
  j["task"] = t.task;
  j["profile"] = core::ProfileName(t.table->profile());
  j["outcomes"] = t.table->outcomes();
  j["entries"] = t.table->entries();
  j["created_at"] = Rfc3339(t.created_ms);
  if (t.definition) {
    ojson d;
    d["profile"] = core::ProfileName(t.definition->profile);
    if (t.definition->start) d["start"] = *t.definition->start;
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

std::string EncodeHistory(const TaskState& t) {
  ojson j;
  j["robot"] = t.robot;
  j["task"] = t.task;
  j["outcomes"] = t.table->outcomes();
  j["entries"] = t.table->entries();
  ojson points = ojson::array();
  for (const HistoryPoint& p : t.history.points()) {
    points.push_back({{"at", Rfc3339(p.at_ms)}, {"outcomes", p.outcomes}, {"entries", p.entries}});
  }
  j["points"] = std::move(points);
  ojson events = ojson::array();
  for (const HistoryEvent& e : t.history.events()) {
    events.push_back({{"at", Rfc3339(e.at_ms)},
                      {"kind", core::EventKindName(e.event.kind)},
                      {"state", e.event.state},
                      {"approach", e.event.approach},
                      {"mean", e.event.mean},
                      {"entries", e.event.entries}});
  }
  j["events"] = std::move(events);
  return j.dump();
}

std::string EncodeTaskList(const std::optional<std::string>& robot,
                           const std::vector<TaskSummary>& tasks) {
  ojson j;
  if (robot) j["robot"] = *robot;
  ojson list = ojson::array();
  for (const TaskSummary& s : tasks) list.push_back(SummaryJson(s));
  j["tasks"] = std::move(list);
  return j.dump();
}

std::string EncodeRobots(const std::vector<TaskSummary>& tasks) {
  std::map<std::string, std::pair<std::int64_t, std::int64_t>> robots;  // tasks, outcomes
  for (const TaskSummary& s : tasks) {
    auto& r = robots[s.robot];
    ++r.first;
    r.second += s.outcomes;
  }
  ojson list = ojson::array();
  for (const auto& [name, r] : robots) {
    list.push_back({{"robot", name}, {"tasks", r.first}, {"outcomes", r.second}});
  }
  return ojson{{"robots", std::move(list)}}.dump();
}

std::string EncodeSummary(const std::vector<TaskSummary>& tasks) {
  std::set<std::string> robots;
  std::int64_t outcomes = 0, entries = 0;
  for (const TaskSummary& s : tasks) {
    robots.insert(s.robot);
    outcomes += s.outcomes;
    entries += s.entries;
  }
  ojson list = ojson::array();
  for (const TaskSummary& s : tasks) list.push_back(SummaryJson(s));
  return ojson{{"robots", robots.size()},
               {"tasks", tasks.size()},
               {"outcomes", outcomes},
               {"entries", entries},
               {"task_list", std::move(list)}}
      .dump();
}

std::string EncodeDecision(const core::TaskModel& m, const DecisionAnswer& d) {
  const int s = m.Index(d.state);
  const auto& approaches = m.states[static_cast<std::size_t>(s)].approaches;
  const core::PolicyResult& best = d.result.alternatives[static_cast<std::size_t>(d.chosen)];
  ojson j;
  j["state"] = d.state;
  j["risk"] = d.risk;
  if (d.deadline) j["deadline"] = *d.deadline;
  j["approach"] = d.untried ? *d.untried : approaches[static_cast<std::size_t>(d.chosen)].name;
  j["explored"] = d.explored;
  if (d.untried) j["untried"] = true;
  j["method"] = best.method;
  j.update(ResultJson(m, best));
  ojson outliers = ojson::array();
  for (const core::ModeInfo& o : d.outliers) {
    outliers.push_back({{"mean", o.mean}, {"sd", o.sd}, {"probability", o.probability}});
  }
  j["outliers"] = std::move(outliers);
  ojson alts = ojson::array();
  for (std::size_t a = 0; a < approaches.size(); ++a) {
    ojson alt = {{"approach", approaches[a].name}};
    alt.update(ResultJson(m, d.result.alternatives[a]));
    alt["policy"] = PolicyMap(m, d.result.alternatives[a].policy);
    alts.push_back(std::move(alt));
  }
  j["alternatives"] = std::move(alts);
  j["policy"] = PolicyMap(m, best.policy);
  return j.dump();
}

std::string EncodePolicy(const core::TaskModel& m, double risk, const core::PolicyResult& p) {
  ojson j;
  j["risk"] = risk;
  j["start"] = m.states[static_cast<std::size_t>(m.start)].name;
  j["policy"] = PolicyMap(m, p.policy);
  j["method"] = p.method;
  j.update(ResultJson(m, p));
  return j.dump();
}

std::string EncodeRiskCurve(const core::TaskModel& m, const core::RiskCurve& c) {
  ojson j;
  j["start"] = m.states[static_cast<std::size_t>(m.start)].name;
  ojson points = ojson::array();
  for (const core::CurvePoint& p : c.points) {
    ojson pt = {{"risk", p.risk}, {"policy", PolicyMap(m, p.result.policy)}};
    pt.update(ResultJson(m, p.result));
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
  return ojson{{"state", a.state},   {"approach", a.approach}, {"explored", a.explored},
               {"greedy", a.greedy}, {"rule", a.greedy_rule},  {"urgency", std::move(u)}}
      .dump();
}

std::string EncodeImport(const ImportAnswer& a) {
  ojson j;
  j["mode"] = a.mode;
  j["rows"] = a.rows;
  j["accepted"] = a.accepted;
  j["duplicates"] = a.duplicates;
  j["rejected_count"] = a.rejected_count;
  j["tasks"] = a.tasks;
  ojson r = ojson::array();
  for (const auto& x : a.rejected) {
    ojson e = {{"line", x.line}, {"reason", x.reason}};
    if (!x.field.empty()) e["field"] = x.field;
    r.push_back(std::move(e));
  }
  j["rejected"] = std::move(r);
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::optional<std::string> ParseConfig(std::string_view text, Config* out) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "the config file must be a JSON object";
  for (const auto& [k, v] : j.items()) {
    auto str = [&](std::optional<std::string>* f) -> std::optional<std::string> {
      if (!v.is_string()) return "/" + k + " must be a string";
      *f = v.get<std::string>();
      return std::nullopt;
    };
    auto num = [&](std::optional<std::int64_t>* f) -> std::optional<std::string> {
      if (!v.is_number_integer() || v.get<std::int64_t>() <= 0)
        return "/" + k + " must be a positive integer";
      *f = v.get<std::int64_t>();
      return std::nullopt;
    };
    std::optional<std::string> e;
    if (k == "listen") {
      e = str(&out->listen);
    } else if (k == "db") {
      e = str(&out->db);
    } else if (k == "durability") {
      e = str(&out->durability);
    } else if (k == "threads") {
      e = num(&out->threads);
    } else if (k == "max_body") {
      e = num(&out->max_body);
    } else if (k == "snapshot_every") {
      e = num(&out->snapshot_every);
    } else if (k == "max_batch") {
      e = num(&out->max_batch);
    } else if (k == "log_requests") {
      if (!v.is_boolean()) return "/log_requests must be true or false";
      out->log_requests = v.get<bool>();
    } else {
      e = "/" + k + " is not a known setting";
    }
    if (e) return e;
  }
  return std::nullopt;
}

std::string EncodeHealth(bool ok, std::string_view what) {
  return ojson{{"status", ok ? "ok" : "unavailable"}, {"detail", what}}.dump();
}

}  // namespace a3p::server::wire
