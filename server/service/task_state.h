// TaskState: one (robot, task) in the daemon's memory: what its outcome log left behind when
// applied (TaskMemory: the table, open episodes, history, log position), its definition and
// the report-id hashes of its log.
//
// Thread safety: TaskState::mu guards every member but id, robot and task, which never change.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/episode.h"
#include "core/table.h"
#include "server/service/history.h"
#include "server/service/id_set.h"
#include "server/service/types.h"
#include "storage/huge_pages.h"
#include "storage/store.h"

namespace a3p::server {

// The part of a task's memory that applying log rows changes. Movable, and cloned by an import,
// which applies its rows to a staged copy and swaps it in after the commit.
struct TaskMemory {
  std::unique_ptr<core::Table> table;
  std::map<std::string, core::EpisodeAccumulator> episodes;  // open episodes
  History history;
  std::int64_t applied_upto = 0;    // last log id applied
  std::int64_t log_rows = 0;        // rows of the log applied (steps, plain ones included)
  std::int64_t since_snapshot = 0;  // rows applied since the last snapshot
  // Log rows up to this id may be gone (--log-retention: docs/ops.md, "Log retention"); 0: the
  // whole log is there. A rebuild of such a task starts from its snapshot.
  std::int64_t compacted_upto = 0;

  TaskMemory Clone() const;
};

struct TaskState : TaskMemory {
  mutable std::mutex mu;
  std::int64_t id = 0;
  std::string robot;
  std::string task;
  std::int64_t created_ms = 0;
  std::optional<TaskDefinition> definition;
  IdSet ids;  // the report keys of the log (those of the retention window, at least)
  // ... of rows since the last snapshot (an import's: millions, so in huge pages as `ids`)
  std::vector<storage::ReportEntry, storage::HugePageAllocator<storage::ReportEntry>> new_ids;
  std::size_t stored_ids = 0;  // entries in the store's report keys (Ledger::Snapshot compacts)
  // new_ids was given up (it outgrew what `ids` holds: a long replay, a window that forgot):
  // the next snapshot writes `ids` whole instead.
  bool ids_rewrite = false;
  // Changes whenever the task's memory does (unique across tasks and their re-creations): what
  // answer caches key on. A history point's policies, filled in by the background search, change
  // only `history_version` (drawn from the same counter), so that the answers that do not show
  // the history (table, policy, risk curve, ...) stay cached while the search goes on.
  std::uint64_t version = 0;
  std::uint64_t history_version = 0;
  // Deleted: a write that still holds this state goes to the task's current one (the writer
  // looks it up again), never to this orphan. Guarded by the service's store lock, not mu.
  bool retired = false;
};

// The definition's start state when the table has it (else the model finds the start itself).
std::optional<std::string> StartOf(const TaskState& t);

// A fresh, empty task state for a stored task (its profile's empty table).
std::unique_ptr<TaskState> NewTaskState(const storage::TaskRecord& rec);

// The log row of a validated step, as the writer will append it.
storage::LogRow ToLogRow(StepIn step, std::int64_t task_id, std::int64_t received_ms);

core::Profile ProfileOf(std::string_view name);

// The kind of a stored event that records a new definition (not a table event).
inline constexpr std::string_view kDefinitionEvent = "definition";

// The table event a stored event record describes.
core::Event EventOf(const storage::EventRecord& r);

// The approaches to weigh in `state`: those the table has seen, then those the definition
// declares (in its order), each once.
std::vector<std::string> CandidateApproaches(const core::Table& table,
                                             const std::optional<TaskDefinition>& definition,
                                             const std::string& state);

}  // namespace a3p::server
