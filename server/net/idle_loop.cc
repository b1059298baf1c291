#include "server/net/idle_loop.h"

#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace a3p::server {
namespace {

std::chrono::steady_clock::duration Secs(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

}  // namespace

struct IdleLoop::Entry {
  std::uint64_t id = 0;
  std::unique_ptr<Conn> conn;
  bool linger = false;        // closing: input is dropped
  bool silent = true;         // no byte since it was parked
  Clock::time_point give_up;  // a lingering close's end
  std::multimap<Clock::time_point, std::uint64_t>::iterator deadline;
  std::list<std::uint64_t>::iterator silent_at;   // when silent
  std::list<std::uint64_t>::iterator closing_at;  // when lingering and holding a place
  bool holds_place = false;                       // in closing_: ending it makes room
};

IdleLoop::IdleLoop(IdleOptions options, Handler ready, Handler finish)
    : options_(options), ready_(std::move(ready)), finish_(std::move(finish)) {}

IdleLoop::~IdleLoop() { Stop(); }

Status IdleLoop::Start() {
  epoll_ = ::epoll_create1(EPOLL_CLOEXEC);
  if (epoll_ < 0) return InternalError(std::string("epoll_create1: ") + std::strerror(errno));
  thread_ = std::thread([this] { Run(); });
  return OkStatus();
}

void IdleLoop::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  FinishAll();
}

void IdleLoop::FinishAll() {
  std::vector<std::unique_ptr<Conn>> all;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (stopped_) return;
    stopped_ = true;
    for (auto& [id, e] : entries_) all.push_back(std::move(e->conn));
    entries_.clear();
    deadlines_.clear();
    silent_.clear();
    closing_.clear();
    held_ = 0;
    for (auto& c : to_serve_) all.push_back(std::move(c));
    for (auto& c : to_finish_) all.push_back(std::move(c));
    to_serve_.clear();
    to_finish_.clear();
  }
  if (epoll_ >= 0) ::close(epoll_);
  epoll_ = -1;
  for (auto& c : all) finish_(std::move(c));
}

void IdleLoop::Park(std::unique_ptr<Conn> c) { Add(std::move(c), -1); }

void IdleLoop::Linger(std::unique_ptr<Conn> c, double total) {
  ::shutdown(c->fd, SHUT_WR);
  Add(std::move(c), total < 0 ? options_.linger_total : total);
}

void IdleLoop::Add(std::unique_ptr<Conn> c, double linger_for) {
  const Clock::time_point now = Clock::now();
  {
    std::lock_guard<std::mutex> l(mu_);
    if (!stopped_ && !stop_) {
      auto owned = std::make_unique<Entry>();
      Entry& e = *owned;
      e.id = next_id_++;
      e.conn = std::move(c);
      epoll_event ev{};
      ev.events = EPOLLIN | EPOLLRDHUP;
      ev.data.u64 = e.id;
      if (::epoll_ctl(epoll_, EPOLL_CTL_ADD, e.conn->fd, &ev) == 0) {
        e.deadline = deadlines_.end();
        if (linger_for >= 0) {
          e.silent = false;
          StartLinger(e, now, linger_for);
        } else {
          e.silent_at = silent_.insert(silent_.end(), e.id);
          const Clock::time_point idle_end =
              e.conn->idle_until != Clock::time_point{}
                  ? e.conn->idle_until
                  : now + Secs(e.conn->served == 0 ? options_.header_timeout : options_.keep_alive);
          SetDeadline(e, idle_end);
          if (!e.conn->in.empty()) Heard(e);  // part of a head came already
        }
        entries_.emplace(e.id, std::move(owned));
        held_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      c = std::move(e.conn);
    }
  }
  finish_(std::move(c));  // stopped, or the socket cannot be watched
}

IdleLoop::Shed IdleLoop::ShedOne() {
  std::vector<std::unique_ptr<Conn>> out;
  Shed what = Shed::kNone;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (stopped_) return Shed::kNone;
    if (!closing_.empty()) {
      what = Shed::kClosing;
      Release(*entries_.at(closing_.front()), out);
    }
    // A silent one whose bytes came but were not read yet is sending: it is told apart by a
    // peek (a few at most, so that a flood of them costs the newcomer little).
    for (int peeks = 0; what == Shed::kNone && !silent_.empty() && peeks < 64; ++peeks) {
      Entry& e = *entries_.at(silent_.front());
      char byte;
      if (::recv(e.conn->fd, &byte, 1, MSG_PEEK | MSG_DONTWAIT) > 0) {
        e.conn->head_since = Clock::now();
        Heard(e);  // the loop reads its bytes at its next turn
        continue;
      }
      what = Shed::kSilent;
      Release(e, out);
    }
  }
  for (auto& c : out) finish_(std::move(c));
  return what;
}

void IdleLoop::StartLinger(Entry& e, Clock::time_point now, double total) {
  e.linger = true;
  e.give_up = now + Secs(total);
  // An uncounted one (a refused newcomer) holds no place: ending it early would make no room.
  e.holds_place = e.conn->counted;
  if (e.holds_place) e.closing_at = closing_.insert(closing_.end(), e.id);
  SetDeadline(e, std::min(e.give_up, now + Secs(options_.linger)));
}

void IdleLoop::SetDeadline(Entry& e, Clock::time_point t) {
  if (e.deadline != deadlines_.end()) deadlines_.erase(e.deadline);
  e.deadline = deadlines_.emplace(t, e.id);
}

void IdleLoop::Release(Entry& e, std::vector<std::unique_ptr<Conn>>& out) {
  ::epoll_ctl(epoll_, EPOLL_CTL_DEL, e.conn->fd, nullptr);
  if (e.deadline != deadlines_.end()) deadlines_.erase(e.deadline);
  if (e.silent) silent_.erase(e.silent_at);
  if (e.holds_place) closing_.erase(e.closing_at);
  out.push_back(std::move(e.conn));
  held_.fetch_sub(1, std::memory_order_relaxed);
  entries_.erase(e.id);  // destroys e
}

void IdleLoop::Run() {
  constexpr int kBatch = 256;
  epoll_event events[kBatch];
  while (!stop_) {
    int wait_ms = 100;  // the longest sleep: Stop is noticed within it
    {
      std::lock_guard<std::mutex> l(mu_);
      if (!deadlines_.empty()) {
        const auto until = std::chrono::duration_cast<std::chrono::milliseconds>(
                               deadlines_.begin()->first - Clock::now())
                               .count();
        wait_ms = static_cast<int>(std::clamp<long long>(until + 1, 0, wait_ms));
      }
    }
    const int n = ::epoll_wait(epoll_, events, kBatch, wait_ms);
    if (n < 0 && errno != EINTR) {
      // Never expected (a bad descriptor or argument): said, and nothing left held for ever.
      std::fprintf(stderr, "a3pd: the connection loop failed (%s): its connections are closed\n",
                   std::strerror(errno));
      return FinishAll();
    }
    std::vector<std::unique_ptr<Conn>> serve, finish;
    {
      std::lock_guard<std::mutex> l(mu_);
      const Clock::time_point now = Clock::now();
      for (int i = 0; i < n; ++i) {
        // Copied out: epoll_event is packed, its u64 is not aligned for a reference.
        const std::uint64_t id = events[i].data.u64;
        const std::uint32_t what = events[i].events;
        auto it = entries_.find(id);
        if (it != entries_.end()) OnEvent(*it->second, what, now);  // else: shed
      }
      Expire(now);
      serve.swap(to_serve_);
      finish.swap(to_finish_);
    }
    for (auto& c : finish) finish_(std::move(c));
    for (auto& c : serve) ready_(std::move(c));
  }
}

void IdleLoop::OnEvent(Entry& e, std::uint32_t events, Clock::time_point now) {
  if (e.linger) return Drop(e, now);
  if (e.conn->ssl != nullptr) {
    // TLS: any byte (or the peer's end) is the worker's to decrypt; it parks the connection
    // again while the head is not whole.
    if ((events & EPOLLIN) != 0) return Release(e, to_serve_);
    return Release(e, to_finish_);
  }
  ReadHead(e, now);
}

void IdleLoop::ReadHead(Entry& e, Clock::time_point now) {
  std::string& in = e.conn->in;
  // One byte past the limit is enough for the worker to refuse the head with 431.
  const std::size_t cap = options_.max_header_bytes + 1;
  const std::size_t had = in.size();
  char buf[4096];
  bool peer_done = false;
  while (in.size() < cap) {
    const ssize_t r = ::recv(e.conn->fd, buf, std::min(sizeof buf, cap - in.size()), MSG_DONTWAIT);
    if (r > 0) {
      in.append(buf, static_cast<std::size_t>(r));
      continue;
    }
    if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) break;
    peer_done = true;  // end of stream or an error
    break;
  }
  if (had == 0 && !in.empty()) {
    e.conn->head_since = now;
    Heard(e);
  }
  if (HeadReady(in, had, options_.max_header_bytes, options_.max_headers))
    return Release(e, to_serve_);
  // A peer that ended its side after part of a request: the worker answers what came (400).
  if (peer_done) return Release(e, in.empty() ? to_finish_ : to_serve_);
}

void IdleLoop::Heard(Entry& e) {
  if (!e.silent) return;
  e.silent = false;
  silent_.erase(e.silent_at);
  SetDeadline(e, e.conn->head_since + Secs(options_.header_timeout));
}

void IdleLoop::Drop(Entry& e, Clock::time_point now) {
  char buf[16384];
  for (int i = 0; i < 64; ++i) {
    const ssize_t r = ::recv(e.conn->fd, buf, sizeof buf, MSG_DONTWAIT);
    if (r > 0) continue;
    if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) break;
    return Release(e, to_finish_);
  }
  if (now >= e.give_up) return Release(e, to_finish_);
  SetDeadline(e, std::min(e.give_up, now + Secs(options_.linger)));
}

void IdleLoop::Expire(Clock::time_point now) {
  while (!deadlines_.empty() && deadlines_.begin()->first <= now) {
    Entry& e = *entries_.at(deadlines_.begin()->second);
    // A TLS session cannot take a plain 408 (it would read as a broken record): closed.
    if (e.linger || e.conn->in.empty() || e.conn->ssl != nullptr) {
      Release(e, to_finish_);
      continue;
    }
    // Part of a request came, not its end, in time: 408, then a lingering close.
    (void)::send(e.conn->fd, options_.late_answer.data(), options_.late_answer.size(),
                 MSG_DONTWAIT | MSG_NOSIGNAL);
    ::shutdown(e.conn->fd, SHUT_WR);
    StartLinger(e, now, options_.linger_total);
  }
}

}  // namespace a3p::server
