#include "server/service.h"

#include <algorithm>
#include <chrono>

#include "core/bytes.h"
#include "server/wire.h"

namespace a3p::server {
namespace {

using storage::EventRecord;
using storage::LogRow;

constexpr std::int64_t kSnapshotMagic = 0x53505333;  // "3SPS"
constexpr std::int64_t kSnapshotVersion = 1;

// The snapshot of a task's memory: what replaying its log up to applied_upto leaves behind.
std::string EncodeSnapshot(const TaskState& t) {
  std::string out;
  core::internal::Writer w(&out);
  w.Int(kSnapshotMagic);
  w.Int(kSnapshotVersion);
  w.String(t.table->Encode());
  w.Int(t.applied_upto);
  w.Int(t.log_rows);
  w.Int(static_cast<std::int64_t>(t.episodes.size()));
  for (const auto& [id, acc] : t.episodes) {
    w.String(id);
    const auto& p = acc.pending();
    w.Int(p ? 1 : 0);
    if (p) {
      w.String(p->state);
      w.String(p->approach);
      w.Double(p->duration);
    }
  }
  w.Int(static_cast<std::int64_t>(t.history.points().size()));
  for (const HistoryPoint& h : t.history.points()) {
    w.Int(h.at_ms);
    w.Int(h.outcomes);
    w.Int(h.entries);
  }
  return out;
}

Status DecodeSnapshot(std::string_view bytes, TaskState* t) {
  core::internal::Reader r(bytes);
  const Status bad = DataLossError("snapshot of task " + std::to_string(t->id) + " is corrupt");
  std::int64_t magic, version, n;
  std::string table;
  if (!r.Int(&magic) || magic != kSnapshotMagic || !r.Int(&version) ||
      version != kSnapshotVersion || !r.String(&table)) {
    return bad;
  }
  StatusOr<core::Table> decoded = core::Table::Decode(table);
  if (!decoded.ok()) return decoded.status();
  t->table = std::make_unique<core::Table>(std::move(decoded).value());
  if (!r.Int(&t->applied_upto) || !r.Int(&t->log_rows) || !r.Int(&n) || n < 0) return bad;
  t->episodes.clear();
  for (std::int64_t i = 0; i < n; ++i) {
    std::string id;
    std::int64_t has;
    if (!r.String(&id) || !r.Int(&has)) return bad;
    core::EpisodeAccumulator acc;
    if (has != 0) {
      core::Outcome o;
      if (!r.String(&o.state) || !r.String(&o.approach) || !r.Double(&o.duration)) return bad;
      acc.Restore(std::move(o));
    }
    t->episodes.emplace(std::move(id), std::move(acc));
  }
  if (!r.Int(&n) || n < 0) return bad;
  std::vector<HistoryPoint> points(static_cast<std::size_t>(n));
  for (HistoryPoint& h : points) {
    if (!r.Int(&h.at_ms) || !r.Int(&h.outcomes) || !r.Int(&h.entries)) return bad;
  }
  t->history.set_points(std::move(points));
  return r.done() ? OkStatus() : bad;
}

core::Event EventOf(const EventRecord& r) {
  return {core::ParseEventKind(r.kind).value_or(core::EventKind::kModeCreated), r.state, r.approach,
          r.mean, r.entries};
}

core::Profile ProfileOf(const std::string& name) {
  return core::ParseProfile(name).value_or(core::Profile::kRobust);
}

}  // namespace

std::int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// ---------------------------------------------------------------------------------------------
// History

void History::Record(std::int64_t at_ms, std::int64_t outcomes, std::int64_t entries) {
  const std::int64_t minute = at_ms / 60000;
  if (!points_.empty() && points_.back().at_ms / 60000 == minute &&
      points_.back().entries == entries) {
    points_.back().outcomes = outcomes;  // same minute, same entries: refresh the last point
    return;
  }
  points_.push_back({at_ms, outcomes, entries});
  if (points_.size() > kMaxPoints) {
    // Halve the resolution of the older half: keep every other point, and the newest ones whole.
    std::vector<HistoryPoint> kept;
    const std::size_t half = points_.size() / 2;
    for (std::size_t i = 0; i < points_.size(); ++i) {
      if (i >= half || i % 2 == 0) kept.push_back(points_[i]);
    }
    points_ = std::move(kept);
  }
}

void History::AddEvent(HistoryEvent e) {
  events_.push_back(std::move(e));
  if (events_.size() > kMaxEvents) events_.pop_front();
}

// ---------------------------------------------------------------------------------------------
// Opening, loading, rebuilding

Service::Service(std::unique_ptr<storage::Store> store, ServiceOptions options)
    : store_(std::move(store)), options_(options) {
  rng_.seed(options_.explore_seed != 0 ? options_.explore_seed
                                       : static_cast<std::uint64_t>(NowMs()) ^ 0x5eed5eed5eedULL);
}

StatusOr<std::unique_ptr<Service>> Service::Open(std::unique_ptr<storage::Store> store,
                                                 ServiceOptions options) {
  std::unique_ptr<Service> s(new Service(std::move(store), options));
  if (Status st = s->Load(); !st.ok()) return st;
  s->writer_ = std::thread([p = s.get()] { p->WriterLoop(); });
  s->ready_ = true;
  return s;
}

Service::~Service() {
  {
    std::lock_guard<std::mutex> l(queue_mu_);
    stopping_ = true;
  }
  queue_cv_.notify_all();
  if (writer_.joinable()) writer_.join();
  (void)SnapshotAll();
}

Status Service::Load() {
  std::lock_guard<std::mutex> l(store_mu_);
  StatusOr<std::vector<storage::TaskRecord>> recs = store_->Tasks();
  if (!recs.ok()) return recs.status();
  for (const storage::TaskRecord& rec : *recs) {
    if (Status s = LoadTask(rec, /*rebuild=*/false); !s.ok()) return s;
  }
  return OkStatus();
}

// REQUIRES: store_mu_ held.
Status Service::LoadTask(const storage::TaskRecord& rec, bool rebuild) {
  std::shared_ptr<TaskState> t = Find(rec.robot, rec.task);
  if (!t) {
    t = std::make_shared<TaskState>();
    t->id = rec.id;
    t->robot = rec.robot;
    t->task = rec.task;
  }
  std::lock_guard<std::mutex> tl(t->mu);
  t->created_ms = rec.created_ms;
  t->definition.reset();
  if (rec.definition) {
    StatusOr<TaskDefinition> def = wire::ParseStoredDefinition(*rec.definition);
    if (!def.ok())
      return DataLossError("task " + rec.robot + "/" + rec.task + ": " + def.status().message());
    t->definition = std::move(def).value();
  }
  t->table = std::make_unique<core::Table>(ProfileOf(rec.profile));
  t->ids = IdSet();
  t->new_ids.clear();
  t->episodes.clear();
  t->history = History();
  t->applied_upto = t->log_rows = t->since_snapshot = 0;
  if (rebuild) {
    if (Status s = store_->ClearDerived(t->id); !s.ok()) return s;
  } else {
    StatusOr<std::optional<storage::SnapshotRecord>> snap = store_->GetSnapshot(t->id);
    if (!snap.ok()) return snap.status();
    if (snap->has_value()) {
      if (Status s = DecodeSnapshot((*snap)->data, t.get()); !s.ok()) return s;
      if ((*snap)->upto != t->applied_upto) return DataLossError("snapshot position mismatch");
    }
    if (Status s = store_->ScanReportHashes(t->id,
                                            [&](std::span<const std::uint64_t> c) {
                                              for (std::uint64_t h : c) t->ids.Insert(h);
                                            });
        !s.ok()) {
      return s;
    }
    if (Status s = store_->DeleteEventsAfter(t->id, t->applied_upto); !s.ok()) return s;
    StatusOr<std::vector<EventRecord>> events = store_->Events(t->id, History::kMaxEvents);
    if (!events.ok()) return events.status();
    for (const EventRecord& e : *events) {
      t->history.AddEvent({e.at_ms, e.log_id, EventOf(e)});
    }
  }
  if (Status s = ReplayLog(*t, t->applied_upto); !s.ok()) return s;
  t->version = next_version_++;
  if (rebuild) {
    t->since_snapshot = std::max<std::int64_t>(t->since_snapshot, 1);
    if (Status s = Snapshot(*t); !s.ok()) return s;
  }
  std::unique_lock<std::shared_mutex> wl(tasks_mu_);
  tasks_[{t->robot, t->task}] = t;
  return OkStatus();
}

// REQUIRES: store_mu_ and t.mu held.
Status Service::ReplayLog(TaskState& t, std::int64_t after) {
  std::vector<EventRecord> events;
  Status s = store_->ScanOutcomes(t.id, after, [&](const LogRow& row) {
    ApplyRow(t, row, &events);
    return true;
  });
  if (!s.ok()) return s;
  if (events.empty()) return OkStatus();
  if (Status b = store_->Begin(); !b.ok()) return b;
  if (Status e = store_->InsertEvents(events); !e.ok()) {
    store_->Rollback();
    return e;
  }
  return store_->Commit();
}

Status Service::Rebuild() {
  std::lock_guard<std::mutex> l(store_mu_);
  StatusOr<std::vector<storage::TaskRecord>> recs = store_->Tasks();
  if (!recs.ok()) return recs.status();
  for (const storage::TaskRecord& rec : *recs) {
    if (Status s = LoadTask(rec, /*rebuild=*/true); !s.ok()) return s;
  }
  return OkStatus();
}

// REQUIRES: store_mu_ and t.mu held.
Status Service::Snapshot(TaskState& t) {
  if (t.since_snapshot == 0) return OkStatus();
  const storage::SnapshotRecord snap{t.id, t.applied_upto, EncodeSnapshot(t)};
  if (Status s = store_->PutSnapshot(snap, t.new_ids); !s.ok()) return s;
  t.new_ids.clear();
  t.since_snapshot = 0;
  return OkStatus();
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

// ---------------------------------------------------------------------------------------------
// Applying rows

void Service::ApplyRow(TaskState& t, const LogRow& row, std::vector<EventRecord>* events) {
  std::vector<core::Event> evs;
  if (row.report_id) {
    t.ids.Insert(row.report_hash);
    t.new_ids.push_back(row.report_hash);
  }
  if (row.episode) {
    auto it = t.episodes.find(*row.episode);
    if (it == t.episodes.end()) {
      if (t.episodes.size() >= options_.max_open_episodes) t.episodes.erase(t.episodes.begin());
      it = t.episodes.emplace(*row.episode, core::EpisodeAccumulator()).first;
    }
    const core::Step step{row.state, row.approach, row.duration, row.end};
    for (const core::Outcome& o : it->second.Push(step)) t.table->Apply(o, &evs);
    if (row.end) t.episodes.erase(it);
  } else if (row.approach) {
    t.table->Apply({row.state, *row.approach, row.duration, row.next_state, row.end}, &evs);
  }
  t.applied_upto = row.id;
  t.version = next_version_++;
  ++t.log_rows;
  ++t.since_snapshot;
  t.history.Record(row.received_ms, t.table->outcomes(), t.table->entries());
  for (core::Event& e : evs) {
    if (events != nullptr) {
      events->push_back({t.id, row.id, row.received_ms, std::string(core::EventKindName(e.kind)),
                         e.state, e.approach, e.mean, e.entries});
    }
    t.history.AddEvent({row.received_ms, row.id, std::move(e)});
  }
}

// ---------------------------------------------------------------------------------------------
// Writes

std::shared_ptr<TaskState> Service::Find(const std::string& robot, const std::string& task) const {
  std::shared_lock<std::shared_mutex> l(tasks_mu_);
  const auto it = tasks_.find({robot, task});
  return it == tasks_.end() ? nullptr : it->second;
}

StatusOr<std::shared_ptr<TaskState>> Service::FindOrCreate(const std::string& robot,
                                                           const std::string& task) {
  if (auto t = Find(robot, task)) return t;
  std::lock_guard<std::mutex> l(store_mu_);
  if (auto t = Find(robot, task)) return t;
  StatusOr<storage::TaskRecord> rec = store_->EnsureTask(robot, task, "robust", NowMs());
  if (!rec.ok()) return rec.status();
  auto t = std::make_shared<TaskState>();
  t->id = rec->id;
  t->robot = robot;
  t->task = task;
  t->created_ms = rec->created_ms;
  t->table = std::make_unique<core::Table>(ProfileOf(rec->profile));
  t->version = next_version_++;
  std::unique_lock<std::shared_mutex> wl(tasks_mu_);
  tasks_[{robot, task}] = t;
  return t;
}

StatusOr<IngestResult> Service::Ingest(const std::string& robot, const std::string& task,
                                       std::vector<StepIn> steps) {
  StatusOr<std::shared_ptr<TaskState>> t = FindOrCreate(robot, task);
  if (!t.ok()) return t.status();
  Job job;
  job.task = *t;
  job.rows.reserve(steps.size());
  const std::int64_t now = NowMs();
  for (StepIn& s : steps) {
    LogRow r;
    r.task_id = job.task->id;
    r.state = std::move(s.state);
    r.approach = std::move(s.approach);
    r.duration = s.duration;
    r.episode = std::move(s.episode);
    r.next_state = std::move(s.next_state);
    r.end = s.end;
    if (s.report_id) r.report_hash = storage::HashReportId(*s.report_id);
    r.report_id = std::move(s.report_id);
    r.at = std::move(s.at);
    r.received_ms = now;
    job.rows.push_back(std::move(r));
  }
  std::future<StatusOr<IngestResult>> done = job.done.get_future();
  {
    std::lock_guard<std::mutex> l(queue_mu_);
    if (stopping_) return UnavailableError("the daemon is stopping");
    queue_.push_back(&job);
  }
  queue_cv_.notify_one();
  return done.get();
}

void Service::WriterLoop() {
  std::vector<Job*> group;
  for (;;) {
    {
      std::unique_lock<std::mutex> l(queue_mu_);
      queue_cv_.wait(l, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty() && stopping_) return;
      std::size_t rows = 0;
      while (!queue_.empty() &&
             (group.empty() || rows + queue_.front()->rows.size() <= options_.max_group_rows)) {
        rows += queue_.front()->rows.size();
        group.push_back(queue_.front());
        queue_.pop_front();
      }
    }
    CommitGroup(group);
    group.clear();
  }
}

void Service::CommitGroup(std::vector<Job*>& jobs) {
  const auto t0 = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> l(store_mu_);
  std::vector<IngestResult> results(jobs.size());
  std::vector<std::vector<char>> keep(jobs.size());
  Status status = store_->Begin();
  std::map<std::int64_t, IdSet> seen;  // report ids within this group, per task
  std::size_t total = 0;
  for (std::size_t j = 0; j < jobs.size() && status.ok(); ++j) {
    Job& job = *jobs[j];
    keep[j].assign(job.rows.size(), 1);
    for (std::size_t i = 0; i < job.rows.size() && status.ok(); ++i) {
      LogRow& row = job.rows[i];
      if (row.report_id) {
        bool known;
        {
          std::lock_guard<std::mutex> tl(job.task->mu);
          known = job.task->ids.Contains(row.report_hash);
        }
        if (known || !seen[job.task->id].Insert(row.report_hash)) {
          keep[j][i] = 0;
          ++results[j].duplicates;
          continue;
        }
      }
      status = store_->InsertOutcome(&row);
      ++results[j].accepted;
      ++total;
    }
  }
  if (status.ok()) status = store_->Commit();
  if (!status.ok()) {
    store_->Rollback();
    for (Job* job : jobs) job->done.set_value(status);
    return;
  }
  const double commit_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Committed: apply in log order, then acknowledge.
  std::vector<EventRecord> events;
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    TaskState& t = *jobs[j]->task;
    std::lock_guard<std::mutex> tl(t.mu);
    const std::size_t before = events.size();
    for (std::size_t i = 0; i < jobs[j]->rows.size(); ++i) {
      if (keep[j][i]) ApplyRow(t, jobs[j]->rows[i], &events);
    }
    for (std::size_t e = before; e < events.size(); ++e) {
      results[j].events.push_back(EventOf(events[e]));
    }
    if (t.since_snapshot >= options_.snapshot_every) (void)Snapshot(t);
  }
  if (!events.empty() && store_->Begin().ok()) {
    // Events are derived (a replay makes them again); losing this write loses nothing.
    if (store_->InsertEvents(events).ok()) {
      (void)store_->Commit();
    } else {
      store_->Rollback();
    }
  }
  {
    std::lock_guard<std::mutex> sl(stats_mu_);
    stats_.outcomes_ingested += static_cast<std::int64_t>(total);
    ++stats_.commits;
    if (stats_.commit_seconds.size() < 100000) {
      stats_.commit_seconds.push_back(commit_s);
      stats_.group_rows.push_back(static_cast<double>(total));
    }
  }
  for (std::size_t j = 0; j < jobs.size(); ++j) jobs[j]->done.set_value(std::move(results[j]));
}

// ---------------------------------------------------------------------------------------------
// Reads, definitions

Status Service::WithTask(const std::string& robot, const std::string& task,
                         const std::function<void(const TaskState&)>& fn) const {
  std::shared_ptr<TaskState> t = Find(robot, task);
  if (!t) return NotFoundError("no task '" + task + "' of robot '" + robot + "'");
  std::lock_guard<std::mutex> l(t->mu);
  fn(*t);
  return OkStatus();
}

StatusOr<std::uint64_t> Service::Version(const std::string& robot, const std::string& task) const {
  std::shared_ptr<TaskState> t = Find(robot, task);
  if (!t) return NotFoundError("no task '" + task + "' of robot '" + robot + "'");
  std::lock_guard<std::mutex> l(t->mu);
  return t->version;
}

std::vector<TaskSummary> Service::Tasks(const std::optional<std::string>& robot) const {
  std::vector<std::shared_ptr<TaskState>> all;
  {
    std::shared_lock<std::shared_mutex> rl(tasks_mu_);
    for (const auto& [k, t] : tasks_) {
      if (!robot || k.first == *robot) all.push_back(t);
    }
  }
  std::vector<TaskSummary> out;
  for (const auto& t : all) {
    std::lock_guard<std::mutex> l(t->mu);
    out.push_back({t->robot, t->task, std::string(core::ProfileName(t->table->profile())),
                   t->table->outcomes(), t->table->entries(),
                   static_cast<std::int64_t>(t->table->states().size()), t->created_ms,
                   t->history.points().empty() ? t->created_ms : t->history.points().back().at_ms});
  }
  return out;
}

Status Service::PutDefinition(const std::string& robot, const std::string& task, TaskDefinition def,
                              const std::string& canonical_json) {
  StatusOr<std::shared_ptr<TaskState>> t = FindOrCreate(robot, task);
  if (!t.ok()) return t.status();
  std::lock_guard<std::mutex> l(store_mu_);
  const std::string profile(core::ProfileName(def.profile));
  if (Status s = store_->SetTaskDefinition((*t)->id, profile, canonical_json); !s.ok()) return s;
  bool rebuild;
  {
    std::lock_guard<std::mutex> tl((*t)->mu);
    rebuild = (*t)->table->profile() != def.profile;
    (*t)->definition = std::move(def);
    (*t)->version = next_version_++;
  }
  if (!rebuild) return OkStatus();
  StatusOr<std::vector<storage::TaskRecord>> recs = store_->Tasks();
  if (!recs.ok()) return recs.status();
  for (const storage::TaskRecord& rec : *recs) {
    if (rec.id == (*t)->id) return LoadTask(rec, /*rebuild=*/true);
  }
  return InternalError("task vanished during PUT");
}

Status Service::DeleteTask(const std::string& robot, const std::string& task) {
  std::shared_ptr<TaskState> t = Find(robot, task);
  if (!t) return NotFoundError("no task '" + task + "' of robot '" + robot + "'");
  std::lock_guard<std::mutex> l(store_mu_);
  if (Status s = store_->DeleteTask(t->id); !s.ok()) return s;
  std::unique_lock<std::shared_mutex> wl(tasks_mu_);
  tasks_.erase({robot, task});
  return OkStatus();
}

std::pair<double, double> Service::Uniforms() {
  std::lock_guard<std::mutex> l(rng_mu_);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double a = u(rng_);
  return {a, u(rng_)};
}

Service::Stats Service::TakeStats() {
  std::lock_guard<std::mutex> l(stats_mu_);
  Stats out = stats_;
  stats_.commit_seconds.clear();
  stats_.group_rows.clear();
  return out;
}

// ---------------------------------------------------------------------------------------------
// Import

std::unique_ptr<ImportSession> Service::BeginImport() {
  return std::unique_ptr<ImportSession>(new ImportSession(this));
}

ImportSession::ImportSession(Service* s) : service_(s), lock_(s->store_mu_) {
  open_ = service_->store_->Begin().ok();
}

ImportSession::~ImportSession() {
  if (open_) Abort();
}

Status ImportSession::Add(ImportRow in) {
  if (!open_) return UnavailableError("the import's transaction could not be opened");
  Service& s = *service_;
  // Rows come in runs of one task: look the task up only when it changes.
  if (last_ == nullptr || last_robot_ != in.robot || last_task_ != in.task) {
    auto key = std::make_pair(in.robot, in.task);
    auto it = tasks_.find(key);
    if (it == tasks_.end()) {
      StatusOr<storage::TaskRecord> rec =
          s.store_->EnsureTask(in.robot, in.task, "robust", NowMs());
      if (!rec.ok()) return rec.status();
      Task t{rec->id, s.Find(in.robot, in.task), std::make_unique<TaskState>(), std::nullopt};
      TaskState& staged = *t.staged;
      staged.id = rec->id;
      staged.robot = in.robot;
      staged.task = in.task;
      if (t.state) {
        std::lock_guard<std::mutex> tl(t.state->mu);
        staged.table = std::make_unique<core::Table>(*t.state->table);
        staged.definition = t.state->definition;
        staged.episodes = t.state->episodes;
        staged.history = t.state->history;
        staged.applied_upto = t.state->applied_upto;
        staged.log_rows = t.state->log_rows;
        staged.since_snapshot = t.state->since_snapshot;
        staged.created_ms = t.state->created_ms;
      } else {
        staged.table = std::make_unique<core::Table>(ProfileOf(rec->profile));
        staged.created_ms = rec->created_ms;
      }
      it = tasks_.emplace(key, std::move(t)).first;
    }
    last_ = &it->second;
    last_robot_ = in.robot;
    last_task_ = in.task;
  }
  if ((result_.accepted & 1023) == 0) now_ms_ = NowMs();
  Task& task = *last_;
  LogRow r;
  r.task_id = task.id;
  r.state = std::move(in.step.state);
  r.approach = std::move(in.step.approach);
  r.duration = in.step.duration;
  r.episode = std::move(in.step.episode);
  r.next_state = std::move(in.step.next_state);
  r.end = in.step.end;
  r.report_id = std::move(in.step.report_id);
  r.at = std::move(in.step.at);
  r.received_ms = now_ms_;
  if (r.report_id) {
    r.report_hash = storage::HashReportId(*r.report_id);
    bool known = false;
    if (task.state) {
      std::lock_guard<std::mutex> tl(task.state->mu);
      known = task.state->ids.Contains(r.report_hash);
    }
    // Seen in this import: applied to the staged memory already, or the row held back.
    const bool seen =
        task.staged->ids.Contains(r.report_hash) ||
        (task.held && task.held->report_id && task.held->report_hash == r.report_hash);
    if (known || seen) {
      ++result_.duplicates;
      return OkStatus();
    }
  }
  if (task.held) {
    if (task.held->episode != r.episode) task.held->end = true;  // the next row left the episode
    if (Status st = Insert(task, *task.held); !st.ok()) return st;
    task.held.reset();
  }
  if (r.episode && !r.end) {
    task.held = std::move(r);
    return OkStatus();
  }
  return Insert(task, r);
}

Status ImportSession::Insert(Task& task, LogRow& row) {
  if (Status st = service_->store_->InsertOutcome(&row); !st.ok()) return st;
  service_->ApplyRow(*task.staged, row, &events_);
  ++result_.accepted;
  return OkStatus();
}

void ImportSession::Abort() {
  if (!open_) return;
  service_->store_->Rollback();
  open_ = false;
  lock_.unlock();
}

StatusOr<ImportResult> ImportSession::Finish() {
  if (!open_) return UnavailableError("the import's transaction is not open");
  Service& s = *service_;
  for (auto& [key, task] : tasks_) {
    if (!task.held) continue;
    task.held->end = true;  // the import ends every episode it holds open
    if (Status st = Insert(task, *task.held); !st.ok()) {
      Abort();
      return st;
    }
    task.held.reset();
  }
  if (Status st = s.store_->Commit(); !st.ok()) {
    Abort();
    return st;
  }
  open_ = false;
  // Committed: the staged memories become the tasks' own.
  for (auto& [key, task] : tasks_) {
    std::shared_ptr<TaskState> t = task.state ? task.state : s.Find(key.first, key.second);
    if (!t) {
      t = std::make_shared<TaskState>();
      t->id = task.id;
      t->robot = key.first;
      t->task = key.second;
      std::unique_lock<std::shared_mutex> wl(s.tasks_mu_);
      s.tasks_[key] = t;
    }
    std::lock_guard<std::mutex> tl(t->mu);
    TaskState& st = *task.staged;
    t->table = std::move(st.table);
    t->episodes = std::move(st.episodes);
    t->history = std::move(st.history);
    t->applied_upto = st.applied_upto;
    t->log_rows = st.log_rows;
    t->since_snapshot = st.since_snapshot;
    t->created_ms = st.created_ms;
    if (t->ids.size() == 0) {
      t->ids = std::move(st.ids);  // the common case, a first import: no rehashing
    } else {
      for (std::uint64_t h : st.new_ids) t->ids.Insert(h);
    }
    t->new_ids.insert(t->new_ids.end(), st.new_ids.begin(), st.new_ids.end());
    t->version = s.next_version_++;
    if (t->since_snapshot >= s.options_.snapshot_every) (void)s.Snapshot(*t);
  }
  if (!events_.empty() && s.store_->Begin().ok()) {
    // Derived data: a failure here loses nothing a replay would not make again.
    if (s.store_->InsertEvents(events_).ok()) {
      (void)s.store_->Commit();
    } else {
      s.store_->Rollback();
    }
  }
  result_.tasks = static_cast<std::int64_t>(tasks_.size());
  lock_.unlock();
  return result_;
}

}  // namespace a3p::server
