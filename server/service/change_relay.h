// ChangeRelay: on a node of a cluster, what changed in this node's memory is told to the other
// nodes, and what changed in theirs is published in this node's ChangeFeed (Change::origin
// says whose), so that GET /v1/events on any node streams the changes of every task.
//
// Through the database (Store::Announce, Store::Announcements: PostgreSQL's NOTIFY), on two
// connections of the relay's own, by two threads: the writer never waits for it. An
// announcement is a hint, not a log: one sent while the database fails over is lost. So that a
// loss is never silent, a teller numbers its announcements (per run, from 1) and says its
// number every second when it has nothing to tell (a beat); a hearer that finds a number
// missing, or lost its own link, publishes a gap (Change::Kind::kGap), and the streams say
// "reset": their clients reload what they show (docs/api.md, GET /v1/events). A relayed table
// event carries what the task's stored events carry (no drift figures: the task's table has
// them).
//
// Thread safety: the threads are the relay's; construct and destroy on one thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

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

  // What a node announces: its run, the number of the announcement in it, and a change (none: a
  // beat). Encoded, and back (nullopt: not an announcement of this version, or not valid).
  struct Announcement {
    std::string origin, run;
    std::uint64_t number = 0;
    std::optional<Change> change;  // its origin is the announcement's
  };
  static std::string Encode(const Announcement& a);
  static std::optional<Announcement> Decode(std::string_view payload);

 private:
  void Tell();
  void Hear();
  // The other nodes' changes, in the feed, and a gap where a number is missing.
  void Publish(const std::vector<std::string>& heard);
  void Gap();

  std::unique_ptr<storage::Store> out_, in_;
  const std::string node_;
  ChangeFeed* feed_;
  std::map<std::string, std::pair<std::string, std::uint64_t>> heard_;  // origin: run, last
                                                                        // (the hearing thread's)
  std::atomic<bool> stop_{false};
  std::thread tell_, hear_;  // started once the rest is built, and the relay listens
};

}  // namespace a3p::server
