#include "server/service/ledger.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "server/service/snapshot.h"
#include "server/service/validate.h"

namespace a3p::server {

using storage::EventRecord;
using storage::LogRow;

Ledger::Ledger(std::unique_ptr<storage::Store> store, const ServiceOptions& options)
    : store_(std::move(store)),
      options_(options),
      history_worker_(
          [this] { return All(); }, [this] { return NextVersion(); },
          [this](TaskState& t) {
            std::lock_guard<std::mutex> l(t.mu);
            changes_.Publish({0, Change::Kind::kHistory, t.robot, t.task, options_.clock(),
                              t.table->outcomes(), t.table->entries(), std::nullopt, ""});
          }) {}

// ---------------------------------------------------------------------------------------------
// Which state is current for a task

std::shared_ptr<TaskState> Ledger::Find(const std::string& robot, const std::string& task) const {
  std::shared_lock<std::shared_mutex> l(tasks_mu_);
  const auto it = tasks_.find({robot, task});
  return it == tasks_.end() ? nullptr : it->second;
}

StatusOr<std::shared_ptr<TaskState>> Ledger::FindOrCreate(const std::string& robot,
                                                          const std::string& task) {
  if (auto t = Find(robot, task)) return t;
  RETURN_IF_ERROR(RoomForTask(robot));
  ASSIGN_OR_RETURN(const storage::TaskRecord rec,
                   store_->EnsureTask(robot, task, "robust", options_.clock()));
  std::shared_ptr<TaskState> t = NewTaskState(rec);
  t->version = NextVersion();
  Publish(t);
  return t;
}

Status Ledger::RoomForTask(const std::string& robot) const {
  std::shared_lock<std::shared_mutex> rl(tasks_mu_);
  std::size_t n = 0;
  for (auto it = tasks_.lower_bound({robot, ""}); it != tasks_.end() && it->first.first == robot;
       ++it) {
    ++n;
  }
  rl.unlock();
  if (shared_) {
    ASSIGN_OR_RETURN(const std::int64_t stored, store_->CountTasks(robot));
    n = std::max(n, static_cast<std::size_t>(std::max<std::int64_t>(stored, 0)));
  }
  if (n < options_.max_tasks_per_robot) return OkStatus();
  return FailedPreconditionError("robot '" + robot + "' has " + std::to_string(n) +
                                 " tasks, the most a robot may have (--max-tasks-per-robot)");
}

void Ledger::Publish(std::shared_ptr<TaskState> t) {
  std::unique_lock<std::shared_mutex> wl(tasks_mu_);
  auto key = std::make_pair(t->robot, t->task);
  tasks_[std::move(key)] = std::move(t);
  wl.unlock();
  history_worker_.Poke();  // a rebuilt state may have points to search
}

void Ledger::Remove(const std::string& robot, const std::string& task) {
  std::unique_lock<std::shared_mutex> wl(tasks_mu_);
  tasks_.erase({robot, task});
}

std::vector<std::shared_ptr<TaskState>> Ledger::All(const std::optional<std::string>& robot) const {
  std::vector<std::shared_ptr<TaskState>> all;
  std::shared_lock<std::shared_mutex> rl(tasks_mu_);
  for (const auto& [k, t] : tasks_) {
    if (!robot || k.first == *robot) all.push_back(t);
  }
  return all;
}

// ---------------------------------------------------------------------------------------------
// Applying the log

IdSet::Found Ledger::NoteReportId(TaskState& t, const LogRow& row) const {
  if (!row.report_id) return IdSet::Found::kNo;
  const storage::ReportEntry e = storage::EntryOf(row);
  const IdSet::Found f = t.ids.Insert(e, options_.report_id_window_s, NowS());
  if (f != IdSet::Found::kNo) return f;
  if (t.ids_rewrite) return f;
  t.new_ids.push_back(e);
  // Kept for the next snapshot, but never more than twice what the set holds: the first start
  // after a migration replays the whole log, and a window forgets ids.
  if (t.new_ids.size() > 2 * t.ids.size() + 4096) {
    t.new_ids = decltype(t.new_ids)();  // its memory given back, not only its size
    t.ids_rewrite = true;
  }
  return f;
}

void Ledger::ApplyStep(TaskState& t, const LogRow& row, std::vector<EventRecord>* events) {
  std::vector<core::Event> evs;
  if (row.episode) {
    auto it = t.episodes.find(*row.episode);
    if (it == t.episodes.end()) {
      if (t.episodes.size() >= options_.max_open_episodes) t.episodes.erase(t.episodes.begin());
      it = t.episodes.emplace(*row.episode, core::EpisodeAccumulator()).first;
    }
    const core::Step step{row.state, row.approach, row.duration, row.end};
    for (const core::Outcome& o : it->second.Push(step)) {
      t.table->Apply(o, &evs);
      t.history.AddDuration(o.state, o.approach, o.duration);
    }
    if (row.end) t.episodes.erase(it);
  } else if (row.approach) {
    t.table->Apply({row.state, *row.approach, row.duration, row.next_state, row.end}, &evs);
    t.history.AddDuration(row.state, *row.approach, row.duration);
  }
  t.applied_upto = row.id;
  t.version = NextVersion();
  ++t.log_rows;
  ++t.since_snapshot;
  // History is dated by when the step happened (the row's `at`), arrival beside it: a month of
  // imported logs, or a queue flushed after an outage, is not one instant.
  const std::int64_t at_ms =
      row.at ? TimestampMs(*row.at).value_or(row.received_ms) : row.received_ms;
  t.history.Record(*t.table, StartOf(t), at_ms, row.received_ms, row.id);
  if (!t.history.points().empty() && t.history.points().back().log_id == row.id &&
      t.history.points().back().pending) {
    history_worker_.Poke();
  }
  for (core::Event& e : evs) {
    if (events != nullptr) {
      std::string detail;
      if (e.drift) {
        core::ByteWriter w(&detail);
        core::EncodeDriftInfo(*e.drift, w);
      }
      events->push_back({t.id, row.id, at_ms, std::string(core::EventKindName(e.kind)), e.state,
                         e.approach, e.mean, e.entries, std::move(detail)});
    }
    if (e.kind == core::EventKind::kDrift) {
      std::lock_guard<std::mutex> sl(stats_mu_);
      ++stats_.drift_events;
    }
    t.history.AddEvent({at_ms, row.id, std::move(e)});
  }
}

void Ledger::PublishOutcomes(const TaskState& t, const std::vector<EventRecord>& events,
                             std::size_t from) {
  const std::int64_t at = t.history.last_at_ms();
  for (std::size_t e = from; e < events.size(); ++e) {
    changes_.Publish({0, Change::Kind::kTableEvent, t.robot, t.task, events[e].at_ms,
                      t.table->outcomes(), t.table->entries(), EventOf(events[e]), ""});
  }
  changes_.Publish({0, Change::Kind::kOutcomes, t.robot, t.task, at, t.table->outcomes(),
                    t.table->entries(), std::nullopt, ""});
  // An import's staged history is current only now.
  if (t.history.PendingCount() > 0) history_worker_.Poke();
}

// ---------------------------------------------------------------------------------------------
// Derived data

Status Ledger::Snapshot(TaskState& t) {
  if (t.since_snapshot == 0) return OkStatus();
  // With a log retention, the rows the snapshot covers that are older than it go in the same
  // transaction: the log is never shorter than what its snapshot says (docs/ops.md).
  const bool compact = options_.log_retention_s > 0;
  const std::int64_t compacted_before = t.compacted_upto;
  if (compact) {
    RETURN_IF_ERROR(store_->Begin());
    const std::int64_t before_ms = options_.clock() - std::int64_t{options_.log_retention_s} * 1000;
    const StatusOr<std::int64_t> upto =
        store_->DropLogPrefix(t.id, t.compacted_upto, t.applied_upto, before_ms);
    if (!upto.ok()) {
      store_->Rollback();
      return upto.status();
    }
    t.compacted_upto = *upto;
  }
  const storage::SnapshotRecord snap{t.id, t.applied_upto, EncodeSnapshot(t)};
  // The stored keys grow with the log; once they are twice what the memory still remembers (the
  // window forgot the rest), they are replaced by it, so a start reads the window, not the log.
  const bool replace = t.ids_rewrite || t.stored_ids + t.new_ids.size() > 2 * t.ids.size() + 4096;
  decltype(t.new_ids) all;  // as large, in huge pages too
  if (replace) {
    all.reserve(t.ids.size());
    t.ids.ForEach([&](const storage::ReportEntry& e) { all.push_back(e); });
  }
  Status s = store_->PutSnapshot(snap, replace ? all : t.new_ids, replace);
  if (compact) {
    if (s.ok()) {
      s = store_->Commit();
      StopIfUnknown(s);
    }
    if (!s.ok()) store_->Rollback();
  }
  if (!s.ok()) {
    t.compacted_upto = compacted_before;
    return s;
  }
  t.stored_ids = replace ? all.size() : t.stored_ids + t.new_ids.size();
  t.ids_rewrite = false;
  // A first import's keys are megabytes, in huge pages: given back, not kept for the next ones.
  if (t.new_ids.capacity() > 65536) {
    t.new_ids = decltype(t.new_ids)();
  } else {
    t.new_ids.clear();
  }
  t.since_snapshot = 0;
  return OkStatus();
}

void Ledger::SnapshotIfDue(TaskState& t) {
  if (t.since_snapshot < options_.snapshot_every) return;
  if (Status s = Snapshot(t); !s.ok()) {
    std::fprintf(stderr, "a3pd: snapshot of task %s/%s failed (retried later): %s\n",
                 t.robot.c_str(), t.task.c_str(), s.ToString().c_str());
    std::lock_guard<std::mutex> sl(stats_mu_);
    ++stats_.snapshot_failures;
  }
}

void Ledger::StopIfUnknown(const Status& commit) {
  if (commit.code() != StatusCode::kDataLoss) return;
  std::fprintf(stderr,
               "a3pd: stopping: %s; a restart rebuilds the tables from the log (docs/ops.md, "
               "\"Storage engines\")\n",
               commit.message().c_str());
  std::fflush(stderr);
  std::_Exit(75);  // EX_TEMPFAIL: a supervisor starts it again
}

void Ledger::StoreEvents(const std::vector<EventRecord>& events) {
  if (events.empty() || !store_->Begin().ok()) return;
  if (store_->InsertEvents(events).ok()) {
    (void)store_->Commit();
  } else {
    store_->Rollback();
  }
}

// ---------------------------------------------------------------------------------------------
// Counters

void Ledger::CountCommit(std::size_t rows, double seconds) {
  std::lock_guard<std::mutex> sl(stats_mu_);
  stats_.steps_logged += static_cast<std::int64_t>(rows);
  ++stats_.commits;
  if (stats_.commit_seconds.size() < 100000) {  // drained by every scrape
    stats_.commit_seconds.push_back(seconds);
    stats_.group_rows.push_back(static_cast<double>(rows));
  }
}

WriteStats Ledger::TakeStats() {
  std::lock_guard<std::mutex> l(stats_mu_);
  WriteStats out = stats_;
  out.store = store_->counters();  // atomics: no store lock needed
  stats_.commit_seconds.clear();
  stats_.group_rows.clear();
  return out;
}

}  // namespace a3p::server
