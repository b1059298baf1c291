// IdleLoop: one thread and an epoll set that hold every connection while it costs a worker
// nothing: waiting for its next request, sending that request's headers, or being closed.
// Workers get a connection only once a request's head has arrived (server/net/transport.h), so
// idle and slow clients cost a few hundred bytes each, not a thread.
//
// What holds for a parked connection:
//  - plain TCP: its bytes are read here until the head ends (an empty line), or past
//    `max_header_bytes` or `max_headers` lines (the worker answers 431), or the peer ends its
//    side; then it goes to `ready` with those bytes (HeadReady, server/net/conn.h). TLS: it goes
//    to `ready` as soon as bytes arrive; the worker decrypts what came and parks it again while
//    the head is not whole;
//  - it waits for its first byte at most `header_timeout` when it has served nothing yet, else
//    `keep_alive`; from its first byte (Conn::head_since), its head arrives within
//    `header_timeout` or it is answered 408; a silent one is closed without a word;
//  - a lingering close (Linger) drops what the peer still sends while it keeps sending (a pause of
//    `linger` ends it) for at most `linger_total`, so a client still sending a refused body reads
//    the answer instead of a reset;
//  - ShedOne makes room: it ends a lingering close early (the client has its answer; one that
//    holds no place, Conn::counted, is left alone), else
//    closes the connection that has waited longest without sending a byte (one idle between
//    requests counts); never one that is sending a request.
//
// Thread safety: every public method may be called from any thread. `ready` and `finish` are
// called on the loop's thread without its lock held.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "a3p/status.h"
#include "server/net/conn.h"

namespace a3p::server {

struct IdleOptions {
  double header_timeout = 10.0;  // seconds
  double keep_alive = 2.0;       // seconds
  double linger = 2.0;           // seconds
  double linger_total = 30.0;    // seconds
  std::size_t max_header_bytes = 64 << 10;
  std::size_t max_headers = 100;
  std::string late_answer;  // the whole 408 answer, written without waiting
};

class IdleLoop {
 public:
  using Handler = std::function<void(std::unique_ptr<Conn>)>;
  // `ready`: a request's head arrived, serve it. `finish`: the connection is over, close it.
  IdleLoop(IdleOptions options, Handler ready, Handler finish);
  ~IdleLoop();

  Status Start();
  // Closes every connection it holds and returns once its thread ended; later ones are finished
  // at once.
  void Stop();

  void Park(std::unique_ptr<Conn> c);
  // Closes `c` lingering, for at most `total` seconds (`linger_total` when negative).
  // REQUIRES: the write side of `c` may still be open; it is shut here.
  void Linger(std::unique_ptr<Conn> c, double total = -1);
  enum class Shed { kNone, kClosing, kSilent };
  Shed ShedOne();

  std::size_t held() const { return held_.load(std::memory_order_relaxed); }

 private:
  using Clock = std::chrono::steady_clock;
  struct Entry;
  void Run();
  // Closes everything held; later connections are finished at once. Idempotent.
  void FinishAll();
  // `linger_for` < 0: parked; else a lingering close of at most that many seconds.
  void Add(std::unique_ptr<Conn> c, double linger_for);
  void OnEvent(Entry& e, std::uint32_t events, Clock::time_point now);
  void ReadHead(Entry& e, Clock::time_point now);
  // `e` got its first byte: no longer silent, under the header deadline.
  void Heard(Entry& e);
  void Drop(Entry& e, Clock::time_point now);
  // `e` is closing from now: its input is dropped until the lingering close ends.
  void StartLinger(Entry& e, Clock::time_point now, double total);
  void SetDeadline(Entry& e, Clock::time_point t);
  // Takes `e` out of the loop; its connection goes to `out`. REQUIRES: mu_ held.
  void Release(Entry& e, std::vector<std::unique_ptr<Conn>>& out);
  void Expire(Clock::time_point now);

  const IdleOptions options_;
  const Handler ready_, finish_;
  int epoll_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> held_{0};

  std::mutex mu_;
  bool stopped_ = false;  // Stop ran: nothing is held any more
  std::uint64_t next_id_ = 1;
  std::unordered_map<std::uint64_t, std::unique_ptr<Entry>> entries_;
  std::multimap<Clock::time_point, std::uint64_t> deadlines_;
  std::list<std::uint64_t> silent_;   // waiting without a byte since parked, oldest first
  std::list<std::uint64_t> closing_;  // lingering, oldest first
  // What the loop hands on after it let go of mu_.
  std::vector<std::unique_ptr<Conn>> to_serve_, to_finish_;
};

}  // namespace a3p::server
