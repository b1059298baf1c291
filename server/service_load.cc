// Service start-up, rebuild and snapshots (the contract is in server/service.h).
#include <algorithm>

#include "server/service.h"
#include "server/snapshot.h"
#include "server/wire.h"

namespace a3p::server {

using storage::EventRecord;
using storage::LogRow;

Status Service::Load() {
  std::lock_guard<std::mutex> l(store_mu_);
  ASSIGN_OR_RETURN(const std::vector<storage::TaskRecord> recs, store_->Tasks());
  for (const storage::TaskRecord& rec : recs) RETURN_IF_ERROR(LoadTask(rec, /*rebuild=*/false));
  return OkStatus();
}

// REQUIRES: store_mu_ held.
Status Service::LoadTask(const storage::TaskRecord& rec, bool rebuild) {
  std::shared_ptr<TaskState> t = Find(rec.robot, rec.task);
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
    StatusOr<TaskDefinition> def = wire::ParseStoredDefinition(*rec.definition);
    if (!def.ok())
      return DataLossError("task " + rec.robot + "/" + rec.task + ": " + def.status().message());
    t->definition = std::move(def).value();
  }
  t->ids = IdSet();
  t->new_ids.clear();
  if (rebuild) {
    RETURN_IF_ERROR(store_->ClearDerived(t->id));
  } else {
    ASSIGN_OR_RETURN(const std::optional<storage::SnapshotRecord> snap, store_->GetSnapshot(t->id));
    if (snap) {
      const Status s = DecodeSnapshot(snap->data, t.get());
      if (s.code() == StatusCode::kFailedPrecondition) {
        // A snapshot written by another version of a3p: rebuild this task from its log.
        std::fprintf(stderr, "a3pd: task %s/%s: %s; rebuilding it from its log\n",
                     rec.robot.c_str(), rec.task.c_str(), s.message().c_str());
        std::unique_ptr<TaskState> fresh = NewTaskState(rec);
        static_cast<TaskMemory&>(*t) = std::move(static_cast<TaskMemory&>(*fresh));
        rebuild = true;
        RETURN_IF_ERROR(store_->ClearDerived(t->id));
      } else {
        RETURN_IF_ERROR(s);
        if (snap->upto != t->applied_upto) return DataLossError("snapshot position mismatch");
      }
    }
  }
  if (!rebuild) {
    RETURN_IF_ERROR(store_->ScanReportHashes(t->id, [&](std::span<const std::uint64_t> c) {
      for (std::uint64_t h : c) t->ids.Insert(h);
    }));
    RETURN_IF_ERROR(store_->DeleteEventsAfter(t->id, t->applied_upto));
    ASSIGN_OR_RETURN(const std::vector<EventRecord> events,
                     store_->Events(t->id, History::kMaxEvents));
    for (const EventRecord& e : events)
      t->history.AddEvent({e.at_ms, e.log_id, EventOf(e), e.kind == kDefinitionEvent});
  }
  RETURN_IF_ERROR(ReplayLog(*t, t->applied_upto));
  t->version = next_version_++;
  if (rebuild) {
    t->since_snapshot = std::max<std::int64_t>(t->since_snapshot, 1);
    RETURN_IF_ERROR(Snapshot(*t));
  }
  Publish(t);
  return OkStatus();
}

// REQUIRES: store_mu_ and t.mu held.
Status Service::ReplayLog(TaskState& t, std::int64_t after) {
  std::vector<EventRecord> events;
  Status s = store_->ScanOutcomes(t.id, after, [&](const LogRow& row) {
    ApplyRow(t, row, &events);
    return true;
  });
  RETURN_IF_ERROR(s);
  if (events.empty()) return OkStatus();
  RETURN_IF_ERROR(store_->Begin());
  if (Status e = store_->InsertEvents(events); !e.ok()) {
    store_->Rollback();
    return e;
  }
  return store_->Commit();
}

Status Service::Rebuild() {
  std::lock_guard<std::mutex> l(store_mu_);
  ASSIGN_OR_RETURN(const std::vector<storage::TaskRecord> recs, store_->Tasks());
  for (const storage::TaskRecord& rec : recs) RETURN_IF_ERROR(LoadTask(rec, /*rebuild=*/true));
  return OkStatus();
}

// REQUIRES: store_mu_ and t.mu held.
Status Service::Snapshot(TaskState& t) {
  if (t.since_snapshot == 0) return OkStatus();
  const storage::SnapshotRecord snap{t.id, t.applied_upto, EncodeSnapshot(t)};
  RETURN_IF_ERROR(store_->PutSnapshot(snap, t.new_ids));
  t.new_ids.clear();
  t.since_snapshot = 0;
  return OkStatus();
}

void Service::SnapshotIfDue(TaskState& t) {
  if (t.since_snapshot < options_.snapshot_every) return;
  if (Status s = Snapshot(t); !s.ok()) {
    std::fprintf(stderr, "a3pd: snapshot of task %s/%s failed (retried later): %s\n",
                 t.robot.c_str(), t.task.c_str(), s.ToString().c_str());
    std::lock_guard<std::mutex> sl(stats_mu_);
    ++stats_.snapshot_failures;
  }
}

void Service::StoreEvents(const std::vector<EventRecord>& events) {
  if (events.empty() || !store_->Begin().ok()) return;
  if (store_->InsertEvents(events).ok()) {
    (void)store_->Commit();
  } else {
    store_->Rollback();
  }
}

Status Service::SnapshotAll() {
  std::lock_guard<std::mutex> l(store_mu_);
  std::vector<std::shared_ptr<TaskState>> all;
  {
    std::shared_lock<std::shared_mutex> rl(tasks_mu_);
    for (const auto& [k, t] : tasks_) all.push_back(t);
  }
  for (const auto& t : all) {
    std::lock_guard<std::mutex> tl(t->mu);
    if (Status s = Snapshot(*t); !s.ok()) return s;
  }
  return OkStatus();
}

}  // namespace a3p::server
