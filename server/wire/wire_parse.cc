#include <set>

#include "server/wire/json_fields.h"
#include "server/wire/simd_outcomes.h"
#include "server/wire/wire.h"

namespace a3p::server::wire {
namespace {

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
  auto ts = f.String("at", false, ValidTimestamp, kTimestampRule);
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

Problem TooMany(const std::string& what, std::size_t max) {
  std::string detail = "at most " + std::to_string(max) + " " + what + " per request";
  return MakeProblem(http_errors::kPayloadTooLarge, detail, {{"/" + what, detail}});
}

}  // namespace

std::optional<Problem> ParseOutcomes(std::string_view body, const Limits& limits,
                                     std::vector<StepIn>* out) {
  if (FastOutcomes(body, limits, out)) return std::nullopt;
  return ReadOutcomes(body, limits, out);
}

std::optional<Problem> ReadOutcomes(std::string_view body, const Limits& limits,
                                    std::vector<StepIn>* out) {
  json j;
  if (auto p = ParseJson(body, limits, &j)) return p;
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
  return errors.empty() ? std::nullopt : std::optional<Problem>(InvalidFields(std::move(errors)));
}

std::string StepPointer(std::string_view body, bool episode, std::size_t i,
                        std::string_view field) {
  std::string at;
  if (episode) {
    at = "/steps/" + std::to_string(i);
  } else if (const json j = json::parse(body, nullptr, /*allow_exceptions=*/false);
             j.is_object() && j.contains("outcomes")) {
    at = "/outcomes/" + std::to_string(i);
  }
  return at + "/" + std::string(field);
}

std::optional<Problem> ParseEpisode(std::string_view body, const Limits& limits,
                                    std::vector<StepIn>* out) {
  json j;
  if (auto p = ParseJson(body, limits, &j)) return p;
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
    return errors.empty() ? std::nullopt : std::optional<Problem>(InvalidFields(std::move(errors)));
  }
  for (StepIn& s : *out) s.episode = *episode;
  out->back().end = true;
  return std::nullopt;
}

namespace {

std::optional<FieldError> DefinitionFrom(const json& j, const Limits& limits, TaskDefinition* def) {
  std::vector<FieldError> errors;
  if (!j.is_object()) return FieldError{"", "must be an object"};
  Fields f(j, "", &errors);
  f.Only({"profile", "start", "states", "resolution", "drift"});
  if (!errors.empty()) return errors[0];
  if (j.contains("profile")) {
    const auto p = j["profile"].is_string() ? core::ParseProfile(j["profile"].get<std::string>())
                                            : std::nullopt;
    if (!p) return FieldError{"/profile", "must be \"paper\" or \"robust\""};
    def->profile = *p;
  }
  if (j.contains("resolution")) {
    const json& r = j["resolution"];
    if (!r.is_number() || !(r.get<double>() > 0.0) || r.get<double>() > 3600.0) {
      return FieldError{"/resolution", "must be a number of seconds in (0, 3600]"};
    }
    def->resolution = r.get<double>();
  }
  if (j.contains("drift")) {
    if (!j["drift"].is_string() ||
        !core::ParseDriftMode(j["drift"].get<std::string>(), &def->drift)) {
      return FieldError{"/drift", "must be \"adapt\", \"detect\" or \"off\""};
    }
  }
  auto start = f.Id("start", false);
  if (!errors.empty()) return errors[0];
  def->start = start;
  std::set<std::string> names;
  if (j.contains("states")) {
    const json& states = j["states"];
    if (!states.is_array()) return FieldError{"/states", "must be an array"};
    if (states.size() > limits.max_states) {
      return FieldError{"/states", "at most " + std::to_string(limits.max_states) + " states"};
    }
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
        if (as.size() > limits.max_approaches) {
          return FieldError{at + "/approaches",
                            "at most " + std::to_string(limits.max_approaches) + " approaches"};
        }
        std::set<std::string> seen;
        for (std::size_t k = 0; k < as.size(); ++k) {
          const std::string aat = at + "/approaches/" + std::to_string(k);
          if (!as[k].is_string() || !ValidId(as[k].get<std::string>()))
            return FieldError{aat, kIdRule};
          if (!seen.insert(as[k].get<std::string>()).second) return FieldError{aat, "is repeated"};
          sd.approaches.push_back(as[k].get<std::string>());
        }
      }
      def->states.push_back(std::move(sd));
    }
  }
  if (def->start && !names.empty() && !names.contains(*def->start)) {
    return FieldError{"/start", "names no state of the definition"};
  }
  return std::nullopt;
}

}  // namespace

std::optional<Problem> ParseDefinition(std::string_view body, const Limits& limits,
                                       TaskDefinition* out) {
  json j;
  if (auto p = ParseJson(body, limits, &j)) return p;
  if (auto e = DefinitionFrom(j, limits, out)) return InvalidFields({*e});
  return std::nullopt;
}

std::optional<FieldError> ParseImportLine(std::string_view line, const Limits& limits,
                                          ImportRow* out, bool* identified) {
  *identified = false;
  if (Depth(line) > limits.max_depth) return FieldError{"", "too deeply nested"};
  std::string duplicate;
  const json j = ParseUnique(line, &duplicate);
  if (j.is_discarded()) return FieldError{"", "not valid JSON"};
  if (!duplicate.empty()) return FieldError{duplicate, "is given more than once"};
  std::vector<FieldError> errors;
  if (!j.is_object()) return FieldError{"", "must be an object"};
  Fields f(j, "", &errors);
  auto robot = f.Id("robot", true);
  auto task = f.Id("task", true);
  auto episode = f.Id("episode", false);
  if (errors.empty()) {
    out->robot = *robot;
    out->task = *task;
    out->step = StepIn{};
    out->step.episode = episode;
    *identified = true;
  }
  if (const auto seq = j.find("seq");  // non-negative literals are nlohmann's "unsigned"
      seq != j.end() && !(seq->is_number_unsigned() && seq->get<double>() <= kMaxExactInteger))
    errors.push_back({"/seq", "must be an integer in [0, 2^53]"});
  if (!errors.empty()) return errors[0];
  ReadStep(j, "", false, true, &out->step, &errors);
  if (!errors.empty()) return errors[0];
  if (const auto seq = j.find("seq"); seq != j.end())
    out->step.seq = static_cast<std::int64_t>(seq->get<double>());
  out->robot = std::move(*robot);
  out->task = std::move(*task);
  return std::nullopt;
}

}  // namespace a3p::server::wire
