// WorkerPool: the task queue cpp-httplib hands accepted connections to, and the event loop
// connections whose request has arrived (one task = one connection, served until it is idle).
// `core` workers are kept; while every one is busy, more are made, up to `max`, and those extra
// ones end after 10 s idle. When `max` are busy, the task runs at once on the calling thread
// (the accepting one or the loop's) with Shedding() true, so that it answers 503 and closes
// without waiting for anything (server/net/transport.cc) and a flood never queues a request
// behind slow ones.
//
// Thread safety: enqueue and shutdown may be called from any thread.
#pragma once

#include <httplib.h>

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <thread>
#include <vector>

namespace a3p::server {

class WorkerPool : public httplib::TaskQueue {
 public:
  // `before_shutdown` runs first in shutdown (what feeds the pool stops before it does).
  WorkerPool(std::size_t core, std::size_t max, std::function<void()> before_shutdown = {});
  ~WorkerPool() override = default;

  void enqueue(std::function<void()> fn) override;
  // Runs the queued tasks to their end, then joins every worker.
  void shutdown() override;

  // True on the calling thread while it runs a task the pool had no room for.
  static bool Shedding();

 private:
  void Work(bool extra, std::list<std::thread>::iterator self);
  void Reap();  // REQUIRES: mu_ held

  const std::size_t core_, max_;
  const std::function<void()> before_shutdown_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  std::list<std::thread> workers_;
  std::vector<std::list<std::thread>::iterator> finished_;  // extra workers that ended
  std::size_t threads_ = 0, idle_ = 0;
  bool stop_ = false;
};

}  // namespace a3p::server
