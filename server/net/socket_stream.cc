#include "server/net/socket_stream.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace a3p::server {
namespace {

void Address(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage a{};
  socklen_t n = sizeof a;
  const int r = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &n)
                     : ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  if (r != 0) return;
  char text[INET6_ADDRSTRLEN] = "";
  if (a.ss_family == AF_INET) {
    const auto* v4 = reinterpret_cast<sockaddr_in*>(&a);
    ::inet_ntop(AF_INET, &v4->sin_addr, text, sizeof text);
    port = ntohs(v4->sin_port);
  } else if (a.ss_family == AF_INET6) {
    const auto* v6 = reinterpret_cast<sockaddr_in6*>(&a);
    ::inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof text);
    port = ntohs(v6->sin6_port);
  }
  ip = text;
}

}  // namespace

SteadyClock::time_point After(double seconds) {
  return SteadyClock::now() +
         std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(seconds));
}

int MsUntil(SteadyClock::time_point t) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(t - SteadyClock::now()).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, 1 << 30));
}

Endpoints EndpointsOf(int fd) {
  Endpoints e;
  Address(fd, true, e.remote_ip, e.remote_port);
  Address(fd, false, e.local_ip, e.local_port);
  if (e.remote_ip.empty()) e.remote_ip = "?";
  return e;
}

SocketStream::SocketStream(int fd, SSL* ssl, StreamLimits limits, ConnState* state,
                           std::function<bool()> stopping, const Endpoints* ends)
    : fd_(fd),
      ssl_(ssl),
      ends_(ends),
      limits_(limits),
      state_(state),
      stopping_(std::move(stopping)) {}

void SocketStream::Preload(std::string bytes) {
  early_ = std::move(bytes);
  early_pos_ = 0;
}

bool SocketStream::Buffered() const { return !early_.empty() || pos_ < len_ || Pending(); }

bool SocketStream::is_readable() const { return Buffered() || Wait(POLLIN); }
bool SocketStream::is_writable() const { return Wait(POLLOUT); }

ssize_t SocketStream::read(char* ptr, size_t size) {
  const char* from;
  std::size_t avail;
  const bool early = early_pos_ < early_.size();
  if (early) {
    from = early_.data() + early_pos_;
    avail = early_.size() - early_pos_;
    state_->received = true;
  } else {
    if (pos_ == len_) {
      const ssize_t n = Fill();
      if (n <= 0) return n;
    }
    from = buf_ + pos_;
    avail = len_ - pos_;
  }
  const std::size_t n = std::min(size, avail);
  if (state_->phase == ConnState::Phase::kHeaders) {
    state_->header_bytes += n;
    state_->header_lines += static_cast<std::size_t>(std::count(from, from + n, '\n'));
    if (state_->header_bytes > limits_.max_header_bytes ||
        state_->header_lines > limits_.max_headers + 1) {
      state_->refusal = &http_errors::kHeadersTooLarge;
      return -1;
    }
  } else {
    state_->body_bytes += n;
  }
  std::memcpy(ptr, from, n);
  if (early) {
    early_pos_ += n;
    if (early_pos_ == early_.size()) {
      early_.clear();
      early_pos_ = 0;
    }
  } else {
    pos_ += n;
  }
  return static_cast<ssize_t>(n);
}

ssize_t SocketStream::write(const char* ptr, size_t size) {
  constexpr std::size_t kKeep = 16384;
  if (!state_->streaming && out_.size() + size <= kKeep) {
    out_.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  if (!Flush()) return -1;
  return WriteAll(ptr, size);
}

bool SocketStream::Flush() {
  if (out_.empty()) return true;
  const ssize_t n = WriteAll(out_.data(), out_.size());
  const bool ok = n == static_cast<ssize_t>(out_.size());
  out_.clear();
  return ok;
}

ssize_t SocketStream::WriteAll(const char* ptr, std::size_t size) {
  std::size_t done = 0;
  while (done < size) {
    ssize_t n;
    int want = POLLOUT;
    if (ssl_ != nullptr) {
      n = SSL_write(ssl_, ptr + done,
                    static_cast<int>(std::min<std::size_t>(size - done, 1 << 20)));
      if (n <= 0) want = SslWant(static_cast<int>(n));
    } else {
      n = ::send(fd_, ptr + done, size - done, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) want = 0;
    }
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (want == 0 || !Wait(want)) return done > 0 ? static_cast<ssize_t>(done) : -1;
  }
  return static_cast<ssize_t>(done);
}

void SocketStream::get_remote_ip_and_port(std::string& ip, int& port) const {
  if (ends_ == nullptr) return Address(fd_, true, ip, port);
  ip = ends_->remote_ip;
  port = ends_->remote_port;
}
void SocketStream::get_local_ip_and_port(std::string& ip, int& port) const {
  if (ends_ == nullptr) return Address(fd_, false, ip, port);
  ip = ends_->local_ip;
  port = ends_->local_port;
}

bool SocketStream::Pending() const { return ssl_ != nullptr && SSL_pending(ssl_) > 0; }

int SocketStream::SslWant(int r) const {
  switch (SSL_get_error(ssl_, r)) {
    case SSL_ERROR_WANT_READ:
      return POLLIN;
    case SSL_ERROR_WANT_WRITE:
      return POLLOUT;
    default:
      return 0;
  }
}

bool SocketStream::Wait(int events) const {
  const SteadyClock::time_point end = std::min(state_->deadline, After(limits_.io_timeout));
  for (;;) {
    if (stopping_()) {
      if (stop_seen_ == SteadyClock::time_point{}) stop_seen_ = SteadyClock::now();
      if (events == POLLIN || SteadyClock::now() - stop_seen_ > std::chrono::seconds(1))
        return false;
    }
    pollfd p{fd_, static_cast<short>(events), 0};
    const int r = ::poll(&p, 1, std::min(100, MsUntil(end)));
    if (r > 0) return true;
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return false;
    if (SteadyClock::now() < end) continue;
    if (SteadyClock::now() >= state_->deadline && state_->refusal == nullptr)
      state_->refusal = &http_errors::kRequestTimeout;
    return false;
  }
}

ssize_t SocketStream::Fill() {
  // What was written goes out before waiting for the peer, who may wait for it (100 Continue).
  if (!Flush()) return -1;
  pos_ = len_ = 0;
  for (;;) {
    ssize_t n;
    int want = POLLIN;
    if (ssl_ != nullptr) {
      n = SSL_read(ssl_, buf_, sizeof buf_);
      if (n <= 0) {
        want = SslWant(static_cast<int>(n));
        if (SSL_get_error(ssl_, static_cast<int>(n)) == SSL_ERROR_ZERO_RETURN) return 0;
      }
    } else {
      n = ::recv(fd_, buf_, sizeof buf_, MSG_DONTWAIT);
      if (n == 0) return 0;
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return -1;
    }
    if (n > 0) {
      state_->received = true;
      len_ = static_cast<std::size_t>(n);
      return n;
    }
    if (want == 0 || !Wait(want)) return -1;
  }
}

}  // namespace a3p::server
