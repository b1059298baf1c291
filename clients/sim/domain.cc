#include "clients/sim/domain.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

namespace a3p::sim {
namespace {

using nlohmann::json;

bool ValidId(const std::string& s) {
  static const std::regex kId("^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$");
  return std::regex_match(s, kId);
}

Status Bad(const std::string& pointer, const std::string& why) {
  return InvalidArgumentError(pointer + ": " + why);
}

// Reads a positive finite number at j[key].
Status Number(const json& j, const char* key, const std::string& at, double* out, bool allow_zero) {
  if (!j.contains(key) || !j[key].is_number()) return Bad(at + "/" + key, "must be a number");
  *out = j[key].get<double>();
  if (!std::isfinite(*out) || *out < 0.0 || (!allow_zero && *out == 0.0)) {
    return Bad(at + "/" + key, allow_zero ? "must be >= 0" : "must be > 0");
  }
  return OkStatus();
}

Status ParseMode(const json& j, const std::string& at, bool with_probability, ModeSpec* m) {
  if (!j.is_object()) return Bad(at, "must be an object");
  if (with_probability) {
    if (Status s = Number(j, "probability", at, &m->probability, true); !s.ok()) return s;
    if (m->probability > 1.0) return Bad(at + "/probability", "must be <= 1");
  } else {
    m->probability = 1.0;
  }
  if (Status s = Number(j, "mean", at, &m->mean, false); !s.ok()) return s;
  if (Status s = Number(j, "sd", at, &m->sd, false); !s.ok()) return s;
  if (j.contains("label")) {
    if (!j["label"].is_string()) return Bad(at + "/label", "must be a string");
    m->label = j["label"].get<std::string>();
  }
  return OkStatus();
}

// `next`: {"STATE": p, ...}; "$end" ends the task; absent means the task ends.
Status ParseNext(const json& j, const std::string& at, const std::map<std::string, int>& index,
                 std::vector<Transition>* out) {
  if (!j.contains("next")) {
    out->push_back({-1, 1.0});
    return OkStatus();
  }
  const json& n = j["next"];
  if (!n.is_object() || n.empty()) return Bad(at + "/next", "must be a non-empty object");
  double total = 0.0;
  for (const auto& [name, p] : n.items()) {
    const std::string here = at + "/next/" + name;
    if (!p.is_number() || !std::isfinite(p.get<double>()) || p.get<double>() < 0.0) {
      return Bad(here, "must be a probability");
    }
    int to = -1;
    if (name != "$end") {
      const auto it = index.find(name);
      if (it == index.end()) return Bad(here, "names no state of the domain");
      to = it->second;
    }
    out->push_back({to, p.get<double>()});
    total += p.get<double>();
  }
  if (std::fabs(total - 1.0) > 1e-9) return Bad(at + "/next", "probabilities must sum to 1");
  return OkStatus();
}

}  // namespace

int Domain::Index(std::string_view state) const {
  for (std::size_t i = 0; i < states.size(); ++i) {
    if (states[i].name == state) return static_cast<int>(i);
  }
  return -1;
}

int Domain::ApproachIndex(int state, std::string_view approach) const {
  const auto& as = states[static_cast<std::size_t>(state)].approaches;
  for (std::size_t i = 0; i < as.size(); ++i) {
    if (as[i].name == approach) return static_cast<int>(i);
  }
  return -1;
}

int Domain::TrueEntries() const {
  int n = 0;
  for (const StateSpec& s : states) {
    for (const ApproachSpec& a : s.approaches) n += static_cast<int>(a.modes.size());
  }
  return n;
}

StatusOr<Domain> ParseDomain(std::string_view text) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Bad("", "not valid JSON");
  if (!j.is_object()) return Bad("", "must be an object");
  Domain d;
  if (!j.contains("name") || !j["name"].is_string()) return Bad("/name", "must be a string");
  d.name = j["name"].get<std::string>();
  if (j.contains("description") && j["description"].is_string()) {
    d.description = j["description"].get<std::string>();
  }
  if (!j.contains("states") || !j["states"].is_array() || j["states"].empty()) {
    return Bad("/states", "must be a non-empty array");
  }
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < j["states"].size(); ++i) {
    const json& s = j["states"][i];
    const std::string at = "/states/" + std::to_string(i);
    if (!s.is_object() || !s.contains("state") || !s["state"].is_string()) {
      return Bad(at + "/state", "must be a string");
    }
    const std::string name = s["state"].get<std::string>();
    if (!ValidId(name)) return Bad(at + "/state", "is not a valid id");
    if (!index.emplace(name, static_cast<int>(i)).second) return Bad(at + "/state", "is repeated");
    d.states.push_back({name, {}, {}, {}});
  }
  for (std::size_t i = 0; i < j["states"].size(); ++i) {
    const json& s = j["states"][i];
    const std::string at = "/states/" + std::to_string(i);
    StateSpec& state = d.states[i];
    if (s.contains("approaches")) {
      const json& as = s["approaches"];
      if (!as.is_array() || as.empty()) return Bad(at + "/approaches", "must be a non-empty array");
      for (std::size_t k = 0; k < as.size(); ++k) {
        const json& a = as[k];
        const std::string aat = at + "/approaches/" + std::to_string(k);
        if (!a.is_object() || !a.contains("approach") || !a["approach"].is_string() ||
            !ValidId(a["approach"].get<std::string>())) {
          return Bad(aat + "/approach", "must be a valid id");
        }
        ApproachSpec spec{a["approach"].get<std::string>(), {}, {}};
        if (!a.contains("modes") || !a["modes"].is_array() || a["modes"].empty()) {
          return Bad(aat + "/modes", "must be a non-empty array");
        }
        double total = 0.0;
        for (std::size_t m = 0; m < a["modes"].size(); ++m) {
          ModeSpec mode;
          if (Status st =
                  ParseMode(a["modes"][m], aat + "/modes/" + std::to_string(m), true, &mode);
              !st.ok()) {
            return st;
          }
          total += mode.probability;
          spec.modes.push_back(mode);
        }
        if (std::fabs(total - 1.0) > 1e-9)
          return Bad(aat + "/modes", "probabilities must sum to 1");
        if (Status st = ParseNext(a, aat, index, &spec.next); !st.ok()) return st;
        state.approaches.push_back(std::move(spec));
      }
    } else if (s.contains("duration")) {
      if (Status st = ParseMode(s["duration"], at + "/duration", false, &state.duration);
          !st.ok()) {
        return st;
      }
      if (Status st = ParseNext(s, at, index, &state.next); !st.ok()) return st;
    } else {
      return Bad(at, "needs `approaches` (a learning state) or `duration` (a plain state)");
    }
  }
  if (!j.contains("start") || !j["start"].is_string()) return Bad("/start", "must be a string");
  d.start = d.Index(j["start"].get<std::string>());
  if (d.start < 0) return Bad("/start", "names no state of the domain");
  return d;
}

StatusOr<Domain> LoadDomain(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot open domain file " + path);
  std::stringstream buf;
  buf << in.rdbuf();
  StatusOr<Domain> d = ParseDomain(buf.str());
  if (!d.ok()) return InvalidArgumentError(path + ": " + d.status().message());
  return d;
}

std::string BundledDomainPath(std::string_view name) {
  // An installed copy (the container's) names its folder; a build tree uses the source's.
  const char* env = std::getenv("A3P_DOMAINS");
  const std::string dir = env != nullptr && *env != '\0' ? env : A3P_DOMAINS_DIR;
  return dir + "/" + std::string(name) + ".json";
}

}  // namespace a3p::sim
