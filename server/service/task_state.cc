#include "server/service/task_state.h"

#include <algorithm>

#include "server/service/definition_codec.h"

namespace a3p::server {

TaskMemory TaskMemory::Clone() const {
  TaskMemory m;
  m.table = std::make_unique<core::Table>(*table);
  m.episodes = episodes;
  m.history = history;
  m.applied_upto = applied_upto;
  m.log_rows = log_rows;
  m.since_snapshot = since_snapshot;
  m.compacted_upto = compacted_upto;
  return m;
}

core::Profile ProfileOf(std::string_view name) {
  return core::ParseProfile(name).value_or(core::Profile::kRobust);
}

core::Event EventOf(const storage::EventRecord& r) {
  core::Event e{core::ParseEventKind(r.kind).value_or(core::EventKind::kModeCreated),
                r.state,
                r.approach,
                r.mean,
                r.entries,
                std::nullopt};
  core::DriftInfo d;
  core::ByteReader reader(r.detail);
  if (!r.detail.empty() && core::DecodeDriftInfo(reader, &d)) e.drift = d;
  return e;
}

std::optional<std::string> StartOf(const TaskState& t) {
  if (t.definition && t.definition->start && t.table->states().contains(*t.definition->start))
    return t.definition->start;
  return std::nullopt;
}

std::unique_ptr<TaskState> NewTaskState(const storage::TaskRecord& rec) {
  auto t = std::make_unique<TaskState>();
  t->id = rec.id;
  t->robot = rec.robot;
  t->task = rec.task;
  t->created_ms = rec.created_ms;
  core::TableOptions options;
  if (rec.definition) {
    // An unreadable definition is reported by Service::LoadTask; here it means the defaults.
    if (StatusOr<TaskDefinition> def = DecodeStoredDefinition(*rec.definition); def.ok())
      options = def->TableOptions();
  }
  t->table = std::make_unique<core::Table>(ProfileOf(rec.profile), options);
  return t;
}

storage::LogRow ToLogRow(StepIn s, std::int64_t task_id, std::int64_t received_ms) {
  storage::LogRow r;
  r.task_id = task_id;
  r.state = std::move(s.state);
  r.approach = std::move(s.approach);
  r.duration = s.duration;
  r.episode = std::move(s.episode);
  r.next_state = std::move(s.next_state);
  r.end = s.end;
  if (s.report_id) r.report_key = storage::KeyOfReportId(*s.report_id);
  r.report_id = std::move(s.report_id);
  r.at = std::move(s.at);
  r.received_ms = received_ms;
  return r;
}

std::vector<std::string> CandidateApproaches(const core::Table& table,
                                             const std::optional<TaskDefinition>& definition,
                                             const std::string& state) {
  std::vector<std::string> names;
  if (const auto it = table.states().find(state); it != table.states().end()) {
    for (const auto& [a, pair] : it->second) names.push_back(a);
  }
  if (definition) {
    for (const StateDefinition& sd : definition->states) {
      if (sd.state != state) continue;
      for (const std::string& a : sd.approaches) {
        if (std::find(names.begin(), names.end(), a) == names.end()) names.push_back(a);
      }
    }
  }
  return names;
}

}  // namespace a3p::server
