// A cluster's fleet-wide reads: the other nodes' parts read back, merged, and the answer's
// "cluster" member (docs/api.md, "A cluster's fleet-wide reads").
#include <algorithm>
#include <map>
#include <tuple>

#include "server/service/validate.h"
#include "server/wire/wire.h"
#include "server/wire/wire_parts.h"

namespace a3p::server::wire {
namespace {

using parts::ojson;

// A node's part, parsed; null when it is not a JSON object.
ojson ParseObject(std::string_view body) {
  ojson j = ojson::parse(body, nullptr, /*allow_exceptions=*/false);
  return j.is_object() ? j : ojson();
}

std::int64_t IntOr(const ojson& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number_integer() ? it->get<std::int64_t>() : -1;
}

}  // namespace

StatusOr<std::vector<TaskSummary>> DecodeTaskSummaries(std::string_view body, const char* member) {
  const ojson j = ParseObject(body);
  const auto list = j.is_object() ? j.find(member) : j.end();
  if (!j.is_object() || list == j.end() || !list->is_array()) {
    return InvalidArgumentError(std::string("the answer has no list '") + member + "'");
  }
  std::vector<TaskSummary> out;
  out.reserve(list->size());
  for (const ojson& row : *list) {
    TaskSummary s;
    const auto text = [&](const char* key, std::string* to) {
      const auto it = row.find(key);
      if (it == row.end() || !it->is_string()) return false;
      *to = it->get<std::string>();
      return true;
    };
    std::string created, last;
    if (!row.is_object() || !text("robot", &s.robot) || !text("task", &s.task) ||
        !text("profile", &s.profile) || !text("created_at", &created) || !text("last_at", &last)) {
      return InvalidArgumentError("a task of the answer lacks its names or times");
    }
    s.outcomes = IntOr(row, "outcomes");
    s.entries = IntOr(row, "entries");
    s.states = IntOr(row, "states");
    s.drift_events = IntOr(row, "drift_events");
    const std::optional<std::int64_t> created_ms = TimestampMs(created);
    const std::optional<std::int64_t> last_ms = TimestampMs(last);
    if (s.outcomes < 0 || s.entries < 0 || s.states < 0 || s.drift_events < 0 || !created_ms ||
        !last_ms) {
      return InvalidArgumentError("a task of the answer has a count or a time that is not one");
    }
    s.created_ms = *created_ms;
    s.last_ms = *last_ms;
    out.push_back(std::move(s));
  }
  return out;
}

bool IsFleetPart(std::string_view body) {
  const ojson j = ParseObject(body);
  return j.is_object() && j.contains("robots") && j["robots"].is_array() &&
         j.contains("complete") && j["complete"].is_boolean();
}

MergedFleet MergeFleet(std::string_view own, const std::vector<std::string>& others,
                       std::size_t limit, bool all_answered) {
  ojson merged = ParseObject(own);
  if (merged.is_null()) return {std::string(own), false, 0};
  bool complete = all_answered && merged.value("complete", false);
  // One row per robot: two during a handover, the one that saw more outcomes.
  std::map<std::string, ojson> rows;
  const auto take = [&](ojson& part) {
    auto list = part.find("robots");
    if (list == part.end() || !list->is_array()) return;
    for (ojson& row : *list) {
      if (!row.is_object() || !row.contains("robot") || !row["robot"].is_string()) continue;
      const std::string robot = row["robot"].get<std::string>();
      const auto it = rows.find(robot);
      if (it == rows.end() || IntOr(row, "outcomes") > IntOr(it->second, "outcomes")) {
        rows[robot] = std::move(row);
      }
    }
  };
  bool more = merged.contains("next_cursor");
  take(merged);
  for (const std::string& body : others) {
    ojson part = ParseObject(body);
    if (part.is_null()) continue;
    complete = complete && part.value("complete", false);
    more = more || part.contains("next_cursor");
    take(part);
  }
  ojson list = ojson::array();
  std::string last;
  for (auto& [robot, row] : rows) {
    if (list.size() == limit) {
      more = true;
      break;
    }
    last = robot;
    list.push_back(std::move(row));
  }
  const std::size_t listed = list.size();
  merged["complete"] = complete;
  merged["robots"] = std::move(list);
  merged.erase("next_cursor");
  if (more && !last.empty()) merged["next_cursor"] = last;
  return {merged.dump(), complete, listed};
}

void AddCluster(std::string* body, const ClusterReport& c) {
  if (body->empty() || body->back() != '}') return;
  ojson missing = ojson::array();
  for (const ClusterReport::Missing& m : c.missing) {
    missing.push_back({{"node", m.node}, {"url", m.url}, {"why", m.why}});
  }
  const ojson j = {
      {"node", c.node},
      {"nodes", c.nodes},
      {"answered", c.nodes - static_cast<std::int64_t>(c.missing.size())},
      {"missing", std::move(missing)},
      {"unloaded", c.unloaded},
      {"membership_age_s", c.membership_age_s ? ojson(*c.membership_age_s) : ojson(nullptr)}};
  body->pop_back();
  if (body->size() > 1) *body += ',';
  *body += "\"cluster\":" + j.dump() + "}";
}

}  // namespace a3p::server::wire
