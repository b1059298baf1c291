// ChangeRelay: on a node of a cluster, what changed in this node's memory is told to the other
// nodes, and what changed in theirs is published in this node's ChangeFeed (Change::origin
// says whose), so that GET /v1/events on any node streams the changes of every task.
//
// Through the database (Store::Announce, Store::Announcements: PostgreSQL's NOTIFY), on two
// connections of the relay's own, by two threads: the writer never waits for it. An
// announcement is a hint, not a log: one sent while the database fails over is lost, as a
// stream's reconnection may lose changes; a client reloads what it shows then (docs/api.md,
// GET /v1/events). A relayed table event carries what the task's stored events carry (no drift
// figures: the task's table has them).
//
// Thread safety: the threads are the relay's; construct and destroy on one thread.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "server/service/change_feed.h"
#include "storage/store.h"

namespace a3p::server {

class ChangeRelay {
 public:
  // `out`, `in`: stores of their own (PostgreSQL). `node`: this node's name.
  ChangeRelay(std::unique_ptr<storage::Store> out, std::unique_ptr<storage::Store> in,
              std::string node, ChangeFeed* feed);
  ~ChangeRelay();
  ChangeRelay(const ChangeRelay&) = delete;
  ChangeRelay& operator=(const ChangeRelay&) = delete;

  // A change as announced, and back (nullopt: not an announcement of this version).
  static std::string Encode(const Change& c, std::string_view node);
  static std::optional<Change> Decode(std::string_view payload);

 private:
  void Tell();
  void Hear();

  std::unique_ptr<storage::Store> out_, in_;
  const std::string node_;
  ChangeFeed* feed_;
  std::atomic<bool> stop_{false};
  std::thread tell_, hear_;  // last: they start once the rest is built
};

}  // namespace a3p::server
