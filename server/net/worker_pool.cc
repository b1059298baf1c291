#include "server/net/worker_pool.h"

#include <algorithm>
#include <chrono>

namespace a3p::server {
namespace {
thread_local bool t_shedding = false;
}  // namespace

WorkerPool::WorkerPool(std::size_t core, std::size_t max, std::function<void()> before_shutdown)
    : core_(std::max<std::size_t>(core, 1)),
      max_(std::max(core_, max)),
      before_shutdown_(std::move(before_shutdown)) {}

bool WorkerPool::Shedding() { return t_shedding; }

void WorkerPool::enqueue(std::function<void()> fn) {
  std::unique_lock<std::mutex> l(mu_);
  Reap();
  if (queue_.size() < idle_) {
    queue_.push_back(std::move(fn));
    cv_.notify_one();
    return;
  }
  if (threads_ < max_) {
    queue_.push_back(std::move(fn));
    const bool extra = threads_ >= core_;
    ++threads_;
    workers_.emplace_back();
    const auto self = std::prev(workers_.end());
    *self = std::thread([this, extra, self] { Work(extra, self); });
    return;
  }
  l.unlock();
  t_shedding = true;
  fn();
  t_shedding = false;
}

void WorkerPool::shutdown() {
  if (before_shutdown_) before_shutdown_();
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  std::list<std::thread> all;
  {
    std::lock_guard<std::mutex> l(mu_);
    all.swap(workers_);
    finished_.clear();  // their threads are in `all`, joined below
  }
  for (std::thread& t : all) t.join();
}

void WorkerPool::Work(bool extra, std::list<std::thread>::iterator self) {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    ++idle_;
    const auto ready = [&] { return stop_ || !queue_.empty(); };
    const bool woke =
        extra ? cv_.wait_for(l, std::chrono::seconds(10), ready) : (cv_.wait(l, ready), true);
    --idle_;
    if (!queue_.empty()) {
      std::function<void()> fn = std::move(queue_.front());
      queue_.pop_front();
      l.unlock();
      fn();
      l.lock();
      continue;
    }
    if (stop_ || (extra && !woke)) {
      --threads_;
      if (!stop_) finished_.push_back(self);  // joined by the next enqueue
      return;
    }
  }
}

void WorkerPool::Reap() {
  for (const auto it : finished_) {
    it->join();
    workers_.erase(it);
  }
  finished_.clear();
}

}  // namespace a3p::server
