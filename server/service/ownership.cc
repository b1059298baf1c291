#include "server/service/ownership.h"

#include <algorithm>
#include <utility>

namespace a3p::server {

Ownership::Ownership(std::unique_ptr<storage::Store> leases, Options options)
    : options_(std::move(options)),
      keeper_(std::move(leases), {options_.node, options_.url, options_.ttl},
              [this](std::int64_t task) { Lost(task); }) {}

storage::Fence Ownership::Fence() {
  return {options_.node, [this](std::int64_t task) { return EpochOf(task); },
          [this](std::span<const std::int64_t> tasks) {
            for (std::int64_t t : tasks) Lost(t);
          }};
}

std::optional<std::int64_t> Ownership::EpochOf(std::int64_t task) const {
  const std::optional<std::int64_t> held = keeper_.EpochOf(task);
  if (!held) return std::nullopt;
  std::lock_guard<std::mutex> l(mu_);
  const auto it = loaded_.find(task);
  if (it == loaded_.end() || it->second != *held) return std::nullopt;
  return held;
}

StatusOr<storage::Lease> Ownership::Take(std::int64_t id, const std::string& robot,
                                         const std::string& task) {
  StatusOr<storage::Lease> lease = keeper_.Take(id);
  if (!lease.ok()) return lease;
  std::lock_guard<std::mutex> l(mu_);
  if (lease->owner == options_.node && lease->expires_in_ms > 0) {
    takes_.fetch_add(1, std::memory_order_relaxed);
    elsewhere_.erase({robot, task});
  } else {
    // Remembered for a part of what is left of it: a request forwarded meanwhile to a node that
    // died finds out by its own failure (ForgetNode), the rest ask again soon.
    const auto left = std::chrono::milliseconds(std::max<std::int64_t>(lease->expires_in_ms, 0));
    elsewhere_[{robot, task}] = {lease->url, Clock::now() + std::min(left, options_.ttl / 3)};
  }
  return lease;
}

void Ownership::Loaded(std::int64_t task, std::int64_t epoch) {
  std::lock_guard<std::mutex> l(mu_);
  loaded_[task] = epoch;
}

void Ownership::Forget(std::int64_t task) {
  std::lock_guard<std::mutex> l(mu_);
  loaded_.erase(task);
}

void Ownership::Lost(std::int64_t task) {
  const std::optional<std::int64_t> held = keeper_.EpochOf(task);
  std::lock_guard<std::mutex> l(mu_);
  const auto it = loaded_.find(task);
  if (it == loaded_.end() || (held && *held == it->second)) return;
  loaded_.erase(it);
  losses_.fetch_add(1, std::memory_order_relaxed);
}

std::optional<std::string> Ownership::KnownElsewhere(const std::string& robot,
                                                     const std::string& task) const {
  std::lock_guard<std::mutex> l(mu_);
  const auto it = elsewhere_.find({robot, task});
  if (it == elsewhere_.end() || Clock::now() >= it->second.until) return std::nullopt;
  return it->second.url;
}

void Ownership::ForgetNode(const std::string& url) {
  std::lock_guard<std::mutex> l(mu_);
  std::erase_if(elsewhere_, [&](const auto& e) { return e.second.url == url; });
}

Ownership::View Ownership::Cluster() const {
  View v;
  v.map = keeper_.LastMap();
  if (!v.map) return v;
  v.known = true;
  v.age_s = std::chrono::duration<double>(Clock::now() - v.map->read).count();
  for (const auto& [node, url] : v.map->map.holders) {
    if (node != options_.node) v.peers.emplace_back(node, url);
  }
  return v;
}

void Ownership::CountTakeTime(double seconds) {
  take_us_.fetch_add(static_cast<std::int64_t>(seconds * 1e6), std::memory_order_relaxed);
}

Ownership::Counters Ownership::counters() const {
  Counters c;
  c.leases_held = static_cast<std::int64_t>(keeper_.Trusted().size());
  c.takes = takes_.load(std::memory_order_relaxed);
  c.take_seconds = static_cast<double>(take_us_.load(std::memory_order_relaxed)) / 1e6;
  c.losses = losses_.load(std::memory_order_relaxed);
  c.forwards = forwards_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace a3p::server
