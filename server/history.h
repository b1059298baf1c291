// History: the time series a dashboard draws for one task (GET .../history), bounded in memory
// whatever the log's length.
//
// Thread safety: not safe for concurrent use; the task's lock guards it.
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "core/table.h"

namespace a3p::server {

struct HistoryPoint {
  std::int64_t at_ms = 0;
  std::int64_t outcomes = 0;
  std::int64_t entries = 0;
};

struct HistoryEvent {
  std::int64_t at_ms = 0;
  std::int64_t log_id = 0;
  core::Event event;
};

class History {
 public:
  static constexpr std::size_t kMaxPoints = 512;
  static constexpr std::size_t kMaxEvents = 1000;
  // Records the state after one applied row (a point when the minute or the entries change).
  void Record(std::int64_t at_ms, std::int64_t outcomes, std::int64_t entries);
  void AddEvent(HistoryEvent e);
  const std::vector<HistoryPoint>& points() const { return points_; }
  const std::deque<HistoryEvent>& events() const { return events_; }
  void set_points(std::vector<HistoryPoint> p) { points_ = std::move(p); }

 private:
  std::vector<HistoryPoint> points_;
  std::deque<HistoryEvent> events_;
};

}  // namespace a3p::server
