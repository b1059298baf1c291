#include "server/service/change_feed.h"

namespace a3p::server {

void ChangeFeed::Publish(Change c) {
  {
    std::lock_guard<std::mutex> l(mu_);
    c.seq = ++last_;
    kept_.push_back(std::move(c));
    if (kept_.size() > kKeep) kept_.pop_front();
  }
  cv_.notify_all();
}

ChangeFeed::Batch ChangeFeed::Since(std::uint64_t after, std::chrono::milliseconds wait) const {
  std::unique_lock<std::mutex> l(mu_);
  cv_.wait_for(l, wait, [&] { return last_ > after; });
  Batch b;
  if (last_ <= after) return b;
  const std::uint64_t first = kept_.empty() ? last_ + 1 : kept_.front().seq;
  b.lost = after + 1 < first;
  for (const Change& c : kept_) {
    if (c.seq > after) b.changes.push_back(c);
  }
  return b;
}

std::uint64_t ChangeFeed::last() const {
  std::lock_guard<std::mutex> l(mu_);
  return last_;
}

}  // namespace a3p::server
