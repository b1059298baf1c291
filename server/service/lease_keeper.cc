#include "server/service/lease_keeper.h"

#include <algorithm>
#include <cstdio>

namespace a3p::server {

LeaseKeeper::LeaseKeeper(std::unique_ptr<storage::Store> store, Options options,
                         std::function<void(std::int64_t task)> lost)
    : options_(std::move(options)),
      lost_(std::move(lost)),
      store_(std::move(store)),
      url_(options_.url),
      thread_([this] { Run(); }) {}

LeaseKeeper::~LeaseKeeper() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  const Held held = Trusted();
  std::lock_guard<std::mutex> s(store_mu_);
  if (Status st = store_->ReleaseLeases(options_.owner, held); !st.ok()) {
    // Not released: they expire by themselves within ttl, and other nodes take them then.
    std::fprintf(stderr, "a3pd: releasing %zu task leases failed (%s); they expire in %lld ms\n",
                 held.size(), st.ToString().c_str(), static_cast<long long>(options_.ttl.count()));
  }
}

StatusOr<storage::Lease> LeaseKeeper::Take(std::int64_t task) {
  const Clock::time_point asked = Clock::now();
  StatusOr<storage::Lease> lease = [&] {
    std::lock_guard<std::mutex> s(store_mu_);
    return store_->TakeLease(task, options_.owner, url_, options_.ttl.count());
  }();
  if (!lease.ok() || lease->owner != options_.owner || lease->expires_in_ms <= 0) return lease;
  std::lock_guard<std::mutex> l(mu_);
  // What the database granted, counted from before it was asked: never later than its expiry.
  const auto granted = std::min<std::chrono::milliseconds>(
      options_.ttl, std::chrono::milliseconds(lease->expires_in_ms));
  held_[task] = {lease->epoch, asked + granted};
  return lease;
}

void LeaseKeeper::SetUrl(std::string url) {
  std::lock_guard<std::mutex> s(store_mu_);
  url_ = std::move(url);
}

std::optional<std::int64_t> LeaseKeeper::EpochOf(std::int64_t task) const {
  std::lock_guard<std::mutex> l(mu_);
  const auto it = held_.find(task);
  if (it == held_.end() || Clock::now() >= it->second.trusted_until) return std::nullopt;
  return it->second.epoch;
}

LeaseKeeper::Held LeaseKeeper::Trusted() const {
  std::lock_guard<std::mutex> l(mu_);
  Held out;
  const Clock::time_point now = Clock::now();
  for (const auto& [task, mine] : held_) {
    if (now < mine.trusted_until) out.emplace_back(task, mine.epoch);
  }
  return out;
}

std::vector<std::int64_t> LeaseKeeper::RenewOnce(bool* ok) {
  const Held asked_for = Trusted();
  const Clock::time_point asked = Clock::now();
  StatusOr<Held> renewed = Held{};
  if (!asked_for.empty()) {
    std::lock_guard<std::mutex> s(store_mu_);
    renewed = store_->RenewLeases(options_.owner, asked_for, options_.ttl.count());
  }
  if (renewed.ok()) std::sort(renewed->begin(), renewed->end());
  *ok = renewed.ok();
  std::vector<std::int64_t> dropped;
  std::unique_lock<std::mutex> l(mu_);
  if (renewed.ok()) {
    for (const auto& [task, epoch] : *renewed) {
      const auto it = held_.find(task);
      if (it != held_.end() && it->second.epoch == epoch) {
        it->second.trusted_until = asked + options_.ttl;
      }
    }
    // Asked for and not extended: another node's now, or the task is gone.
    for (const auto& [task, epoch] : asked_for) {
      if (!std::binary_search(renewed->begin(), renewed->end(), std::make_pair(task, epoch))) {
        const auto it = held_.find(task);
        if (it != held_.end() && it->second.epoch == epoch) {
          held_.erase(it);
          dropped.push_back(task);
        }
      }
    }
  }
  // Whatever the renewal's outcome: a lease past its trust is given up. (A renewal that waited
  // on a checked write's lock past the lease's expiry still extends it: the database checked the
  // expiry before the wait, and any takeover waits for the same lock. Such a lease is given up
  // here too, and released, so that no node waits a ttl for it.)
  Held given_up;
  const Clock::time_point now = Clock::now();
  for (auto it = held_.begin(); it != held_.end();) {
    if (now >= it->second.trusted_until) {
      dropped.push_back(it->first);
      given_up.emplace_back(it->first, it->second.epoch);
      it = held_.erase(it);
    } else {
      ++it;
    }
  }
  l.unlock();
  if (!given_up.empty()) {
    std::lock_guard<std::mutex> s(store_mu_);
    (void)store_->ReleaseLeases(options_.owner, given_up);  // else they expire by themselves
  }
  return dropped;
}

std::shared_ptr<const LeaseKeeper::Map> LeaseKeeper::LastMap() const {
  std::lock_guard<std::mutex> l(mu_);
  return map_;
}

void LeaseKeeper::ReadMap() {
  const Clock::time_point asked = Clock::now();
  StatusOr<storage::LeaseMap> map = [&] {
    std::lock_guard<std::mutex> s(store_mu_);
    return store_->MapLeases();
  }();
  if (!map.ok()) return;  // the last one stands, and says its age
  auto read = std::make_shared<const Map>(Map{std::move(*map), asked});
  std::lock_guard<std::mutex> l(mu_);
  map_ = std::move(read);
}

void LeaseKeeper::Run() {
  ReadMap();
  std::unique_lock<std::mutex> l(mu_);
  bool ok = true;
  while (!stop_) {
    cv_.wait_for(l, ok ? options_.ttl / 3 : options_.ttl / 10, [&] { return stop_; });
    if (stop_) return;
    l.unlock();
    const bool was_ok = ok;
    const std::vector<std::int64_t> dropped = RenewOnce(&ok);
    if (was_ok && !ok) {  // said once per outage, not at every attempt
      std::fprintf(stderr, "a3pd: renewing task leases failed; trying again every %lld ms\n",
                   static_cast<long long>((options_.ttl / 10).count()));
    }
    if (lost_) {
      for (std::int64_t task : dropped) lost_(task);
    }
    ReadMap();
    l.lock();
  }
}

}  // namespace a3p::server
