#include "server/history.h"

namespace a3p::server {

void History::Record(std::int64_t at_ms, std::int64_t outcomes, std::int64_t entries) {
  const std::int64_t minute = at_ms / 60000;
  if (!points_.empty() && points_.back().at_ms / 60000 == minute &&
      points_.back().entries == entries) {
    points_.back().outcomes = outcomes;  // same minute, same entries: refresh the last point
    return;
  }
  points_.push_back({at_ms, outcomes, entries});
  if (points_.size() > kMaxPoints) {
    // Halve the resolution of the older half: keep every other point, and the newest ones whole.
    std::vector<HistoryPoint> kept;
    const std::size_t half = points_.size() / 2;
    for (std::size_t i = 0; i < points_.size(); ++i) {
      if (i >= half || i % 2 == 0) kept.push_back(points_[i]);
    }
    points_ = std::move(kept);
  }
}

void History::AddEvent(HistoryEvent e) {
  events_.push_back(std::move(e));
  if (events_.size() > kMaxEvents) events_.pop_front();
}

}  // namespace a3p::server
