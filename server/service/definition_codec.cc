#include "server/service/definition_codec.h"

#include <nlohmann/json.hpp>

namespace a3p::server {

using nlohmann::json;
using nlohmann::ordered_json;

std::string EncodeStoredDefinition(const TaskDefinition& def) {
  ordered_json j;
  j["profile"] = core::ProfileName(def.profile);
  if (def.resolution) j["resolution"] = *def.resolution;
  j["drift"] = core::DriftModeName(def.drift);
  ordered_json states = ordered_json::array();
  for (const StateDefinition& s : def.states) {
    states.push_back({{"state", s.state}, {"approaches", s.approaches}, {"terminal", s.terminal}});
  }
  j["states"] = std::move(states);
  if (def.start) j["start"] = *def.start;
  return j.dump();
}

StatusOr<TaskDefinition> DecodeStoredDefinition(std::string_view text) {
  const json j = json::parse(text, nullptr, false);
  auto bad = [](const std::string& what) { return DataLossError("stored definition: " + what); };
  if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
  TaskDefinition def;
  if (const auto p = j.find("profile"); p != j.end()) {
    const auto profile = p->is_string() ? core::ParseProfile(p->get<std::string>()) : std::nullopt;
    if (!profile) return bad("/profile is not a profile");
    def.profile = *profile;
  }
  if (const auto r = j.find("resolution"); r != j.end() && !r->is_null()) {
    if (!r->is_number()) return bad("/resolution is not a number");
    def.resolution = r->get<double>();
  }
  if (const auto d = j.find("drift"); d != j.end()) {
    if (!d->is_string() || !core::ParseDriftMode(d->get<std::string>(), &def.drift))
      return bad("/drift is not a drift mode");
  }
  if (const auto s = j.find("start"); s != j.end()) {
    if (!s->is_string()) return bad("/start is not a string");
    def.start = s->get<std::string>();
  }
  if (const auto states = j.find("states"); states != j.end()) {
    if (!states->is_array()) return bad("/states is not an array");
    for (const json& s : *states) {
      StateDefinition sd;
      if (!s.is_object() || !s.contains("state") || !s["state"].is_string())
        return bad("a state without its name");
      sd.state = s["state"].get<std::string>();
      if (const auto a = s.find("approaches"); a != s.end()) {
        if (!a->is_array()) return bad("/states/approaches is not an array");
        for (const json& name : *a) {
          if (!name.is_string()) return bad("an approach that is not a string");
          sd.approaches.push_back(name.get<std::string>());
        }
      }
      if (const auto t = s.find("terminal"); t != s.end()) {
        if (!t->is_boolean()) return bad("/states/terminal is not a boolean");
        sd.terminal = t->get<bool>();
      }
      def.states.push_back(std::move(sd));
    }
  }
  return def;
}

}  // namespace a3p::server
