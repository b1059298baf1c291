// ChangeFeed: what changed in the daemon's memory, in order, for the live stream of
// GET /v1/events (server/event_stream.h): a task's new outcomes (one change per task per commit),
// its table events, a new definition, a deletion, its history's policies searched (the
// history answer changed, not the table). The newest kKeep changes are kept so that a
// client that reconnects with the last sequence number it saw misses nothing, or learns that it
// did (then it reloads).
//
// Thread safety: safe for concurrent use. Publish never blocks on a reader.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/table.h"

namespace a3p::server {

struct Change {
  // kGap: changes of other nodes of a cluster may be missing (server/service/change_relay.h):
  // a stream says "reset", its client reloads what it shows.
  enum class Kind { kOutcomes, kTableEvent, kDefinition, kDeleted, kHistory, kGap };
  std::uint64_t seq = 0;  // from 1, increasing
  Kind kind = Kind::kOutcomes;
  std::string robot, task;
  std::int64_t at_ms = 0;
  std::int64_t outcomes = 0, entries = 0;  // the task's, after the change
  std::optional<core::Event> event;        // kTableEvent
  // Another node of a cluster, for a change it made in its memory (server/service/change_relay.h);
  // empty for this node's own.
  std::string origin;
};

class ChangeFeed {
 public:
  static constexpr std::size_t kKeep = 4096;

  void Publish(Change c);  // sets c.seq

  struct Batch {
    std::vector<Change> changes;  // after the sequence number asked for, oldest first
    bool lost = false;            // some after it were dropped already (the reader is behind)
  };
  // The changes after `after`; when there are none, waits for one at most `wait`.
  Batch Since(std::uint64_t after, std::chrono::milliseconds wait) const;
  std::uint64_t last() const;

 private:
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::deque<Change> kept_;
  std::uint64_t last_ = 0;
};

}  // namespace a3p::server
