// Service start-up, rebuild and snapshots (the contract is in server/service/service.h).
#include <algorithm>

#include "server/service/definition_codec.h"
#include "server/service/service.h"
#include "server/service/snapshot.h"

namespace a3p::server {

using storage::EventRecord;
using storage::LogRow;

Status Service::Load() {
  std::lock_guard<std::mutex> l(ledger_.mu());
  ASSIGN_OR_RETURN(const std::vector<storage::TaskRecord> recs, ledger_.store().Tasks());
  for (const storage::TaskRecord& rec : recs) RETURN_IF_ERROR(LoadTask(rec, /*rebuild=*/false));
  return OkStatus();
}

Status Service::LoadTask(const storage::TaskRecord& rec, bool rebuild) {
  std::shared_ptr<TaskState> t = ledger_.Find(rec.robot, rec.task);
  if (!t) t = NewTaskState(rec);
  std::lock_guard<std::mutex> tl(t->mu);
  {
    // Start from nothing: the memory is what the snapshot and the log say.
    std::unique_ptr<TaskState> fresh = NewTaskState(rec);
    static_cast<TaskMemory&>(*t) = std::move(static_cast<TaskMemory&>(*fresh));
  }
  t->created_ms = rec.created_ms;
  t->definition.reset();
  if (rec.definition) {
    StatusOr<TaskDefinition> def = DecodeStoredDefinition(*rec.definition);
    if (!def.ok())
      return DataLossError("task " + rec.robot + "/" + rec.task + ": " + def.status().message());
    t->definition = std::move(def).value();
  }
  t->ids = IdSet();
  t->new_ids.clear();
  t->stored_ids = 0;
  t->ids_rewrite = false;
  ASSIGN_OR_RETURN(const std::optional<storage::SnapshotRecord> snap,
                   ledger_.store().GetSnapshot(t->id));
  const std::int64_t compacted =
      std::max(rec.compacted_upto, snap ? SnapshotCompactedUpto(snap->data) : 0);
  if (compacted > 0 && !snap) {
    return DataLossError("task " + rec.robot + "/" + rec.task +
                         ": its log was compacted up to row " + std::to_string(compacted) +
                         " (--log-retention) and its snapshot, which holds what those rows "
                         "taught, is gone; restore a backup (docs/ops.md, \"Log retention\")");
  }
  // A compacted log cannot make the rows it dropped again: its rebuild starts from the snapshot
  // (the derived data past it is made again, and the snapshot written anew).
  const bool from_snapshot = rebuild && compacted > 0;
  if (from_snapshot) rebuild = false;
  if (rebuild) {
    RETURN_IF_ERROR(ledger_.store().ClearDerived(t->id));
  } else if (snap) {
    const Status s = DecodeSnapshot(snap->data, t.get());
    if (s.code() == StatusCode::kFailedPrecondition && compacted > 0) {
      return DataLossError("task " + rec.robot + "/" + rec.task + ": " + s.message() +
                           ", and its log was compacted up to row " + std::to_string(compacted) +
                           " (--log-retention), so this a3pd cannot rebuild it: run the version "
                           "that wrote it (docs/ops.md, \"Log retention\")");
    }
    if (s.code() == StatusCode::kFailedPrecondition) {
      // A snapshot written by another version of a3p: rebuild this task from its log.
      std::fprintf(stderr, "a3pd: task %s/%s: %s; rebuilding it from its log\n", rec.robot.c_str(),
                   rec.task.c_str(), s.message().c_str());
      std::unique_ptr<TaskState> fresh = NewTaskState(rec);
      static_cast<TaskMemory&>(*t) = std::move(static_cast<TaskMemory&>(*fresh));
      rebuild = true;
      RETURN_IF_ERROR(ledger_.store().ClearDerived(t->id));
    } else {
      RETURN_IF_ERROR(s);
      if (snap->upto != t->applied_upto) return DataLossError("snapshot position mismatch");
      t->compacted_upto = compacted;
    }
  }
  if (!rebuild) {
    const std::uint32_t window = ledger_.options().report_id_window_s;
    const std::uint32_t now_s = ledger_.NowS();
    RETURN_IF_ERROR(
        ledger_.store().ScanReportKeys(t->id, [&](std::span<const storage::ReportEntry> c) {
          for (const storage::ReportEntry& e : c) t->ids.Insert(e, window, now_s);
          t->stored_ids += c.size();
        }));
    RETURN_IF_ERROR(ledger_.store().DeleteEventsAfter(t->id, t->applied_upto));
  }
  // The stored events up to the memory's position go into its history now; the later ones (only
  // definitions are left past it) as the replay passes them, so the history stays in log order.
  ASSIGN_OR_RETURN(std::vector<EventRecord> events,
                   ledger_.store().Events(t->id, History::kMaxEvents));
  // Stored in the order they were written: a rebuild writes the table events again after the
  // definitions it kept. In log order; a definition made after row L comes after row L's events.
  std::stable_sort(events.begin(), events.end(), [](const EventRecord& a, const EventRecord& b) {
    return std::make_pair(a.log_id, a.kind == kDefinitionEvent) <
           std::make_pair(b.log_id, b.kind == kDefinitionEvent);
  });
  std::vector<EventRecord> later;
  for (const EventRecord& e : events) {
    if (e.log_id > t->applied_upto) {
      later.push_back(e);
    } else {
      t->history.AddEvent({e.at_ms, e.log_id, EventOf(e), e.kind == kDefinitionEvent});
    }
  }
  RETURN_IF_ERROR(ReplayLog(*t, t->applied_upto, later));
  t->version = ledger_.NextVersion();
  if (rebuild || from_snapshot) {
    t->since_snapshot = std::max<std::int64_t>(t->since_snapshot, 1);
    RETURN_IF_ERROR(ledger_.Snapshot(*t));
  } else {
    ledger_.SnapshotIfDue(*t);  // a long tail (a migration drops the snapshots) is read once
  }
  ledger_.Publish(t);
  return OkStatus();
}

Status Service::ReplayLog(TaskState& t, std::int64_t after,
                          const std::vector<EventRecord>& stored) {
  std::vector<EventRecord> events;
  std::size_t next = 0;  // of `stored`: an event recorded after log id L goes before row L + 1
  auto place = [&](std::int64_t before_id) {
    for (; next < stored.size() && stored[next].log_id < before_id; ++next) {
      const EventRecord& e = stored[next];
      t.history.AddEvent({e.at_ms, e.log_id, EventOf(e), e.kind == kDefinitionEvent});
    }
  };
  Status s = ledger_.store().ScanOutcomes(t.id, after, [&](const LogRow& row) {
    place(row.id);
    ledger_.ApplyRow(t, row, &events);
    return true;
  });
  RETURN_IF_ERROR(s);
  place(std::numeric_limits<std::int64_t>::max());
  if (events.empty()) return OkStatus();
  RETURN_IF_ERROR(ledger_.store().Begin());
  if (Status e = ledger_.store().InsertEvents(events); !e.ok()) {
    ledger_.store().Rollback();
    return e;
  }
  return ledger_.store().Commit();
}

Status Service::Rebuild() {
  if (own_) {
    return FailedPreconditionError(
        "a rebuild rewrites every task's derived data, which the cluster's nodes hold each for "
        "their own tasks: run it on a daemon alone (without --node), with the cluster stopped");
  }
  std::lock_guard<std::mutex> l(ledger_.mu());
  ASSIGN_OR_RETURN(const std::vector<storage::TaskRecord> recs, ledger_.store().Tasks());
  for (const storage::TaskRecord& rec : recs) RETURN_IF_ERROR(LoadTask(rec, /*rebuild=*/true));
  return OkStatus();
}

Status Service::SnapshotAll() {
  std::lock_guard<std::mutex> l(ledger_.mu());
  for (const auto& t : ledger_.All()) {
    if (!Writable(*t)) continue;  // another node's task: its snapshots are that node's
    std::lock_guard<std::mutex> tl(t->mu);
    if (Status s = ledger_.Snapshot(*t); !s.ok()) return s;
  }
  return OkStatus();
}

}  // namespace a3p::server
