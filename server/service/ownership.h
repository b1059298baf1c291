// Ownership: which tasks this a3pd node of a cluster answers for (docs/ops.md, "Running a
// cluster"). A node answers for a task while it holds the task's lease (LeaseKeeper) and its
// memory of the task was loaded under that lease's epoch; its store is fenced by the same pair
// (storage/fenced_store.h), so a node whose lease lapsed neither answers from its memory nor
// writes. Tasks another node holds are remembered with that node's URL for a short while, so
// that forwarding a request costs no lease query each time.
//
// Thread safety: all methods are safe from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "a3p/status.h"
#include "server/service/lease_keeper.h"
#include "storage/fenced_store.h"
#include "storage/store.h"

namespace a3p::server {

class Ownership {
 public:
  struct Options {
    std::string node;  // this node's name: the same after a restart
    std::string url;   // where the other nodes reach it (or SetUrl, once bound)
    std::chrono::milliseconds ttl{10'000};
  };
  // `leases`: a connection of the keeper's own.
  Ownership(std::unique_ptr<storage::Store> leases, Options options);

  const std::string& node() const { return options_.node; }
  std::chrono::milliseconds ttl() const { return options_.ttl; }
  // Where the other nodes reach this one, when it was not known at construction.
  void SetUrl(std::string url) { keeper_.SetUrl(std::move(url)); }
  // The fence of this node's store.
  storage::Fence Fence();

  // The epoch this node may answer and write the task under; nullopt when it may not.
  std::optional<std::int64_t> EpochOf(std::int64_t task) const;
  // Takes the lease of task `id`, robot/task (storage::Store::TakeLease). REQUIRES: the caller
  // serialises takes (a take of a lease the node holds already gives it a new epoch).
  StatusOr<storage::Lease> Take(std::int64_t id, const std::string& robot, const std::string& task);
  // The node's memory of the task is loaded under `epoch` / is no longer to be trusted.
  void Loaded(std::int64_t task, std::int64_t epoch);
  void Forget(std::int64_t task);

  // Another node's URL for the task, when a take said so lately.
  std::optional<std::string> KnownElsewhere(const std::string& robot,
                                            const std::string& task) const;
  // Forgets every task believed to be at `url` (it did not answer, or said it holds none of them).
  void ForgetNode(const std::string& url);

  // The cluster as a fleet-wide read of this node sees it: the other nodes holding tasks, and
  // the tasks nobody holds, as the keeper last read them (every ttl/3).
  struct View {
    bool known = false;  // false: not read yet (the database has been away since the start)
    double age_s = 0;    // since that read
    std::vector<std::pair<std::string, std::string>> peers;  // (node, url), this one left out
    std::shared_ptr<const LeaseKeeper::Map> map;             // the read: map->map.unheld
  };
  View Cluster() const;

  struct Counters {
    std::int64_t leases_held = 0;
    std::int64_t takes = 0;     // leases this node took
    std::int64_t losses = 0;    // leases it lost (lapsed, or taken over)
    std::int64_t forwards = 0;  // requests it sent to the owner
    double take_seconds = 0;    // spent taking leases and loading their tasks, all told
  };
  Counters counters() const;
  void CountForward() { forwards_.fetch_add(1, std::memory_order_relaxed); }
  // A take of this node's, from asking for the lease to the task loaded.
  void CountTakeTime(double seconds);

 private:
  using Clock = std::chrono::steady_clock;
  // The keeper or a commit found the lease lost: the memory loaded under it is stale, unless the
  // node took the task again since (a newer epoch, loaded anew).
  void Lost(std::int64_t task);

  const Options options_;
  mutable std::mutex mu_;
  std::map<std::int64_t, std::int64_t> loaded_;  // task -> its memory's epoch
  struct Elsewhere {
    std::string url;
    Clock::time_point until;
  };
  std::map<std::pair<std::string, std::string>, Elsewhere> elsewhere_;  // by (robot, task)
  std::atomic<std::int64_t> takes_{0}, losses_{0}, forwards_{0};
  std::atomic<std::int64_t> take_us_{0};
  LeaseKeeper keeper_;  // last: its thread calls Lost
};

}  // namespace a3p::server
