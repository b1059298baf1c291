// LeaseKeeper: the task leases one a3pd node of a cluster holds (storage/store.h, "Task leases"),
// kept alive by a thread and a database connection of its own, so that a renewal never waits
// behind the writer's transactions.
//
// What holds:
//  - Take(task) takes the task's lease when nobody holds it, it expired, or it is this node's
//    own from an earlier incarnation (a new epoch, which fences that incarnation off); it answers
//    the lease as it stands after, naming the holder and its URL when it is another node's;
//  - a thread renews the leases held every ttl/3 (ttl/10 after a failed attempt), by epoch;
//  - a node trusts a lease only until ttl after the start of the last take or renewal that
//    extended it, by its own monotonic clock: the database started its ttl later than that, so
//    the node stops trusting before the database lets anyone else take over. A node cut off from
//    the database, or paused, stops trusting its leases within ttl even before it can learn why;
//  - a lease that stops being trusted, or that a renewal did not extend (another node took it
//    after this one paused past it, or its task was deleted), is dropped and reported to `lost`
//    once, on the keeper's thread;
//  - the same thread reads who holds what (Store::MapLeases) at start and after each renewal,
//    for the fleet-wide reads of this node (LastMap);
//  - the destructor stops the thread and releases the leases held, so other nodes take them at
//    once instead of after ttl.
// Safety never rests on the trust: every write checks its own epoch in its own transaction
// (Store::LostLeases). The trust is what makes a node that may have lost a task stop answering
// for it from memory.
//
// Thread safety: Take, EpochOf and Held from any thread; `lost` runs on the keeper's thread with
// no lock of the keeper held.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "a3p/status.h"
#include "storage/store.h"

namespace a3p::server {

class LeaseKeeper {
 public:
  struct Options {
    std::string owner;  // this node's name: the same after a restart
    std::string url;    // where this node answers, for the nodes that forward to it
    std::chrono::milliseconds ttl{10'000};
  };
  using Held = std::vector<std::pair<std::int64_t, std::int64_t>>;  // (task, epoch), by task

  // `store`: a connection of the keeper's own (PostgreSQL; SQLite has no leases).
  LeaseKeeper(std::unique_ptr<storage::Store> store, Options options,
              std::function<void(std::int64_t task)> lost);
  ~LeaseKeeper();
  LeaseKeeper(const LeaseKeeper&) = delete;
  LeaseKeeper& operator=(const LeaseKeeper&) = delete;

  StatusOr<storage::Lease> Take(std::int64_t task);
  // Where this node answers, for the leases it takes from now on (a node that learns its port
  // once bound).
  void SetUrl(std::string url);
  // The epoch of the task's lease while this node holds and trusts it.
  std::optional<std::int64_t> EpochOf(std::int64_t task) const;
  // The leases held and trusted now.
  Held Trusted() const;
  // Who holds what in the cluster as the thread last read it, and when; none before its first
  // read succeeded.
  struct Map {
    storage::LeaseMap map;
    std::chrono::steady_clock::time_point read;
  };
  std::shared_ptr<const Map> LastMap() const;  // shared, not copied: it lists every unheld task

 private:
  using Clock = std::chrono::steady_clock;
  struct Mine {
    std::int64_t epoch = 0;
    Clock::time_point trusted_until;
  };
  void Run();
  // One renewal of everything held; the tasks it dropped.
  std::vector<std::int64_t> RenewOnce(bool* ok);
  void ReadMap();

  const Options options_;
  const std::function<void(std::int64_t)> lost_;
  std::mutex store_mu_;  // the connection: Take and the thread
  std::unique_ptr<storage::Store> store_;
  std::string url_;  // under store_mu_
  mutable std::mutex mu_;
  std::map<std::int64_t, Mine> held_;  // under mu_
  bool stop_ = false;                  // under mu_
  std::shared_ptr<const Map> map_;     // under mu_
  std::condition_variable cv_;
  std::thread thread_;  // last: it starts once the rest is built
};

}  // namespace a3p::server
