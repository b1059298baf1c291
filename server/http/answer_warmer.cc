#include "server/http/answer_warmer.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <map>
#include <utility>

namespace a3p::server {

AnswerWarmer::AnswerWarmer(const ChangeFeed& feed, Warm warm, double quiet, double most_wait,
                           double budget)
    : feed_(feed),
      warm_(std::move(warm)),
      quiet_(quiet),
      most_wait_(most_wait),
      budget_(budget),
      thread_([this] { Run(); }) {}

AnswerWarmer::~AnswerWarmer() { Stop(); }

std::size_t AnswerWarmer::waiting() const {
  const std::uint64_t last = feed_.last();  // first: a change read after it counts as read
  std::lock_guard<std::mutex> l(mu_);
  return waiting_ + (last > read_ ? 1 : 0);
}

void AnswerWarmer::Tell(std::size_t waiting, std::uint64_t read) {
  std::lock_guard<std::mutex> l(mu_);
  waiting_ = waiting;
  read_ = read;
}

void AnswerWarmer::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void AnswerWarmer::Run() {
  // Requests first (as the history's searches: server/service/history_worker.cc).
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  struct Pending {
    std::chrono::steady_clock::time_point first, last;
  };
  std::map<std::pair<std::string, std::string>, Pending> pending;
  std::uint64_t after = feed_.last();
  while (!stop_) {
    const ChangeFeed::Batch b = feed_.Since(after, std::chrono::milliseconds(200));
    const std::chrono::steady_clock::time_point now = std::chrono::steady_clock::now();
    for (const Change& c : b.changes) {
      after = c.seq;
      if (!c.origin.empty()) continue;  // another node's task: that node warms it
      const auto key = std::make_pair(c.robot, c.task);
      if (c.kind == Change::Kind::kDeleted) {
        pending.erase(key);
      } else if (c.kind != Change::Kind::kTableEvent) {  // its kOutcomes change follows
        auto [it, fresh] = pending.try_emplace(key, Pending{now, now});
        if (!fresh) it->second.last = now;
      }
    }
    if (b.lost) after = feed_.last();  // behind: what was dropped is warmed at its next change
    Tell(pending.size(), after);
    // Changes are read in batches: a thread waiting on the feed is woken by every commit, a
    // context switch and a contended lock in the writer's path, where a task waits a second's
    // quiet anyway. The feed keeps far more than one pause's changes.
    if (!b.changes.empty() && !stop_) std::this_thread::sleep_for(coalesce_);
    for (auto it = pending.begin(); it != pending.end() && !stop_;) {
      if (now - it->second.last < quiet_ && now - it->second.first < most_wait_) {
        ++it;
        continue;
      }
      const std::chrono::steady_clock::time_point give_up =
          std::chrono::steady_clock::now() +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(budget_);
      warm_(it->first.first, it->first.second, [this, give_up] {
        return stop_.load(std::memory_order_relaxed) || std::chrono::steady_clock::now() > give_up;
      });
      it = pending.erase(it);
      Tell(pending.size(), after);
    }
  }
}

}  // namespace a3p::server
