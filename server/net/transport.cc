#include "server/net/transport.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>
#include <unordered_map>

#include "a3p/errors.h"
#include "server/net/worker_pool.h"

namespace a3p::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

SteadyClock::time_point After(double seconds) {
  return SteadyClock::now() +
         std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(seconds));
}

// Milliseconds until `t`, at least 0.
int MsUntil(SteadyClock::time_point t) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(t - SteadyClock::now()).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, 1 << 30));
}

// The state of the connection a worker serves, for the hooks.
struct Conn {
  enum class Phase { kHeaders, kBody } phase = Phase::kHeaders;
  SteadyClock::time_point deadline;
  std::size_t header_bytes = 0, header_lines = 0, body_bytes = 0;
  bool close_after = false;  // the answer said Connection: close
  bool answered = false;     // an answer was written for the current request
  bool received = false;     // a byte of the current request arrived
  const HttpError* refusal = nullptr;
  double body_timeout = 0.0;  // seconds, from the end of the headers
  int fd = -1;
  std::string accept_encoding;  // the request's, hidden from cpp-httplib (see Serve)
};

thread_local Conn* t_conn = nullptr;

std::string RefusalText(const HttpError& e, const std::string& detail) {
  std::string body = R"({"type":"urn:a3p:problem:)" + std::string(StatusCodeName(e.code)) +
                     R"(","title":")" + std::string(e.title) + R"(","status":)" +
                     std::to_string(e.http) + R"(,"detail":")" + detail + R"(","code":")" +
                     std::string(StatusCodeName(e.code)) + "\"}";
  return "HTTP/1.1 " + std::to_string(e.http) + " " + std::string(e.title) +
         "\r\nContent-Type: application/problem+json\r\nConnection: close\r\n" +
         (e.http == 429 || e.http == 503 ? "Retry-After: 1\r\n" : "") +
         "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

// Reads what has arrived without waiting, so that closing does not reset the connection while
// the client's request is unread (a reset can destroy the answer before the client reads it).
void DrainNow(int fd) {
  char buf[4096];
  for (int i = 0; i < 64 && ::recv(fd, buf, sizeof buf, MSG_DONTWAIT) > 0; ++i) {
  }
}

// An answer written at once, without waiting for the client, then the connection closed.
void RefuseAndClose(int fd, const HttpError& e, const std::string& detail) {
  const std::string text = RefusalText(e, detail);
  (void)::send(fd, text.data(), text.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  ::shutdown(fd, SHUT_WR);
  DrainNow(fd);
  ::close(fd);
}

std::string PeerAddress(int fd) {
  sockaddr_storage a{};
  socklen_t n = sizeof a;
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) return "?";
  char text[INET6_ADDRSTRLEN] = "?";
  if (a.ss_family == AF_INET) {
    ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&a)->sin_addr, text, sizeof text);
  } else if (a.ss_family == AF_INET6) {
    ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&a)->sin6_addr, text, sizeof text);
  }
  return text;
}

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

// The socket stream cpp-httplib parses from: buffered, every wait bounded by the request's
// deadline and the per-call I/O timeout, header limits counted on what the parser consumes.
class ConnStream : public httplib::Stream {
 public:
  ConnStream(int fd, SSL* ssl, const TransportOptions& o, Conn* conn,
             std::function<bool()> stopping)
      : fd_(fd), ssl_(ssl), options_(o), conn_(conn), stopping_(std::move(stopping)) {}

  bool is_readable() const override { return pos_ < len_ || Pending() || Wait(POLLIN); }
  bool is_writable() const override { return Wait(POLLOUT); }

  ssize_t read(char* ptr, size_t size) override {
    if (pos_ == len_) {
      const ssize_t n = Fill();
      if (n <= 0) return n;
    }
    const std::size_t n = std::min(size, len_ - pos_);
    if (conn_->phase == Conn::Phase::kHeaders) {
      conn_->header_bytes += n;
      conn_->header_lines +=
          static_cast<std::size_t>(std::count(buf_ + pos_, buf_ + pos_ + n, '\n'));
      if (conn_->header_bytes > options_.max_header_bytes ||
          conn_->header_lines > options_.max_headers + 1) {
        conn_->refusal = &http_errors::kHeadersTooLarge;
        return -1;
      }
    } else {
      conn_->body_bytes += n;
    }
    std::memcpy(ptr, buf_ + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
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

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    Address(fd_, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    Address(fd_, false, ip, port);
  }
  socket_t socket() const override { return fd_; }

  // Waits for the first byte of the next request, at most `seconds`, in short slices so that
  // a stopping daemon is noticed. False when none comes or the peer closed.
  bool WaitForRequest(double seconds, const std::function<bool()>& stopping) {
    if (pos_ < len_ || Pending()) return true;
    const SteadyClock::time_point end = After(seconds);
    while (!stopping()) {
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, std::min(100, MsUntil(end)));
      if (r > 0) return (p.revents & POLLIN) != 0;
      if (r < 0 && errno != EINTR) return false;
      if (SteadyClock::now() >= end) return false;
    }
    return false;
  }

  // TLS handshake under the header deadline.
  bool Handshake() {
    for (;;) {
      const int r = SSL_accept(ssl_);
      if (r == 1) return true;
      const int want = SslWant(r);
      if (want == 0 || !Wait(want)) return false;
    }
  }

 private:
  bool Pending() const { return ssl_ != nullptr && SSL_pending(ssl_) > 0; }

  // Which way to wait after an SSL call returned `r` (0: a real error).
  int SslWant(int r) const {
    switch (SSL_get_error(ssl_, r)) {
      case SSL_ERROR_WANT_READ:
        return POLLIN;
      case SSL_ERROR_WANT_WRITE:
        return POLLOUT;
      default:
        return 0;
    }
  }

  // Waits until the socket is ready, at most the I/O timeout and the request's deadline, in
  // slices so that a stopping daemon gives up reading at once and writing after a second.
  bool Wait(int events) const {
    const SteadyClock::time_point end = std::min(conn_->deadline, After(options_.io_timeout));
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
      if (SteadyClock::now() >= conn_->deadline && conn_->refusal == nullptr)
        conn_->refusal = &http_errors::kRequestTimeout;
      return false;
    }
  }

  ssize_t Fill() {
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
        conn_->received = true;
        len_ = static_cast<std::size_t>(n);
        return n;
      }
      if (want == 0 || !Wait(want)) return -1;
    }
  }

  int fd_;
  SSL* ssl_;
  const TransportOptions& options_;
  Conn* conn_;
  std::function<bool()> stopping_;
  mutable SteadyClock::time_point stop_seen_{};
  char buf_[16384];
  std::size_t pos_ = 0, len_ = 0;
};

}  // namespace

struct Transport::Clients {
  std::mutex mu;
  std::unordered_map<std::string, int> open;
};

// ---------------------------------------------------------------------------------------------

Transport::Transport(TransportOptions options)
    : options_(std::move(options)), clients_(std::make_unique<Clients>()) {
  const auto core = static_cast<std::size_t>(std::max(1, options_.threads));
  const auto max = static_cast<std::size_t>(std::max(options_.threads, options_.max_connections));
  new_task_queue = [core, max] { return new WorkerPool(core, max); };
  // cpp-httplib's own timeouts only bound what it does outside our stream (nothing, today).
  set_keep_alive_timeout(static_cast<time_t>(options_.keep_alive));
  set_read_timeout(static_cast<time_t>(options_.io_timeout), 0);
  set_write_timeout(static_cast<time_t>(options_.io_timeout), 0);
}

Transport::~Transport() {
  if (ssl_ctx_ != nullptr) SSL_CTX_free(static_cast<SSL_CTX*>(ssl_ctx_));
}

Status Transport::Init() {
  if (options_.tls_cert.empty() && options_.tls_key.empty()) return OkStatus();
  if (options_.tls_cert.empty() || options_.tls_key.empty())
    return InvalidArgumentError("TLS needs both --tls-cert and --tls-key");
  SSL_CTX* ctx = SSL_CTX_new(TLS_server_method());
  if (ctx == nullptr) return InternalError("cannot make a TLS context");
  SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
  SSL_CTX_set_options(ctx, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION);
  auto fail = [&](const std::string& what) {
    char err[256] = "";
    ERR_error_string_n(ERR_get_error(), err, sizeof err);
    SSL_CTX_free(ctx);
    return InvalidArgumentError(what + ": " + err);
  };
  if (SSL_CTX_use_certificate_chain_file(ctx, options_.tls_cert.c_str()) != 1)
    return fail("cannot read the TLS certificate " + options_.tls_cert);
  if (SSL_CTX_use_PrivateKey_file(ctx, options_.tls_key.c_str(), SSL_FILETYPE_PEM) != 1)
    return fail("cannot read the TLS key " + options_.tls_key);
  if (SSL_CTX_check_private_key(ctx) != 1)
    return fail("the TLS key does not match the certificate");
  ssl_ctx_ = ctx;
  return OkStatus();
}

void Transport::HeadersRead() {
  if (t_conn == nullptr) return;
  t_conn->phase = Conn::Phase::kBody;
  t_conn->deadline = After(t_conn->body_timeout);
}

void Transport::Streaming() {
  if (t_conn == nullptr) return;
  t_conn->deadline = SteadyClock::time_point::max();
}

void Transport::AnswerWritten(bool close) {
  if (t_conn == nullptr) return;
  t_conn->answered = true;
  t_conn->close_after |= close;
}

bool Transport::ClientGone() {
  if (t_conn == nullptr || t_conn->fd < 0) return false;
  pollfd p{t_conn->fd, POLLRDHUP, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
}

const std::string& Transport::AcceptEncoding() {
  static const std::string kNone;
  return t_conn == nullptr ? kNone : t_conn->accept_encoding;
}

std::size_t Transport::BodyBytes() { return t_conn == nullptr ? 0 : t_conn->body_bytes; }

const HttpError* Transport::TransportRefusal() {
  return t_conn == nullptr ? nullptr : t_conn->refusal;
}

bool Transport::process_and_close_socket(socket_t sock) {
  if (WorkerPool::Shedding()) {
    RefuseAndClose(sock, http_errors::kUnavailable, "the daemon is at its connection limit");
    return true;
  }
  const std::string peer = PeerAddress(sock);
  {
    std::lock_guard<std::mutex> l(clients_->mu);
    int& n = clients_->open[peer];
    if (options_.max_per_client > 0 && n >= options_.max_per_client) {
      if (n == 0) clients_->open.erase(peer);
      RefuseAndClose(sock, http_errors::kTooManyRequests,
                     "too many connections from this address (at most " +
                         std::to_string(options_.max_per_client) + ")");
      return true;
    }
    ++n;
  }
  Serve(sock);
  {
    std::lock_guard<std::mutex> l(clients_->mu);
    if (--clients_->open[peer] == 0) clients_->open.erase(peer);
  }
  return true;
}

void Transport::Serve(int fd) {
  int yes = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  Conn conn;
  conn.deadline = After(options_.header_timeout);
  t_conn = &conn;
  SSL* ssl = nullptr;
  if (ssl_ctx_ != nullptr) {
    ssl = SSL_new(static_cast<SSL_CTX*>(ssl_ctx_));
    if (ssl != nullptr) SSL_set_fd(ssl, fd);
  }
  const auto stopping = [this] { return svr_sock_ == INVALID_SOCKET; };
  ConnStream stream(fd, ssl, options_, &conn, stopping);
  const bool up = ssl_ctx_ == nullptr || (ssl != nullptr && stream.Handshake());
  for (int served = 0; up && !stopping(); ++served) {
    if (!stream.WaitForRequest(served == 0 ? options_.header_timeout : options_.keep_alive,
                               stopping)) {
      break;
    }
    conn = Conn{};
    conn.fd = fd;
    conn.deadline = After(options_.header_timeout);  // HeadersRead moves it to the body's
    conn.body_timeout = options_.body_timeout;
    bool closed = false;
    // cpp-httplib would compress answers itself, with brotli at its slowest quality (0.4 s for a
    // 230 kB answer): the header is taken away before it sees it, and the dispatcher compresses
    // (server/http/browser.h).
    const bool ok = process_request(stream, stopping(), closed, [](httplib::Request& req) {
      if (t_conn != nullptr) t_conn->accept_encoding = req.get_header_value("Accept-Encoding");
      req.headers.erase("Accept-Encoding");
    });
    if (conn.refusal != nullptr && !conn.answered && conn.received) {
      const std::string text = RefusalText(
          *conn.refusal, conn.refusal->http == 408 ? "the request did not arrive in time"
                                                   : "the request headers are too large");
      conn.deadline = After(options_.io_timeout);
      (void)stream.write(text.data(), text.size());
    }
    if (!ok || closed || conn.close_after || conn.refusal != nullptr) break;
  }
  t_conn = nullptr;
  if (ssl != nullptr) {
    (void)SSL_shutdown(ssl);  // close_notify, without waiting for the peer's
    SSL_free(ssl);
  }
  // Lingering close: the client may still be sending a body the daemon refused.
  ::shutdown(fd, SHUT_WR);
  const SteadyClock::time_point linger_end = After(options_.linger);
  std::size_t drained = 0;
  char scratch[16384];
  while (drained < (std::size_t{64} << 20)) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, MsUntil(linger_end)) <= 0) break;
    const ssize_t n = ::recv(fd, scratch, sizeof scratch, MSG_DONTWAIT);
    if (n <= 0 && !(n < 0 && (errno == EAGAIN || errno == EINTR))) break;
    if (n > 0) drained += static_cast<std::size_t>(n);
  }
  ::close(fd);
}

}  // namespace a3p::server
