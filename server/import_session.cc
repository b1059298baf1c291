#include "server/import_session.h"

#include <chrono>

#include "server/service.h"

namespace a3p::server {

ImportSession::ImportSession(Service* s) : service_(s) {}

Status ImportSession::Add(const ImportRow& row) { return spool_.Append(row); }

StatusOr<ImportSession::Task*> ImportSession::TaskOf(const std::string& robot,
                                                     const std::string& task) {
  // Rows come in runs of one task: look the task up only when it changes.
  if (last_ != nullptr && last_->staged->robot == robot && last_->staged->task == task) {
    return last_;
  }
  auto key = std::make_pair(robot, task);
  auto it = tasks_.find(key);
  if (it == tasks_.end()) {
    Service& s = *service_;
    if (!s.Find(robot, task)) RETURN_IF_ERROR(s.RoomForTask(robot));
    ASSIGN_OR_RETURN(const storage::TaskRecord rec,
                     s.store_->EnsureTask(robot, task, "robust", s.options_.clock()));
    Task t{rec.id, s.Find(robot, task), NewTaskState(rec), std::nullopt};
    if (t.live) {
      std::lock_guard<std::mutex> tl(t.live->mu);
      static_cast<TaskMemory&>(*t.staged) = t.live->Clone();
      t.staged->definition = t.live->definition;
      t.staged->created_ms = t.live->created_ms;
    }
    it = tasks_.emplace(std::move(key), std::move(t)).first;
  }
  last_ = &it->second;
  return last_;
}

// Whether the row's report id is known: in the live task, applied to the staged memory already,
// or the row held back.
bool ImportSession::Seen(const Task& task, const storage::LogRow& row) const {
  if (!row.report_id) return false;
  if (task.live) {
    std::lock_guard<std::mutex> tl(task.live->mu);
    if (task.live->ids.Contains(row.report_hash)) return true;
  }
  return task.staged->ids.Contains(row.report_hash) ||
         (task.held && task.held->report_id && task.held->report_hash == row.report_hash);
}

Status ImportSession::Append(ImportRow in) {
  ASSIGN_OR_RETURN(Task* const task, TaskOf(in.robot, in.task));
  // One clock read per 1024 rows: a row's received_ms is the import's, not the row's own time.
  if (result_.accepted % 1024 == 0) now_ms_ = service_->options_.clock();
  storage::LogRow r = ToLogRow(std::move(in.step), task->id, now_ms_);
  if (Seen(*task, r)) {
    ++result_.duplicates;
    return OkStatus();
  }
  if (task->held) {
    if (task->held->episode != r.episode) task->held->end = true;  // the next row left the episode
    RETURN_IF_ERROR(Insert(*task, *task->held));
    task->held.reset();
  }
  if (r.episode && !r.end) {
    task->held = std::move(r);
    return OkStatus();
  }
  return Insert(*task, r);
}

Status ImportSession::Insert(Task& task, storage::LogRow& row) {
  RETURN_IF_ERROR(service_->store_->InsertOutcome(&row));
  service_->ApplyRow(*task.staged, row, &events_);
  if (task.staged->table->states().size() > service_->options_.max_states_per_task) {
    return FailedPreconditionError("task " + task.staged->robot + "/" + task.staged->task +
                                   " would have more than --max-states-per-task (" +
                                   std::to_string(service_->options_.max_states_per_task) +
                                   ") states");
  }
  if (row.approach) {
    const auto it = task.staged->table->states().find(row.state);
    if (it != task.staged->table->states().end() &&
        it->second.size() > service_->options_.max_approaches_per_state) {
      return FailedPreconditionError("state " + row.state + " of " + task.staged->robot + "/" +
                                     task.staged->task + " would have more than " +
                                     std::to_string(service_->options_.max_approaches_per_state) +
                                     " approaches");
    }
  }
  ++result_.accepted;
  return OkStatus();
}

StatusOr<ImportResult> ImportSession::Finish() {
  Service& s = *service_;
  RETURN_IF_ERROR(spool_.Rewind());
  std::lock_guard<std::mutex> l(s.store_mu_);
  const auto t0 = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(s.store_->Begin());
  Status st = OkStatus();
  for (ImportRow row; st.ok();) {
    StatusOr<bool> more = spool_.Next(&row);
    if (!more.ok() || !*more) {
      st = more.status();
      break;
    }
    st = Append(std::move(row));
  }
  for (auto it = tasks_.begin(); it != tasks_.end() && st.ok(); ++it) {
    Task& task = it->second;
    if (!task.held) continue;
    task.held->end = true;  // the import ends every episode it holds open
    st = Insert(task, *task.held);
    task.held.reset();
  }
  if (st.ok()) st = s.store_->Commit();
  if (!st.ok()) {
    s.store_->Rollback();
    return st;
  }
  s.CountCommit(static_cast<std::size_t>(result_.accepted),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  SwapIn();
  s.StoreEvents(events_);
  result_.tasks = static_cast<std::int64_t>(tasks_.size());
  return result_;
}

// Committed: the staged memories become the tasks' own. REQUIRES: the store lock.
void ImportSession::SwapIn() {
  Service& s = *service_;
  for (auto& [key, task] : tasks_) {
    std::shared_ptr<TaskState> t = task.live ? task.live : s.Find(key.first, key.second);
    TaskState& staged = *task.staged;
    if (!t) {
      t = NewTaskState({task.id, key.first, key.second, "robust", std::nullopt, staged.created_ms});
      s.Publish(t);
    }
    std::lock_guard<std::mutex> tl(t->mu);
    static_cast<TaskMemory&>(*t) = std::move(static_cast<TaskMemory&>(staged));
    if (t->ids.size() == 0) {
      t->ids = std::move(staged.ids);  // the common case, a first import: no rehashing
    } else {
      for (std::uint64_t h : staged.new_ids) t->ids.Insert(h);
    }
    t->new_ids.insert(t->new_ids.end(), staged.new_ids.begin(), staged.new_ids.end());
    t->version = s.next_version_++;
    s.PublishOutcomes(*t, {}, 0);
    s.SnapshotIfDue(*t);
  }
}

}  // namespace a3p::server
