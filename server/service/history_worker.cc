#include "server/service/history_worker.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <exception>
#include <optional>
#include <utility>

namespace a3p::server {

HistoryWorker::HistoryWorker(std::function<std::vector<std::shared_ptr<TaskState>>()> tasks,
                             std::function<std::uint64_t()> next_version,
                             std::function<void(TaskState&)> searched)
    : tasks_(std::move(tasks)),
      next_version_(std::move(next_version)),
      searched_(std::move(searched)),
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

void HistoryWorker::Run() {
  // Queries first: the searches yield the CPU to request threads (a niceness of 10 for this
  // thread only; lowering one's own priority needs no privilege, and a failure changes nothing).
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  for (;;) {
    {
      std::unique_lock<std::mutex> l(mu_);
      cv_.wait(l, [this] { return poked_ || stopping_; });
      if (stopping_) return;
      poked_ = false;
    }
    if (!Pass()) return;
  }
}

bool HistoryWorker::Pass() {
  const std::function<bool()> stopping = [this] {
    std::lock_guard<std::mutex> l(mu_);
    return stopping_;
  };
  for (const std::shared_ptr<TaskState>& t : tasks_()) {
    std::vector<std::shared_ptr<const PendingPolicies>> pending;
    {
      std::lock_guard<std::mutex> l(t->mu);
      pending = t->history.Pending();
    }
    bool filled = false;
    for (const std::shared_ptr<const PendingPolicies>& model : pending) {
      // No lock held: the writer goes on. A model the search cannot take (it throws) gets no
      // policies, as it would every time.
      std::optional<std::vector<SearchedPolicy>> policies;
      try {
        policies = History::Search(*model, stopping);
      } catch (const std::exception&) {
        policies.emplace();
      }
      if (!policies) return false;  // stopping: what is left stays pending
      std::lock_guard<std::mutex> l(t->mu);
      if (t->history.Fill(model, *policies)) {
        t->history_version = next_version_();
        filled = true;
      }
    }
    if (filled) searched_(*t);
  }
  return true;
}

}  // namespace a3p::server
