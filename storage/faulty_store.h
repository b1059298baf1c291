// FaultyStore: a Store that forwards to another and fails chosen calls, for tests of what the
// daemon does when the disk says no (nothing acknowledged, nothing applied, a 503 to the client).
//
// Thread safety: as the Store it wraps (callers serialise).
#pragma once

#include <array>
#include <atomic>
#include <memory>

#include "storage/store.h"

namespace a3p::storage {

class FaultyStore final : public Store {
 public:
  explicit FaultyStore(std::unique_ptr<Store> inner) : inner_(std::move(inner)) {}

  // The calls that can be made to fail.
  enum class Op { kCommit, kInsertOutcome, kWriteSnapshotRow, kAppendReportKeys, kDeleteRows };
  // After `after` more calls of `op` succeed, the next `n` fail with Unavailable (a commit that
  // fails rolls back); n = 0 turns the fault off.
  void Fail(Op op, int n, int after = 0) {
    const auto i = static_cast<std::size_t>(op);
    pass_[i] = after;
    fail_[i] = n;
  }
  void FailCommits(int n) { Fail(Op::kCommit, n); }
  void FailInserts(int n) { Fail(Op::kInsertOutcome, n); }

  Status Begin() override { return inner_->Begin(); }
  Status Commit() override {
    if (Injected(Op::kCommit)) {
      inner_->Rollback();
      return UnavailableError("injected commit failure");
    }
    return inner_->Commit();
  }
  void Rollback() override { inner_->Rollback(); }
  Status InsertOutcome(LogRow* row) override {
    if (Injected(Op::kInsertOutcome)) return UnavailableError("injected insert failure");
    return inner_->InsertOutcome(row);
  }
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
  Status SetTaskDefinition(std::int64_t t, const std::string& p,
                           const std::optional<std::string>& d) override {
    return inner_->SetTaskDefinition(t, p, d);
  }
  StatusOr<std::optional<SnapshotRecord>> GetSnapshot(std::int64_t t) override {
    return inner_->GetSnapshot(t);
  }
  Status ScanReportKeys(std::int64_t t,
                        const std::function<void(std::span<const ReportEntry>)>& fn) override {
    return inner_->ScanReportKeys(t, fn);
  }
  Status Savepoint() override { return inner_->Savepoint(); }
  Status ReleaseSavepoint() override { return inner_->ReleaseSavepoint(); }
  void RollbackToSavepoint() override { inner_->RollbackToSavepoint(); }
  Status WriteSnapshotRow(const SnapshotRecord& s) override {
    if (Injected(Op::kWriteSnapshotRow)) return UnavailableError("injected snapshot failure");
    return inner_->WriteSnapshotRow(s);
  }
  Status AppendReportKeys(std::int64_t t, std::span<const ReportEntry> k) override {
    if (Injected(Op::kAppendReportKeys)) return UnavailableError("injected report keys failure");
    return inner_->AppendReportKeys(t, k);
  }
  StatusOr<std::int64_t> DropLogPrefix(std::int64_t t, std::int64_t after, std::int64_t upto,
                                       std::int64_t before_ms) override {  // a delete too
    if (Injected(Op::kDeleteRows)) return UnavailableError("injected delete failure");
    return inner_->DropLogPrefix(t, after, upto, before_ms);
  }
  StatusOr<Lease> TakeLease(std::int64_t t, const std::string& owner, const std::string& url,
                            std::int64_t ttl_ms) override {
    return inner_->TakeLease(t, owner, url, ttl_ms);
  }
  StatusOr<std::vector<std::pair<std::int64_t, std::int64_t>>> RenewLeases(
      const std::string& owner, std::span<const std::pair<std::int64_t, std::int64_t>> held,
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
  Status DeleteRows(Rows rows, std::int64_t t) override {
    if (Injected(Op::kDeleteRows)) return UnavailableError("injected delete failure");
    return inner_->DeleteRows(rows, t);
  }
  Status InsertEvents(std::span<const EventRecord> e) override { return inner_->InsertEvents(e); }
  Status DeleteEventsAfter(std::int64_t t, std::int64_t after) override {  // a delete too
    if (Injected(Op::kDeleteRows)) return UnavailableError("injected delete failure");
    return inner_->DeleteEventsAfter(t, after);
  }
  StatusOr<std::vector<EventRecord>> Events(std::int64_t t, std::int64_t limit) override {
    return inner_->Events(t, limit);
  }

 private:
  // Counts one call of `op`; whether it is to fail. REQUIRES: one caller at a time (Store's).
  bool Injected(Op op) {
    const auto i = static_cast<std::size_t>(op);
    if (fail_[i] == 0) return false;
    if (pass_[i] > 0) {
      --pass_[i];
      return false;
    }
    --fail_[i];
    return true;
  }
  std::unique_ptr<Store> inner_;
  std::array<std::atomic<int>, 5> fail_{};  // set from the test's thread, read by the writer's
  std::array<std::atomic<int>, 5> pass_{};
};

}  // namespace a3p::storage
