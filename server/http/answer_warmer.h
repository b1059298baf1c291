// AnswerWarmer: computes the answers a dashboard asks for first (a task's table, history,
// policy at r = 1, 21-step risk curve, its row of the fleet comparison) once a task's table or
// history changed, so that
// opening a view finds them in the answer cache instead of waiting for a policy search (a
// 20-pair task's risk curve takes about 0.6 s here; docs/dashboard.md, "Speed").
//
// It follows the change feed. A task is warmed when it has been quiet for `quiet` seconds after
// a change, or `most_wait` seconds after the first change it has not warmed yet (a robot that
// posts all the time): at most once per `most_wait` per task. One thread at a niceness of 10:
// requests keep the CPU first, and with many busy tasks it falls behind rather than taking more
// than one core. Each warming has `budget` seconds and stops with the daemon.
//
// Thread safety: Stop() from any thread.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "server/service/change_feed.h"

namespace a3p::server {

class AnswerWarmer {
 public:
  // `warm`: computes and caches one task's answers; its function says when to give up.
  using Warm = std::function<void(const std::string& robot, const std::string& task,
                                  const std::function<bool()>& cancelled)>;
  AnswerWarmer(const ChangeFeed& feed, Warm warm, double quiet = 1.0, double most_wait = 10.0,
               double budget = 30.0);
  ~AnswerWarmer();  // Stop()
  AnswerWarmer(const AnswerWarmer&) = delete;
  AnswerWarmer& operator=(const AnswerWarmer&) = delete;

  void Stop();
  // Tasks changed and not warmed yet, one more while changes are still unread
  // (a3p_answer_warming_pending): 0 means every change so far has been followed.
  std::size_t waiting() const;

 private:
  void Run();
  void Tell(std::size_t waiting, std::uint64_t read);

  const ChangeFeed& feed_;
  const Warm warm_;
  const std::chrono::duration<double> quiet_, most_wait_, budget_;
  // The pause after reading a batch of changes: a twentieth of `quiet`, at most 50 ms.
  const std::chrono::duration<double> coalesce_ =
      std::min<std::chrono::duration<double>>(quiet_ / 20, std::chrono::milliseconds(50));
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::size_t waiting_ = 0;  // tasks pending, under mu_
  std::uint64_t read_ = 0;   // the last change read, under mu_
  std::thread thread_;
};

}  // namespace a3p::server
