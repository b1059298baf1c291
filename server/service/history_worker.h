// HistoryWorker: searches the history points' policies off the write path
// (server/service/history.h): the writer and imports leave a point's model pending and Poke();
// this thread takes each task's pending models under its lock, searches them with no lock held,
// and fills the points in under the lock again, bumping the task's version so cached answers of
// its history are not served stale, then says so (`searched`: once per task and pass, no lock
// held).
//
// Thread safety: Poke() from any thread.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "server/service/task_state.h"

namespace a3p::server {

class HistoryWorker {
 public:
  // `tasks`: the current task states; `next_version`: a fresh TaskState::version; `searched`:
  // some of a task's points got their policies.
  HistoryWorker(std::function<std::vector<std::shared_ptr<TaskState>>()> tasks,
                std::function<std::uint64_t()> next_version,
                std::function<void(TaskState&)> searched);
  ~HistoryWorker();  // cancels the search under way; what is left stays pending
  HistoryWorker(const HistoryWorker&) = delete;
  HistoryWorker& operator=(const HistoryWorker&) = delete;

  // Some task may have pending points.
  void Poke();

 private:
  void Run();
  // One pass over every task's pending points; false when stopping.
  bool Pass();

  std::function<std::vector<std::shared_ptr<TaskState>>()> tasks_;
  std::function<std::uint64_t()> next_version_;
  std::function<void(TaskState&)> searched_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool poked_ = false;
  bool stopping_ = false;
  std::thread thread_;  // last: started once the rest is set up
};

}  // namespace a3p::server
