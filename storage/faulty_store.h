// FaultyStore: a Store that forwards to another and fails chosen calls, for tests of what the
// daemon does when the disk says no (nothing acknowledged, nothing applied, a 503 to the client).
//
// Thread safety: as the Store it wraps (callers serialise).
#pragma once

#include <atomic>
#include <memory>

#include "storage/store.h"

namespace a3p::storage {

class FaultyStore final : public Store {
 public:
  explicit FaultyStore(std::unique_ptr<Store> inner) : inner_(std::move(inner)) {}

  // The next `n` commits (or inserts) fail with Unavailable; 0 turns the fault off.
  void FailCommits(int n) { fail_commits_ = n; }
  void FailInserts(int n) { fail_inserts_ = n; }

  Status Begin() override { return inner_->Begin(); }
  Status Commit() override {
    if (fail_commits_ > 0) {
      --fail_commits_;
      inner_->Rollback();
      return UnavailableError("injected commit failure");
    }
    return inner_->Commit();
  }
  void Rollback() override { inner_->Rollback(); }
  Status InsertOutcome(LogRow* row) override {
    if (fail_inserts_ > 0) {
      --fail_inserts_;
      return UnavailableError("injected insert failure");
    }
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
  Status SetTaskDefinition(std::int64_t t, const std::string& p,
                           const std::optional<std::string>& d) override {
    return inner_->SetTaskDefinition(t, p, d);
  }
  Status DeleteTask(std::int64_t t) override { return inner_->DeleteTask(t); }
  Status PutSnapshot(const SnapshotRecord& s, std::span<const std::uint64_t> h) override {
    return inner_->PutSnapshot(s, h);
  }
  StatusOr<std::optional<SnapshotRecord>> GetSnapshot(std::int64_t t) override {
    return inner_->GetSnapshot(t);
  }
  Status ScanReportHashes(std::int64_t t,
                          const std::function<void(std::span<const std::uint64_t>)>& fn) override {
    return inner_->ScanReportHashes(t, fn);
  }
  Status ClearDerived(std::int64_t t) override { return inner_->ClearDerived(t); }
  Status InsertEvents(std::span<const EventRecord> e) override { return inner_->InsertEvents(e); }
  Status DeleteEventsAfter(std::int64_t t, std::int64_t after) override {
    return inner_->DeleteEventsAfter(t, after);
  }
  StatusOr<std::vector<EventRecord>> Events(std::int64_t t, std::int64_t limit) override {
    return inner_->Events(t, limit);
  }

 private:
  std::unique_ptr<Store> inner_;
  std::atomic<int> fail_commits_{0};
  std::atomic<int> fail_inserts_{0};
};

}  // namespace a3p::storage
