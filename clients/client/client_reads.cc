// The reads of the typed API: each GETs its route (Client::GetJson) and parses the answer into
// the views of include/a3p/client.h, keeping the body as received in `json`.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "a3p/client.h"

namespace a3p::client {
namespace {

using nlohmann::json;

double Num(const json& j, const char* k) {
  return j.contains(k) && j[k].is_number() ? j[k].get<double>() : 0.0;
}

Figures FiguresOf(const json& j) {
  Figures f;
  f.expected_time = Num(j, "expected_time");
  f.cvar = Num(j, "cvar");
  f.var = Num(j, "var");
  f.outlier_probability = Num(j, "outlier_probability");
  if (j.contains("deadline_probability"))
    f.deadline_probability = j["deadline_probability"].get<double>();
  if (const auto iv = j.find("intervals"); iv != j.end() && iv->is_object()) {
    const auto pair = [&](const char* k) -> std::optional<Interval> {
      const auto p = iv->find(k);
      if (p == iv->end() || !p->is_array() || p->size() != 2) return std::nullopt;
      return Interval{(*p)[0].get<double>(), (*p)[1].get<double>()};
    };
    f.expected_time_interval = pair("expected_time");
    f.var_interval = pair("var");
    f.cvar_interval = pair("cvar");
    f.unknown = iv->value("unknown", "");
  }
  f.extrapolated = j.value("extrapolated", false);
  if (j.contains("largest_observed")) f.largest_observed = j["largest_observed"].get<double>();
  return f;
}

std::map<std::string, std::string> PolicyOf(const json& j) {
  std::map<std::string, std::string> m;
  if (!j.is_object()) return m;
  for (const auto& [k, v] : j.items()) m[k] = v.get<std::string>();
  return m;
}

}  // namespace

StatusOr<TableView> Client::Table(const std::string& robot, const std::string& task) {
  StatusOr<std::string> body = GetJson(TaskPath(robot, task, "/table"));
  if (!body.ok()) return body.status();
  const json j = json::parse(*body, nullptr, false);
  if (!j.is_object()) return InternalError("the daemon's table is not JSON");
  TableView t;
  t.robot = j.value("robot", "");
  t.task = j.value("task", "");
  t.profile = j.value("profile", "");
  t.entries = j.value("entries", 0);
  t.outcomes = j.value("outcomes", 0);
  for (const json& s : j.value("states", json::array())) {
    StateView sv{s.value("state", ""), {}};
    for (const json& a : s.value("approaches", json::array())) {
      PairView p;
      p.approach = a.value("approach", "");
      p.n = a.value("n", 0);
      p.q = a.value("q", 0.0);
      for (const json& m : a.value("modes", json::array())) {
        p.modes.push_back({m.value("mean", 0.0), m.value("sd", 0.0), m.value("probability", 0.0),
                           m.value("n", 0), m.value("outlier", false),
                           m.value("tentative", false)});
      }
      const json next = a.value("next_states", json::object());  // items() must not outlive it
      for (const auto& [k, v] : next.items()) p.next_states[k] = v.get<double>();
      sv.approaches.push_back(std::move(p));
    }
    t.states.push_back(std::move(sv));
  }
  t.json = std::move(body).value();
  return t;
}

StatusOr<Decision> Client::Decide(const std::string& robot, const std::string& task,
                                  const std::string& state, double risk,
                                  std::optional<double> deadline) {
  std::string path = TaskPath(robot, task, "/decision") + "?state=" + UrlEncode(state) +
                     "&risk=" + QueryNumber(risk);
  if (deadline) path += "&deadline=" + QueryNumber(*deadline);
  StatusOr<std::string> body = GetJson(path);
  if (!body.ok()) return body.status();
  const json j = json::parse(*body, nullptr, false);
  Decision d;
  d.state = j.value("state", "");
  d.approach = j.value("approach", "");
  d.explored = j.value("explored", false);
  d.figures = FiguresOf(j);
  for (const json& a : j.value("alternatives", json::array()))
    d.alternatives.emplace_back(a.value("approach", ""), FiguresOf(a));
  d.json = std::move(body).value();
  return d;
}

StatusOr<PolicyAnswer> Client::Policy(const std::string& robot, const std::string& task,
                                      double risk, std::optional<double> deadline) {
  std::string path = TaskPath(robot, task, "/policy") + "?risk=" + QueryNumber(risk);
  if (deadline) path += "&deadline=" + QueryNumber(*deadline);
  StatusOr<std::string> body = GetJson(path);
  if (!body.ok()) return body.status();
  const json j = json::parse(*body, nullptr, false);
  PolicyAnswer p;
  p.risk = j.value("risk", 0.0);
  p.start = j.value("start", "");
  p.method = j.value("method", "");
  p.policy = PolicyOf(j.value("policy", json::object()));
  p.figures = FiguresOf(j);
  p.json = std::move(body).value();
  return p;
}

StatusOr<RiskCurveAnswer> Client::RiskCurve(const std::string& robot, const std::string& task,
                                            int steps) {
  StatusOr<std::string> body =
      GetJson(TaskPath(robot, task, "/risk-curve") + "?steps=" + std::to_string(steps));
  if (!body.ok()) return body.status();
  const json j = json::parse(*body, nullptr, false);
  RiskCurveAnswer c;
  for (const json& p : j.value("points", json::array())) {
    c.points.push_back(
        {p.value("risk", 0.0), PolicyOf(p.value("policy", json::object())), FiguresOf(p)});
  }
  for (const json& s : j.value("switch_points", json::array())) {
    c.switch_points.push_back({s.value("risk", 0.0), PolicyOf(s.value("from", json::object())),
                               PolicyOf(s.value("to", json::object()))});
  }
  c.json = std::move(body).value();
  return c;
}

StatusOr<ExploreAnswer> Client::Explore(const std::string& robot, const std::string& task,
                                        const std::string& state,
                                        const std::vector<std::string>& approaches,
                                        std::optional<std::pair<double, double>> uniforms,
                                        std::optional<double> risk) {
  std::string path = TaskPath(robot, task, "/explore") + "?state=" + UrlEncode(state);
  if (!approaches.empty()) {
    std::string list;
    for (const std::string& a : approaches) list += (list.empty() ? "" : ",") + a;
    path += "&approaches=" + UrlEncode(list);
  }
  if (risk) path += "&greedy=risk&risk=" + QueryNumber(*risk);
  if (uniforms) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "&u1=%.17g&u2=%.17g", uniforms->first, uniforms->second);
    path += buf;
  }
  StatusOr<std::string> body = GetJson(path);
  if (!body.ok()) return body.status();
  const json j = json::parse(*body, nullptr, false);
  return ExploreAnswer{j.value("approach", ""), j.value("greedy", ""), j.value("explored", false)};
}

}  // namespace a3p::client
