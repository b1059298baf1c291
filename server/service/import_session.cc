#include "server/service/import_session.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <system_error>
#include <tuple>

namespace a3p::server {

ImportSession::ImportSession(Ledger* ledger, std::string source, Claim claim)
    : ledger_(ledger), claim_(std::move(claim)), checks_(ledger, std::move(source)) {}

StatusOr<std::optional<ImportChecks::Refusal>> ImportSession::Add(ImportRow row) {
  if (std::optional<ImportChecks::Refusal> r = checks_.Check(row)) return r;
  // Rows come in runs of one task: the set is asked only when the task changes.
  if (claim_ && (last_claimed_ == nullptr || last_claimed_->first != row.robot ||
                 last_claimed_->second != row.task)) {
    auto [it, added] = claimed_.emplace(row.robot, row.task);
    if (added) {
      if (Status s = claim_(row.robot, row.task); !s.ok()) {
        claimed_.erase(it);
        last_claimed_ = nullptr;
        return s;
      }
    }
    last_claimed_ = &*it;
  }
  RETURN_IF_ERROR(spool_.Append(row));
  if (row.step.report_id) {  // counted by task (runs of one task: looked up when it changes)
    if (!last_count_ || last_count_->first.first != row.robot ||
        last_count_->first.second != row.task) {
      last_count_ = &*keyed_.try_emplace({row.robot, row.task}, 0).first;
    }
    ++last_count_->second;
  }
  return std::optional<ImportChecks::Refusal>();
}

StatusOr<ImportSession::Task*> ImportSession::TaskOf(const std::string& robot,
                                                     const std::string& task) {
  // Rows come in runs of one task: look the task up only when it changes.
  if (last_ != nullptr && last_->staged->robot == robot && last_->staged->task == task) {
    return last_;
  }
  auto key = std::make_pair(robot, task);
  auto it = tasks_.find(key);
  if (it == tasks_.end()) {
    Ledger& l = *ledger_;
    if (!l.Find(robot, task)) RETURN_IF_ERROR(l.RoomForTask(robot));
    ASSIGN_OR_RETURN(const storage::TaskRecord rec,
                     l.store().EnsureTask(robot, task, "robust", l.Now()));
    Task t{rec.id, l.Find(robot, task), NewTaskState(rec), std::nullopt};
    if (t.live) {
      std::lock_guard<std::mutex> tl(t.live->mu);
      static_cast<TaskMemory&>(*t.staged) = t.live->Clone();
      t.staged->definition = t.live->definition;
      t.staged->created_ms = t.live->created_ms;
    }
    // A new task's room for the report ids staged for it, made once: grown row by row, the
    // set's copies and fresh pages were a tenth of an import's time. (A live task's staged set
    // is not kept: SwapIn adds its new ids to the live one.)
    if (const auto n = keyed_.find(key); !t.live && n != keyed_.end()) {
      t.staged->ids.Reserve(t.staged->ids.size() + static_cast<std::size_t>(n->second));
      t.staged->new_ids.reserve(static_cast<std::size_t>(n->second));
    }
    it = tasks_.emplace(std::move(key), std::move(t)).first;
  }
  last_ = &it->second;
  return last_;
}

ImportSession::~ImportSession() { (void)StopApplier(/*cancel=*/true); }

// What is known of the row's report id: in the live task, or earlier in this import. A new one
// goes into the staged memory's set at once (on this thread: Apply, on the applier's, touches
// no report id), so the rows held back or not yet applied count too.
IdSet::Found ImportSession::Seen(Task& task, const storage::LogRow& row) {
  if (!row.report_id) return IdSet::Found::kNo;
  if (task.live) {
    std::lock_guard<std::mutex> tl(task.live->mu);
    const IdSet::Found f = task.live->ids.Find(storage::EntryOf(row));
    if (f != IdSet::Found::kNo) return f;
  }
  return ledger_->NoteReportId(*task.staged, row);
}

void ImportSession::Prefetch(const ReadyRow& in) const {
  if (in.refused || !in.row.report_id) return;
  const Task* t = last_;  // rows come in runs of one task, or interleaved (a fleet's merged log)
  if (t == nullptr || t->staged->task != in.task || t->staged->robot != in.robot) {
    const auto it = tasks_.find(std::make_pair(in.robot, in.task));  // a task met already
    if (it == tasks_.end()) return;
    t = &it->second;
  }
  t->staged->ids.Prefetch(in.row.report_key);
}

Status ImportSession::Append(ReadyRow in) {
  if (in.refused) {
    ++result_.episode_rows_refused;
    return OkStatus();
  }
  ASSIGN_OR_RETURN(Task* const task, TaskOf(in.robot, in.task));
  // One clock read per 1024 rows: a row's received_ms is the import's, not the row's own time.
  if (result_.accepted % 1024 == 0) now_ms_ = ledger_->Now();
  storage::LogRow r = std::move(in.row);
  r.task_id = task->id;
  r.received_ms = now_ms_;
  switch (Seen(*task, r)) {
    case IdSet::Found::kNo:
      break;
    case IdSet::Found::kSame:
      ++result_.duplicates;
      return OkStatus();
    case IdSet::Found::kDifferent:
      ++result_.conflicts;
      return OkStatus();
  }
  if (!r.report_id) ++result_.unkeyed;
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
  ++result_.accepted;
  pending_.emplace_back(&task, std::move(row));
  return pending_.size() >= kPendingRows ? Flush() : OkStatus();
}

// The pending rows appended (several to a statement), then applied in their order: here, or by
// the applier while the next rows are appended.
Status ImportSession::Flush() {
  std::vector<storage::LogRow*> rows;
  rows.reserve(pending_.size());
  for (auto& [task, row] : pending_) rows.push_back(&row);
  RETURN_IF_ERROR(ledger_->store().InsertOutcomes(rows));
  // A row the store left out: its report id is in the log, past what the memory remembers. Seen
  // noted it with this row's outcome, which the log may not have: forgotten again.
  std::map<Task*, std::vector<storage::ReportKey>> left_out;
  std::erase_if(pending_, [&](const std::pair<Task*, storage::LogRow>& p) {
    if (p.second.id != 0) return false;
    left_out[p.first].push_back(p.second.report_key);
    --result_.accepted;
    ++result_.duplicates;
    return true;
  });
  const auto before = [](const storage::ReportKey& a, const storage::ReportKey& b) {
    return std::tie(a.hi, a.lo) < std::tie(b.hi, b.lo);
  };
  for (auto& entry : left_out) {
    TaskState& staged = *entry.first->staged;
    std::vector<storage::ReportKey>& keys = entry.second;
    for (const storage::ReportKey& k : keys) staged.ids.Erase(k);
    std::sort(keys.begin(), keys.end(), before);
    std::erase_if(staged.new_ids, [&](const storage::ReportEntry& e) {
      return std::binary_search(keys.begin(), keys.end(), e.key, before);
    });
  }
  if (!applier_.joinable()) {
    for (auto& [task, row] : pending_) RETURN_IF_ERROR(Apply(*task, row));
    pending_.clear();
    return OkStatus();
  }
  std::unique_lock<std::mutex> l(apply_mu_);
  apply_cv_.wait(l, [&] { return chunks_.size() < kChunksInFlight || !apply_status_.ok(); });
  if (!apply_status_.ok()) return apply_status_;
  chunks_.push_back(std::move(pending_));
  pending_ = {};
  if (!spare_.empty()) {  // an applied chunk's memory, its pages touched already
    pending_ = std::move(spare_.back());
    spare_.pop_back();
  }
  l.unlock();
  apply_cv_.notify_all();
  pending_.reserve(kPendingRows);
  return OkStatus();
}

void ImportSession::StartApplier() {
  spare_.reserve(kChunksInFlight + 1);  // every chunk there can be: queued, being applied
  applier_ = std::thread([this] {
    for (;;) {
      std::vector<std::pair<Task*, storage::LogRow>> chunk;
      {
        std::unique_lock<std::mutex> l(apply_mu_);
        apply_cv_.wait(l, [&] { return !chunks_.empty() || closing_; });
        if (chunks_.empty()) return;
        chunk = std::move(chunks_.front());
        chunks_.pop_front();
      }
      apply_cv_.notify_all();  // room for the next chunk
      Status st = OkStatus();
      try {
        for (auto& [task, row] : chunk) {
          st = Apply(*task, row);
          if (!st.ok()) break;
        }
      } catch (const std::exception& e) {
        st = InternalError(std::string("applying an import: ") + e.what());
      }
      if (st.ok()) chunk.clear();  // (its rows' destructors run without the lock Flush waits on)
      std::lock_guard<std::mutex> l(apply_mu_);
      if (st.ok()) {
        // Room reserved above: the push never allocates (nor throws, on this thread).
        if (spare_.size() < spare_.capacity()) spare_.push_back(std::move(chunk));
        continue;
      }
      apply_status_ = st;
      chunks_.clear();
      apply_cv_.notify_all();
      return;
    }
  });
}

Status ImportSession::StopApplier(bool cancel) {
  if (!applier_.joinable()) return OkStatus();
  {
    std::lock_guard<std::mutex> l(apply_mu_);
    closing_ = true;
    if (cancel) chunks_.clear();  // rows that will be rolled back: not worth applying
  }
  apply_cv_.notify_all();
  applier_.join();
  return apply_status_;
}

Status ImportSession::Apply(Task& task, const storage::LogRow& row) {
  ledger_->ApplyStep(*task.staged, row, &events_);
  const ServiceOptions& o = ledger_->options();
  if (task.staged->table->states().size() > o.max_states_per_task) {
    return FailedPreconditionError("task " + task.staged->robot + "/" + task.staged->task +
                                   " would have more than --max-states-per-task (" +
                                   std::to_string(o.max_states_per_task) + ") states");
  }
  if (row.approach) {
    const auto it = task.staged->table->states().find(row.state);
    if (it != task.staged->table->states().end() &&
        it->second.size() > o.max_approaches_per_state) {
      return FailedPreconditionError("state " + row.state + " of " + task.staged->robot + "/" +
                                     task.staged->task + " would have more than " +
                                     std::to_string(o.max_approaches_per_state) + " approaches");
    }
  }
  return OkStatus();
}

StatusOr<ImportResult> ImportSession::Finish() {
  Ledger& l = *ledger_;
  RETURN_IF_ERROR(spool_.Rewind());
  std::lock_guard<std::mutex> lock(l.mu());
  // The applier stops before the store lock is let go, whatever the way out.
  struct Joiner {
    ImportSession* s;
    ~Joiner() { (void)s->StopApplier(/*cancel=*/true); }
  } joiner{this};
  const auto t0 = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(l.store().Begin());
  // Rolled back on every way out but a commit, an exception's included: a transaction left open
  // would take in the next writer's statements and lose them with its own rollback.
  struct Transaction {
    storage::Store& store;
    bool open = true;
    ~Transaction() {
      if (open) store.Rollback();
    }
  } transaction{l.store()};
  if (spool_.rows() >= kPipelineRows) {
    try {
      StartApplier();
    } catch (const std::system_error&) {
      // No thread to be had (a process limit): the rows are applied on this one.
    }
  }
  Status st = OkStatus();
  {
    ImportReader reader(
        &spool_, [this](const ImportRow& row) { return checks_.EpisodeRefused(row); },
        spool_.rows() >= kPipelineRows);
    // How many rows ahead a report id's slot is fetched: enough to hide a cache miss behind the
    // rows' own work.
    constexpr std::size_t kAhead = 8;
    while (st.ok()) {
      StatusOr<std::vector<ReadyRow>> chunk = reader.Next();
      if (!chunk.ok() || chunk->empty()) {
        st = chunk.status();
        break;
      }
      std::vector<ReadyRow>& rows = *chunk;
      for (std::size_t i = 0; i < std::min(kAhead, rows.size()); ++i) Prefetch(rows[i]);
      for (std::size_t i = 0; i < rows.size() && st.ok(); ++i) {
        if (i + kAhead < rows.size()) Prefetch(rows[i + kAhead]);
        st = Append(std::move(rows[i]));
      }
      reader.Recycle(std::move(rows));
    }
  }
  for (auto it = tasks_.begin(); it != tasks_.end() && st.ok(); ++it) {
    Task& task = it->second;
    if (!task.held) continue;
    task.held->end = true;  // the import ends every episode it holds open
    st = Insert(task, *task.held);
    task.held.reset();
  }
  if (st.ok()) st = Flush();
  if (Status applied = StopApplier(/*cancel=*/!st.ok()); st.ok()) st = applied;
  if (st.ok()) {
    st = l.store().Commit();
    Ledger::StopIfUnknown(st);
  }
  if (!st.ok()) return st;  // rolled back
  transaction.open = false;
  l.CountCommit(static_cast<std::size_t>(result_.accepted),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  SwapIn();
  l.StoreEvents(events_);
  result_.tasks = static_cast<std::int64_t>(tasks_.size());
  result_.episodes_refused = checks_.episodes_refused();
  return result_;
}

// Committed: the staged memories become the tasks' own. REQUIRES: the store lock.
void ImportSession::SwapIn() {
  Ledger& l = *ledger_;
  for (auto& [key, task] : tasks_) {
    std::shared_ptr<TaskState> t = task.live ? task.live : l.Find(key.first, key.second);
    TaskState& staged = *task.staged;
    if (!t) {
      t = NewTaskState({task.id, key.first, key.second, "robust", std::nullopt, staged.created_ms});
      l.Publish(t);
    }
    std::lock_guard<std::mutex> tl(t->mu);
    static_cast<TaskMemory&>(*t) = std::move(static_cast<TaskMemory&>(staged));
    const std::uint32_t window = l.options().report_id_window_s, now_s = l.NowS();
    if (t->ids.size() == 0) {
      t->ids = std::move(staged.ids);  // the common case, a first import: no rehashing
    } else if (staged.ids_rewrite) {
      staged.ids.ForEach([&](const storage::ReportEntry& e) { t->ids.Insert(e, window, now_s); });
    } else {
      for (const storage::ReportEntry& e : staged.new_ids) t->ids.Insert(e, window, now_s);
    }
    if (staged.ids_rewrite) {
      t->new_ids = decltype(t->new_ids)();  // its memory given back, not only its size
      t->ids_rewrite = true;
    } else if (t->new_ids.empty() && !t->ids_rewrite) {
      t->new_ids = std::move(staged.new_ids);  // a first import: no copy of a large array
    } else if (!t->ids_rewrite) {
      t->new_ids.insert(t->new_ids.end(), staged.new_ids.begin(), staged.new_ids.end());
    }
    t->version = l.NextVersion();
    l.PublishOutcomes(*t, {}, 0);
    l.SnapshotIfDue(*t);
  }
}

}  // namespace a3p::server
