#include "server/service/history_worker.h"

#include <utility>

namespace a3p::server {

HistoryWorker::HistoryWorker(std::function<std::vector<std::shared_ptr<TaskState>>()> tasks,
                             std::function<std::uint64_t()> next_version)
    : tasks_(std::move(tasks)),
      next_version_(std::move(next_version)),
      thread_([this] { Run(); }) {}

HistoryWorker::~HistoryWorker() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void HistoryWorker::Poke() {
  {
    std::lock_guard<std::mutex> l(mu_);
    poked_ = true;
  }
  cv_.notify_one();
}

bool HistoryWorker::Idle() const {
  std::lock_guard<std::mutex> l(mu_);
  return !poked_ && !busy_;
}

std::int64_t HistoryWorker::searched() const {
  std::lock_guard<std::mutex> l(mu_);
  return searched_;
}

void HistoryWorker::Run() {
  for (;;) {
    {
      std::unique_lock<std::mutex> l(mu_);
      cv_.wait(l, [this] { return poked_ || stopping_; });
      if (stopping_) return;
      poked_ = false;
      busy_ = true;
    }
    const bool go_on = Pass();
    {
      std::lock_guard<std::mutex> l(mu_);
      busy_ = false;
    }
    if (!go_on) return;
  }
}

bool HistoryWorker::Pass() {
  for (const std::shared_ptr<TaskState>& t : tasks_()) {
    std::vector<std::pair<std::int64_t, std::shared_ptr<const PendingPolicies>>> pending;
    {
      std::lock_guard<std::mutex> l(t->mu);
      pending = t->history.Pending();
    }
    for (const auto& [log_id, model] : pending) {
      {
        std::lock_guard<std::mutex> l(mu_);
        if (stopping_) return false;
      }
      const auto policies = History::Search(*model);  // no lock held: the writer goes on
      {
        std::lock_guard<std::mutex> l(t->mu);
        t->history.Fill(log_id, policies);
        t->version = next_version_();
      }
      std::lock_guard<std::mutex> l(mu_);
      ++searched_;
    }
  }
  return true;
}

}  // namespace a3p::server
