#include "storage/fenced_store.h"

#include <utility>
#include <vector>

namespace a3p::storage {
namespace {

using Held = std::vector<std::pair<std::int64_t, std::int64_t>>;

class FencedStore final : public Store {
 public:
  FencedStore(std::unique_ptr<Store> inner, Fence fence)
      : inner_(std::move(inner)), fence_(std::move(fence)) {}

  Status Begin() override {
    RETURN_IF_ERROR(inner_->Begin());
    open_ = kExplicit;
    written_.clear();
    return OkStatus();
  }
  Status Commit() override { return CheckAndCommit(); }
  void Rollback() override { End(/*commit=*/false); }

  Status InsertOutcome(LogRow* row) override {
    return Write({row->task_id}, [&] {
      row->epoch = written_[row->task_id];
      return inner_->InsertOutcome(row);
    });
  }
  Status InsertOutcomes(std::span<LogRow* const> rows) override {
    if (open_ == kNone) return Unfenced("appending outcomes outside a transaction");
    for (LogRow* row : rows) {
      RETURN_IF_ERROR(Mark(row->task_id));
      row->epoch = written_[row->task_id];
    }
    return inner_->InsertOutcomes(rows);
  }
  StatusOr<std::int64_t> DropLogPrefix(std::int64_t task, std::int64_t after, std::int64_t upto,
                                       std::int64_t before_ms) override {
    std::int64_t out = after;
    RETURN_IF_ERROR(Write({task}, [&]() -> Status {
      ASSIGN_OR_RETURN(out, inner_->DropLogPrefix(task, after, upto, before_ms));
      return OkStatus();
    }));
    return out;
  }
  Status SetTaskDefinition(std::int64_t task, const std::string& profile,
                           const std::optional<std::string>& definition) override {
    return Write({task}, [&] { return inner_->SetTaskDefinition(task, profile, definition); });
  }
  Status WriteSnapshotRow(const SnapshotRecord& s) override {
    return Write({s.task_id}, [&] { return inner_->WriteSnapshotRow(s); });
  }
  Status AppendReportKeys(std::int64_t task, std::span<const ReportEntry> keys) override {
    return Write({task}, [&] { return inner_->AppendReportKeys(task, keys); });
  }
  Status DeleteRows(Rows rows, std::int64_t task) override {
    if (rows != Rows::kTask) return Write({task}, [&] { return inner_->DeleteRows(rows, task); });
    // The task's row goes, and its lease row with it (ON DELETE CASCADE): its check is made
    // now, which leaves the lease row locked until COMMIT as the check at COMMIT would.
    return Write({task}, [&]() -> Status {
      RETURN_IF_ERROR(Check(Held{{task, written_.at(task)}}));
      written_.erase(task);
      return inner_->DeleteRows(rows, task);
    });
  }
  Status InsertEvents(std::span<const EventRecord> events) override {
    std::vector<std::int64_t> tasks;
    for (const EventRecord& e : events) tasks.push_back(e.task_id);
    return Write(tasks, [&] { return inner_->InsertEvents(events); });
  }
  Status DeleteEventsAfter(std::int64_t task, std::int64_t after) override {
    return Write({task}, [&] { return inner_->DeleteEventsAfter(task, after); });
  }

  // A savepoint outside a transaction begins one of this store's, which its release commits
  // (fenced) and its rollback ends.
  Status Savepoint() override {
    if (open_ == kNone) {
      RETURN_IF_ERROR(inner_->Begin());
      open_ = kBySavepoint;
      written_.clear();
    }
    if (Status s = inner_->Savepoint(); !s.ok()) {
      if (depth_ == 0 && open_ == kBySavepoint) End(false);
      return s;
    }
    ++depth_;
    return OkStatus();
  }
  Status ReleaseSavepoint() override {
    --depth_;
    Status s = inner_->ReleaseSavepoint();
    if (depth_ > 0 || open_ != kBySavepoint) return s;
    if (!s.ok()) {
      End(false);
      return s;
    }
    return CheckAndCommit();
  }
  void RollbackToSavepoint() override {
    --depth_;
    inner_->RollbackToSavepoint();
    if (depth_ == 0 && open_ == kBySavepoint) End(false);
  }

  // Passed through.
  Status ScanOutcomes(std::int64_t t, std::int64_t after,
                      const std::function<bool(const LogRow&)>& fn) override {
    return inner_->ScanOutcomes(t, after, fn);
  }
  StatusOr<std::int64_t> CountOutcomes(std::int64_t t) override { return inner_->CountOutcomes(t); }
  StatusOr<std::vector<TaskRecord>> Tasks() override { return inner_->Tasks(); }
  StatusOr<TaskRecord> EnsureTask(const std::string& r, const std::string& t, const std::string& p,
                                  std::int64_t now) override {
    return inner_->EnsureTask(r, t, p, now);
  }
  StatusOr<std::optional<TaskRecord>> FindTask(const std::string& r,
                                               const std::string& t) override {
    return inner_->FindTask(r, t);
  }
  StatusOr<std::optional<SnapshotRecord>> GetSnapshot(std::int64_t t) override {
    return inner_->GetSnapshot(t);
  }
  Status ScanReportKeys(std::int64_t t,
                        const std::function<void(std::span<const ReportEntry>)>& fn) override {
    return inner_->ScanReportKeys(t, fn);
  }
  StatusOr<std::vector<EventRecord>> Events(std::int64_t t, std::int64_t limit) override {
    return inner_->Events(t, limit);
  }
  StatusOr<Lease> TakeLease(std::int64_t t, const std::string& owner, const std::string& url,
                            std::int64_t ttl_ms) override {
    return inner_->TakeLease(t, owner, url, ttl_ms);
  }
  StatusOr<Held> RenewLeases(const std::string& owner,
                             std::span<const std::pair<std::int64_t, std::int64_t>> held,
                             std::int64_t ttl_ms) override {
    return inner_->RenewLeases(owner, held, ttl_ms);
  }
  StatusOr<std::vector<std::int64_t>> LostLeases(
      const std::string& owner,
      std::span<const std::pair<std::int64_t, std::int64_t>> held) override {
    return inner_->LostLeases(owner, held);
  }
  Status ReleaseLeases(const std::string& owner,
                       std::span<const std::pair<std::int64_t, std::int64_t>> held) override {
    return inner_->ReleaseLeases(owner, held);
  }
  StatusOr<LeaseMap> MapLeases() override { return inner_->MapLeases(); }
  Status Announce(std::span<const std::string> payloads) override {
    return inner_->Announce(payloads);
  }
  StatusOr<std::vector<std::string>> Announcements(std::chrono::milliseconds wait) override {
    return inner_->Announcements(wait);
  }
  Counters counters() const override { return inner_->counters(); }

 private:
  enum Open { kNone, kExplicit, kBySavepoint };

  static Status Unfenced(const std::string& what) {
    return InternalError("a cluster node's store: " + what + " cannot be fenced");
  }

  // Notes that the open transaction writes `task`: refused when this node may not.
  Status Mark(std::int64_t task) {
    if (written_.contains(task)) return OkStatus();
    const std::optional<std::int64_t> epoch = fence_.epoch_of(task);
    if (!epoch) {
      return UnavailableError("task " + std::to_string(task) +
                              " is not this node's to write (its lease is elsewhere or was "
                              "lost); ask again");
    }
    written_[task] = *epoch;
    return OkStatus();
  }

  // `write` inside the open transaction, or inside one of its own.
  Status Write(std::span<const std::int64_t> tasks, const std::function<Status()>& write) {
    const bool own = open_ == kNone;
    if (own) {
      RETURN_IF_ERROR(inner_->Begin());
      open_ = kBySavepoint;  // ended here, as a savepoint's
      written_.clear();
    }
    Status s = OkStatus();
    for (std::int64_t task : tasks) {
      s = Mark(task);
      if (!s.ok()) break;
    }
    if (s.ok()) s = write();
    if (!own) return s;
    if (!s.ok()) {
      End(false);
      return s;
    }
    return CheckAndCommit();
  }
  Status Write(std::initializer_list<std::int64_t> tasks, const std::function<Status()>& write) {
    return Write(std::span<const std::int64_t>(tasks.begin(), tasks.size()), write);
  }

  // Whether this node still holds `held`, their lease rows then locked until the transaction
  // ends; the caller rolls back on an error.
  Status Check(const Held& held) {
    ASSIGN_OR_RETURN(const std::vector<std::int64_t> lost, inner_->LostLeases(fence_.owner, held));
    if (lost.empty()) return OkStatus();
    if (fence_.lost) fence_.lost(lost);
    return UnavailableError("task " + std::to_string(lost.front()) +
                            " was taken over by another node; nothing was written, ask again");
  }

  // The lease check, then COMMIT; rolled back when a lease is lost or the check fails.
  Status CheckAndCommit() {
    if (!written_.empty()) {
      // By task: the order lease rows are locked in.
      if (Status s = Check(Held(written_.begin(), written_.end())); !s.ok()) {
        End(false);
        return s;
      }
    }
    const Status s = inner_->Commit();
    open_ = kNone;
    depth_ = 0;
    written_.clear();
    return s;
  }
  void End(bool commit) {
    if (!commit) inner_->Rollback();
    open_ = kNone;
    depth_ = 0;
    written_.clear();
  }

  std::unique_ptr<Store> inner_;
  const Fence fence_;
  Open open_ = kNone;
  int depth_ = 0;                                 // savepoints open
  std::map<std::int64_t, std::int64_t> written_;  // task -> the epoch it is written under
};

}  // namespace

std::unique_ptr<Store> MakeFencedStore(std::unique_ptr<Store> inner, Fence fence) {
  return std::make_unique<FencedStore>(std::move(inner), std::move(fence));
}

}  // namespace a3p::storage
