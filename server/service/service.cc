#include "server/service/service.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <set>
#include <string>

#include "server/service/definition_codec.h"
#include "server/service/import_session.h"

namespace a3p::server {

using storage::EventRecord;
using storage::LogRow;

// ---------------------------------------------------------------------------------------------
// Opening and closing (loading, rebuilding and snapshots: service_load.cc)

Service::Service(std::unique_ptr<storage::Store> store, ServiceOptions options,
                 std::shared_ptr<Ownership> own)
    : own_(std::move(own)),
      ledger_(std::move(store), options),
      options_(ledger_.options()),
      rng_(options_.explore_seed != 0
               ? options_.explore_seed
               : static_cast<std::uint64_t>(options_.clock()) ^ 0x5eed5eed5eedULL),
      backups_(options_.database) {
  if (own_) ledger_.ShareDatabase();
}

StatusOr<std::unique_ptr<Service>> Service::Open(std::unique_ptr<storage::Store> store,
                                                 ServiceOptions options,
                                                 std::shared_ptr<Ownership> own) {
  std::unique_ptr<Service> s(new Service(std::move(store), options, std::move(own)));
  // A node of a cluster loads each task when it takes the task's lease.
  if (!s->own_) RETURN_IF_ERROR(s->Load());
  s->ready_ = true;
  return s;
}

Service::~Service() {
  {
    std::unique_lock<std::mutex> l(queue_mu_);
    stopping_ = true;
    drained_.wait(l, [&] { return queue_.empty(); });  // posts already queued are committed
  }
  (void)SnapshotAll();
}

// ---------------------------------------------------------------------------------------------
// Writes

StatusOr<IngestResult> Service::Ingest(const std::string& robot, const std::string& task,
                                       std::vector<StepIn> steps) {
  const auto job = std::make_shared<Job>();
  job->task = ledger_.Find(robot, task);
  if (!job->task) {
    std::lock_guard<std::mutex> l(ledger_.mu());
    ASSIGN_OR_RETURN(job->task, ledger_.FindOrCreate(robot, task));
  }
  if (own_ && !Writable(*job->task)) {  // a task new to the cluster, made just now: its lease
    ASSIGN_OR_RETURN(const std::optional<std::string> elsewhere, Place(robot, task, true));
    if (elsewhere) return ElsewhereNow(robot, task, *elsewhere);
    job->task = ledger_.Find(robot, task);
    if (!job->task)
      return UnavailableError("task " + robot + "/" + task + " was deleted meanwhile");
  }
  job->rows.reserve(steps.size());
  const std::int64_t now = options_.clock();
  for (StepIn& s : steps) job->rows.push_back(ToLogRow(std::move(s), job->task->id, now));
  RETURN_IF_ERROR(CheckLimits(*job->task, job->rows));
  {
    std::lock_guard<std::mutex> l(queue_mu_);
    if (stopping_) return UnavailableError("the daemon is stopping");
    queue_.push_back(job);
    if (queue_.size() == 1) job->state.store(Job::kLead, std::memory_order_relaxed);
  }
  job->state.wait(Job::kWaiting, std::memory_order_acquire);
  if (job->state.load(std::memory_order_acquire) == Job::kLead) Lead(job);
  return std::move(job->result);
}

void Service::Lead(const std::shared_ptr<Job>& self) {
  std::vector<std::shared_ptr<Job>> group;
  // The queue goes on whatever happens below, a throw of any kind included: the group (at least
  // this job, the front) is popped, told, and the next front made to lead. A write that threw was
  // not acknowledged.
  struct Finally {
    Service& s;
    const std::shared_ptr<Job>& self;
    std::vector<std::shared_ptr<Job>>& group;
    ~Finally() { s.HandOff(self, group); }
  } finally{*this, self, group};
  try {
    {
      std::lock_guard<std::mutex> l(queue_mu_);
      group.reserve(queue_.size());
      std::size_t rows = 0;
      for (const std::shared_ptr<Job>& job : queue_) {
        if (!group.empty() && rows + job->rows.size() > options_.max_group_rows) break;
        rows += job->rows.size();
        group.push_back(job);
      }
    }
    std::vector<Job*> committing;  // CommitGroup drops the jobs it answers early
    committing.reserve(group.size());
    for (const std::shared_ptr<Job>& job : group) committing.push_back(job.get());
    CommitGroup(committing);
  } catch (const std::exception& e) {
    self->result = InternalError(std::string("write failed: ") + e.what());
    for (const auto& job : group) job->result = self->result;
  } catch (...) {
    self->result = InternalError("write failed");
    for (const auto& job : group) job->result = self->result;
  }
}

void Service::HandOff(const std::shared_ptr<Job>& self,
                      std::vector<std::shared_ptr<Job>>& group) noexcept {
  // The group is the queue's front, in order (an empty one: building it threw, and this job, the
  // front, leaves alone). Only a leader pops.
  const std::size_t popped = std::max<std::size_t>(group.size(), 1);
  std::shared_ptr<Job> next;
  {
    std::lock_guard<std::mutex> l(queue_mu_);
    // A post queued after this finds the queue empty and leads itself, or is the front named here.
    queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(popped));
    if (queue_.empty()) {
      drained_.notify_all();
    } else {
      next = queue_.front();
    }
  }
  self->state.store(Job::kDone, std::memory_order_release);
  for (const std::shared_ptr<Job>& job : group) {
    if (job == self) continue;
    job->state.store(Job::kDone, std::memory_order_release);
    job->state.notify_one();
  }
  // Last: while the followers wake and their clients send again, the next group grows. (Woken
  // first, the next leader starts sooner but commits fewer posts; under wrk the two orders
  // measured the same here.)
  if (next) {
    next->state.store(Job::kLead, std::memory_order_release);
    next->state.notify_one();
  }
}

Status Service::CheckLimits(const TaskState& t, const std::vector<LogRow>& rows) const {
  std::lock_guard<std::mutex> l(t.mu);
  const auto& states = t.table->states();
  std::set<std::string> new_states;
  std::map<std::string, std::set<std::string>> new_approaches;
  auto state = [&](const std::string& s) {
    if (!states.contains(s)) new_states.insert(s);
  };
  for (const LogRow& r : rows) {
    state(r.state);
    if (r.next_state) state(*r.next_state);
    if (!r.approach) continue;
    const auto it = states.find(r.state);
    if (it == states.end() || !it->second.contains(*r.approach))
      new_approaches[r.state].insert(*r.approach);
  }
  if (states.size() + new_states.size() > options_.max_states_per_task) {
    return FailedPreconditionError("task " + t.robot + "/" + t.task + " would have " +
                                   std::to_string(states.size() + new_states.size()) +
                                   " states, more than --max-states-per-task (" +
                                   std::to_string(options_.max_states_per_task) + ")");
  }
  for (const auto& [s, added] : new_approaches) {
    const auto it = states.find(s);
    const std::size_t had = it == states.end() ? 0 : it->second.size();
    if (had + added.size() > options_.max_approaches_per_state) {
      return FailedPreconditionError("state " + s + " would have " +
                                     std::to_string(had + added.size()) +
                                     " approaches, more than --max-approaches-per-state (" +
                                     std::to_string(options_.max_approaches_per_state) + ")");
    }
  }
  return OkStatus();
}

void Service::Reresolve(std::vector<Job*>& jobs) {
  std::erase_if(jobs, [&](Job* job) {
    if (!job->task->retired) return false;
    StatusOr<std::shared_ptr<TaskState>> now =
        ledger_.FindOrCreate(job->task->robot, job->task->task);
    if (!now.ok()) {
      job->result = now.status();
      return true;
    }
    job->task = *now;
    for (LogRow& row : job->rows) row.task_id = job->task->id;
    return false;
  });
}

void Service::CommitGroup(std::vector<Job*>& jobs) {
  const auto t0 = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> l(ledger_.mu());
  storage::Store& store = ledger_.store();
  // A DELETE may have come between a post's lookup and this commit: its rows go to the task as
  // it is now (re-created), not to the deleted one's memory under a reused id.
  Reresolve(jobs);
  // A task whose lease this node lost while the post waited is another node's to write now.
  std::erase_if(jobs, [&](Job* job) {
    if (Writable(*job->task)) return false;
    job->result = UnavailableError("task " + job->task->robot + "/" + job->task->task +
                                   " moved to another node of the cluster; nothing was "
                                   "written, send it again");
    return true;
  });
  if (jobs.empty()) return;
  std::vector<IngestResult> results(jobs.size());
  std::vector<std::vector<char>> keep(jobs.size());
  Status status = store.Begin();
  // Rolled back on a throw before the commit, while the store lock is still held: a transaction
  // left open would take in the next writer's statements.
  struct Transaction {
    storage::Store& store;
    bool open;
    ~Transaction() {
      if (open) store.Rollback();
    }
  } transaction{store, status.ok()};
  std::map<std::int64_t, IdSet> seen;                      // report ids within this group, per task
  std::vector<LogRow*> append;                             // the rows kept, in log order
  std::vector<std::pair<std::size_t, std::size_t>> where;  // append[k] is jobs[j]->rows[i]
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    Job& job = *jobs[j];
    keep[j].assign(job.rows.size(), 0);
    IdSet& group = seen[job.task->id];
    std::lock_guard<std::mutex> tl(job.task->mu);  // its ids: read here, written by writers only
    // What the log (and this group) hold of each report id, checked before anything of the job
    // is kept: a request with one id reused for another outcome is refused whole.
    std::vector<IdSet::Found> found(job.rows.size(), IdSet::Found::kNo);
    IdSet mine;  // the job's own ids, when it has several rows
    for (std::size_t i = 0; i < job.rows.size() && !results[j].conflict; ++i) {
      const LogRow& row = job.rows[i];
      if (!row.report_id) continue;
      const storage::ReportEntry e = storage::EntryOf(row);
      IdSet::Found f = job.task->ids.Find(e);
      if (f == IdSet::Found::kNo) f = group.Find(e);
      if (f == IdSet::Found::kNo && job.rows.size() > 1) f = mine.Insert(e);
      if (f == IdSet::Found::kDifferent) results[j].conflict = i;
      found[i] = f;
    }
    if (results[j].conflict) continue;
    for (std::size_t i = 0; i < job.rows.size(); ++i) {
      LogRow& row = job.rows[i];
      if (found[i] != IdSet::Found::kNo) {
        ++results[j].duplicates;
        continue;
      }
      if (row.report_id) group.Insert(storage::EntryOf(row));
      keep[j][i] = 1;
      append.push_back(&row);
      where.emplace_back(j, i);
      ++results[j].accepted;
    }
  }
  if (status.ok()) status = store.InsertOutcomes(append);
  if (status.ok()) {
    transaction.open = false;
    status = store.Commit();
    Ledger::StopIfUnknown(status);
  }
  if (!status.ok()) {
    store.Rollback();
    for (Job* job : jobs) job->result = status;
    return;
  }
  // A row the store left out: its report id is in the log, past what the memory remembers.
  std::size_t total = 0;
  for (std::size_t k = 0; k < append.size(); ++k) {
    if (append[k]->id != 0) {
      ++total;
      continue;
    }
    const auto [j, i] = where[k];
    keep[j][i] = 0;
    --results[j].accepted;
    ++results[j].duplicates;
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
      if (keep[j][i]) ledger_.ApplyRow(t, jobs[j]->rows[i], &events);
    }
    for (std::size_t e = before; e < events.size(); ++e) {
      results[j].events.push_back(EventOf(events[e]));
    }
    if (results[j].accepted > 0) ledger_.PublishOutcomes(t, events, before);
    ledger_.SnapshotIfDue(t);
  }
  ledger_.StoreEvents(events);
  ledger_.CountCommit(total, commit_s);
  for (std::size_t j = 0; j < jobs.size(); ++j) jobs[j]->result = std::move(results[j]);
}

// ---------------------------------------------------------------------------------------------
// Reads, definitions

Status Service::WithTask(const std::string& robot, const std::string& task,
                         const std::function<void(const TaskState&)>& fn) const {
  std::shared_ptr<TaskState> t = ledger_.Find(robot, task);
  if (!t) return NotFoundError("no task '" + task + "' of robot '" + robot + "'");
  std::lock_guard<std::mutex> l(t->mu);
  fn(*t);
  return OkStatus();
}

StatusOr<std::uint64_t> Service::Version(const std::string& robot, const std::string& task,
                                         bool with_history) const {
  std::shared_ptr<TaskState> t = ledger_.Find(robot, task);
  if (!t) return NotFoundError("no task '" + task + "' of robot '" + robot + "'");
  std::lock_guard<std::mutex> l(t->mu);
  // One counter draws both: the larger changes whenever either does.
  return with_history ? std::max(t->version, t->history_version) : t->version;
}

StatusOr<core::TaskModel> Service::Model(const std::string& robot, const std::string& task) const {
  StatusOr<core::TaskModel> model = FailedPreconditionError("no outcomes yet");
  RETURN_IF_ERROR(WithTask(robot, task, [&](const TaskState& t) {
    model = core::ModelFromTable(*t.table, StartOf(t));
  }));
  if (!model.ok()) {
    return FailedPreconditionError("task " + robot + "/" + task + ": " + model.status().message());
  }
  return model;
}

std::vector<TaskSummary> Service::Tasks(const std::optional<std::string>& robot) const {
  const std::vector<std::shared_ptr<TaskState>> all = ledger_.All(robot);
  std::vector<TaskSummary> out;
  for (const auto& t : all) {
    if (!Writable(*t)) continue;  // another node's now, or not yet loaded under its lease
    std::lock_guard<std::mutex> l(t->mu);
    out.push_back({t->robot, t->task, std::string(core::ProfileName(t->table->profile())),
                   t->table->outcomes(), t->table->entries(),
                   static_cast<std::int64_t>(t->table->states().size()), t->created_ms,
                   t->history.last_at_ms() == 0 ? t->created_ms : t->history.last_at_ms(),
                   t->history.drift_events(),
                   static_cast<std::int64_t>(t->history.PendingCount())});
  }
  return out;
}

Status Service::PutDefinition(const std::string& robot, const std::string& task, TaskDefinition def,
                              const std::function<void(const TaskState&)>& then) {
  std::lock_guard<std::mutex> l(ledger_.mu());
  if (own_) {  // the request was checked: now the task may be made, and taken
    ASSIGN_OR_RETURN(const std::optional<std::string> elsewhere, PlaceLocked(robot, task, true));
    if (elsewhere) return ElsewhereNow(robot, task, *elsewhere);
  }
  ASSIGN_OR_RETURN(const std::shared_ptr<TaskState> t, ledger_.FindOrCreate(robot, task));
  const std::string profile(core::ProfileName(def.profile));
  bool rebuild;
  {
    std::lock_guard<std::mutex> tl(t->mu);
    const core::TableOptions now = t->table->options();
    const core::TableOptions asked = def.TableOptions();
    rebuild = t->table->profile() != def.profile ||
              now.learner.resolution != asked.learner.resolution ||
              now.learner.drift.mode != asked.learner.drift.mode;
    if (rebuild && t->compacted_upto > 0) {
      return FailedPreconditionError(
          "the log of task " + robot + "/" + task + " was compacted up to row " +
          std::to_string(t->compacted_upto) +
          " (--log-retention): a new profile, resolution or drift mode re-learns the table from "
          "the whole log, which it no longer has (docs/ops.md, \"Log retention\")");
    }
  }
  RETURN_IF_ERROR(ledger_.store().SetTaskDefinition(t->id, profile, EncodeStoredDefinition(def)));
  {
    std::lock_guard<std::mutex> tl(t->mu);
    t->definition = std::move(def);
    t->version = ledger_.NextVersion();
  }
  if (rebuild) {
    ASSIGN_OR_RETURN(const std::vector<storage::TaskRecord> recs, ledger_.store().Tasks());
    const auto rec = std::find_if(recs.begin(), recs.end(),
                                  [&](const storage::TaskRecord& r) { return r.id == t->id; });
    if (rec == recs.end()) return InternalError("task vanished during PUT");
    RETURN_IF_ERROR(LoadTask(*rec, /*rebuild=*/true));
  }
  std::lock_guard<std::mutex> tl(t->mu);
  // The change is an event of the task's history (after a rebuild, which starts it afresh).
  const std::int64_t now = options_.clock();
  const EventRecord defined{t->id, t->applied_upto,     now, std::string(kDefinitionEvent), "", "",
                            0.0,   t->table->entries(), ""};
  t->history.AddEvent({now, t->applied_upto, EventOf(defined), true});
  ledger_.StoreEvents({defined});
  ledger_.changes().Publish({0, Change::Kind::kDefinition, robot, task, now, t->table->outcomes(),
                             t->table->entries(), std::nullopt, ""});
  if (then) then(*t);
  return OkStatus();
}

Status Service::DeleteTask(const std::string& robot, const std::string& task) {
  std::lock_guard<std::mutex> l(ledger_.mu());
  // Looked up under the store lock: a DELETE racing another one or a re-creation removes the
  // task that is current, once.
  std::shared_ptr<TaskState> t = ledger_.Find(robot, task);
  if (!t) return NotFoundError("no task '" + task + "' of robot '" + robot + "'");
  if (Status s = ledger_.store().DeleteTask(t->id); !s.ok()) {
    Ledger::StopIfUnknown(s);
    return s;
  }
  t->retired = true;
  ledger_.Remove(robot, task);
  if (own_) own_->Forget(t->id);  // its lease went with it: not a lease lost
  ledger_.changes().Publish(
      {0, Change::Kind::kDeleted, robot, task, options_.clock(), 0, 0, std::nullopt, ""});
  return OkStatus();
}

std::pair<double, double> Service::Uniforms() {
  std::lock_guard<std::mutex> l(rng_mu_);
  const double a = rng_.Uniform();
  return {a, rng_.Uniform()};
}

// ---------------------------------------------------------------------------------------------
// Import

std::unique_ptr<ImportSession> Service::BeginImport(std::string source) {
  if (!own_) return std::make_unique<ImportSession>(&ledger_, std::move(source));
  // A node of a cluster imports the rows of the tasks it holds or can take: rows of a task
  // another node holds go to that node (docs/api.md, "Import").
  return std::make_unique<ImportSession>(
      &ledger_, std::move(source), [this](const std::string& robot, const std::string& task) {
        ASSIGN_OR_RETURN(const std::optional<std::string> elsewhere, Place(robot, task, true));
        if (!elsewhere) return OkStatus();
        return FailedPreconditionError("task " + robot + "/" + task +
                                       " is held by another node of the cluster (" + *elsewhere +
                                       "): import its rows there");
      });
}

}  // namespace a3p::server
