#include "server/net/transport.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <unordered_map>

#include "a3p/errors.h"
#include "server/net/socket_stream.h"
#include "server/net/worker_pool.h"

namespace a3p::server {
namespace {

thread_local ConnState* t_conn = nullptr;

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

// A refused connection is closed lingering, for at most this long: closing while its request is
// unread or still on its way would reset the connection, and a reset can destroy the answer
// before the client reads it. Long enough for a request over a slow link; short, because a flood
// of refusals holds these descriptors outside the connection cap.
constexpr double kRefusedLingerSeconds = 1.0;
// Refused connections lingering at once, at most (Init's reserve of descriptors holds them);
// past it, one is closed at once after reading what has arrived.
constexpr int kMaxRefusedLingering = 256;

// A refusal's answer, written at once without waiting for the client.
void SendRefusal(int fd, const HttpError& e, const std::string& detail) {
  const std::string text = RefusalText(e, detail);
  (void)::send(fd, text.data(), text.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
}

// Reads and drops what has arrived, without waiting.
void Drain(int fd) {
  char buf[4096];
  for (int i = 0; i < 64; ++i) {
    if (::recv(fd, buf, sizeof buf, MSG_DONTWAIT) <= 0) return;
  }
}

}  // namespace

struct Transport::Clients {
  std::mutex mu;
  std::unordered_map<std::string, int> open;
};

// ---------------------------------------------------------------------------------------------

Transport::Transport(TransportOptions options)
    : options_(std::move(options)), clients_(std::make_unique<Clients>()) {
  IdleOptions idle{options_.header_timeout,
                   options_.keep_alive,
                   options_.linger,
                   options_.linger_total,
                   options_.max_header_bytes,
                   options_.max_headers,
                   RefusalText(http_errors::kRequestTimeout, "the request did not arrive in time")};
  loop_ = std::make_unique<IdleLoop>(
      idle,
      [this](std::unique_ptr<Conn> c) {
        Conn* raw = c.release();  // std::function needs a copyable task
        pool_->enqueue([this, raw] { Serve(std::unique_ptr<Conn>(raw)); });
      },
      [this](std::unique_ptr<Conn> c) { Finish(std::move(c)); });
  const auto core = static_cast<std::size_t>(std::max(1, options_.threads));
  const auto max = static_cast<std::size_t>(std::max(options_.threads, options_.max_workers));
  new_task_queue = [this, core, max] {
    // The loop hands requests to this pool, so it stops first (WorkerPool::shutdown).
    pool_ = new WorkerPool(core, max, [this] { loop_->Stop(); });
    if (Status s = loop_->Start(); !s.ok())
      std::fprintf(stderr, "a3pd: no event loop (%s): idle connections are closed\n",
                   s.message().c_str());
    return pool_;
  };
  // cpp-httplib's own timeouts only bound what it does outside our stream (nothing, today).
  set_keep_alive_timeout(static_cast<time_t>(options_.keep_alive));
  set_read_timeout(static_cast<time_t>(options_.io_timeout), 0);
  set_write_timeout(static_cast<time_t>(options_.io_timeout), 0);
}

Transport::~Transport() {
  loop_->Stop();
  if (ssl_ctx_ != nullptr) SSL_CTX_free(static_cast<SSL_CTX*>(ssl_ctx_));
}

Status Transport::Init() {
  // Each connection is a descriptor; the rest (database, logs, imports' staging files, the
  // listener) fit in the reserve.
  constexpr rlim_t kReserve = 256 + kMaxRefusedLingering;
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) == 0) {
    const rlim_t want = static_cast<rlim_t>(options_.max_connections) + kReserve;
    if (lim.rlim_cur < want) {
      lim.rlim_cur = std::min(want, lim.rlim_max);
      (void)::setrlimit(RLIMIT_NOFILE, &lim);
      (void)::getrlimit(RLIMIT_NOFILE, &lim);
    }
    if (lim.rlim_cur < want) {
      const int fit = static_cast<int>(std::max<rlim_t>(lim.rlim_cur, 2 * kReserve) - kReserve);
      std::fprintf(stderr,
                   "a3pd: the open-file limit (%llu) holds %d connections, not the %d asked for; "
                   "raise it (ulimit -n, LimitNOFILE=) for more\n",
                   static_cast<unsigned long long>(lim.rlim_cur), fit, options_.max_connections);
      options_.max_connections = fit;
    }
  }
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
  t_conn->phase = ConnState::Phase::kBody;
  t_conn->deadline = After(t_conn->body_timeout);
}

void Transport::Streaming() {
  if (t_conn == nullptr) return;
  t_conn->deadline = SteadyClock::time_point::max();
  t_conn->streaming = true;  // its head goes out now, each part as it is written
  if (t_conn->stream != nullptr) (void)t_conn->stream->Flush();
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

Transport::Counts Transport::counts() const {
  // The loop also holds refused connections while they linger: they are neither open nor idle.
  const int idle = static_cast<int>(loop_->held()) - refused_.load(std::memory_order_relaxed);
  return {open_.load(std::memory_order_relaxed), std::max(idle, 0),
          shed_.load(std::memory_order_relaxed), options_.max_connections};
}

bool Transport::process_and_close_socket(socket_t sock) {
  if (std::unique_ptr<Conn> c = Admit(sock)) Serve(std::move(c));
  return true;
}

std::unique_ptr<Conn> Transport::Admit(int fd) {
  if (WorkerPool::Shedding()) {
    Refuse(fd, http_errors::kUnavailable, "the daemon is at its request limit");
    return nullptr;
  }
  Endpoints ends = EndpointsOf(fd);
  const std::string& peer = ends.remote_ip;
  bool too_many = false;
  {
    std::lock_guard<std::mutex> l(clients_->mu);
    int& n = clients_->open[peer];
    too_many = options_.max_per_client > 0 && n >= options_.max_per_client;
    if (!too_many) ++n;
  }
  if (too_many) {  // refused with the lock let go: the wait is this connection's alone
    Refuse(fd, http_errors::kTooManyRequests,
           "too many connections from this address (at most " +
               std::to_string(options_.max_per_client) + ")");
    return nullptr;
  }
  auto c = std::make_unique<Conn>();
  c->fd = fd;
  c->idle_until = After(options_.header_timeout);  // its first request's first byte
  c->ends = std::move(ends);
  // Counted before the room is made, so that two at once cannot both take the last place.
  if (open_.fetch_add(1, std::memory_order_relaxed) >= options_.max_connections) {
    const IdleLoop::Shed shed = loop_->ShedOne();
    if (shed == IdleLoop::Shed::kSilent) shed_.fetch_add(1, std::memory_order_relaxed);
    if (shed == IdleLoop::Shed::kNone) {
      c->fd = -1;
      Finish(std::move(c));  // uncounted first: while it lingers it holds no place
      Refuse(fd, http_errors::kUnavailable, "the daemon is at its connection limit");
      return nullptr;
    }
  }
  int yes = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  if (ssl_ctx_ != nullptr) {
    c->ssl = SSL_new(static_cast<SSL_CTX*>(ssl_ctx_));
    if (c->ssl == nullptr || SSL_set_fd(c->ssl, fd) != 1) {
      Finish(std::move(c));
      return nullptr;
    }
  }
  return c;
}

Transport::Gathered Transport::Gather(Conn& c, double hold) {
  if (c.in.empty() && hold > 0 && (c.ssl == nullptr || SSL_pending(c.ssl) == 0)) {
    pollfd p{c.fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(std::ceil(hold * 1e3))) <= 0) return Gathered::kMore;
  }
  if (c.ssl != nullptr && !c.handshaken) {
    const int r = SSL_accept(c.ssl);
    if (r != 1)
      return SSL_get_error(c.ssl, r) == SSL_ERROR_WANT_READ ? Gathered::kMore : Gathered::kGone;
    c.handshaken = true;
  }
  // One byte past the limit is enough for the worker to refuse the head with 431.
  const std::size_t cap = options_.max_header_bytes + 1;
  const std::size_t had = c.in.size();
  bool ended = false;
  char buf[16384];
  // Read only while the head is not whole (the loop hands a connection over once it is): no
  // read that would only say "nothing more yet".
  bool ready = HeadReady(c.in, 0, options_.max_header_bytes, options_.max_headers);
  while (!ready) {
    const std::size_t want = std::min(sizeof buf, cap - c.in.size());
    ssize_t n;
    if (c.ssl != nullptr) {
      n = SSL_read(c.ssl, buf, static_cast<int>(want));
      if (n <= 0) {
        ended = SSL_get_error(c.ssl, static_cast<int>(n)) != SSL_ERROR_WANT_READ;
        break;
      }
    } else {
      n = ::recv(c.fd, buf, want, MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) break;
      if (n <= 0) {
        ended = true;
        break;
      }
    }
    c.in.append(buf, static_cast<std::size_t>(n));
    ready = HeadReady(c.in, 0, options_.max_header_bytes, options_.max_headers);  // or past `cap`
  }
  if (had == 0 && !c.in.empty()) c.head_since = SteadyClock::now();
  if (ready) return Gathered::kHead;
  // A client that ended its side after part of a request is answered what came (400).
  if (ended) return c.in.empty() ? Gathered::kGone : Gathered::kHead;
  return Gathered::kMore;
}

void Transport::Refuse(int fd, const HttpError& e, const std::string& detail) {
  SendRefusal(fd, e, detail);
  if (refused_.fetch_add(1, std::memory_order_relaxed) < kMaxRefusedLingering) {
    auto c = std::make_unique<Conn>();
    c->fd = fd;
    c->counted = false;
    return loop_->Linger(std::move(c), kRefusedLingerSeconds);
  }
  refused_.fetch_sub(1, std::memory_order_relaxed);
  ::shutdown(fd, SHUT_WR);
  Drain(fd);
  ::close(fd);
}

void Transport::Finish(std::unique_ptr<Conn> c) {
  if (c->ssl != nullptr) SSL_free(c->ssl);
  if (c->fd >= 0) ::close(c->fd);
  if (!c->counted) {
    refused_.fetch_sub(1, std::memory_order_relaxed);
    return;
  }
  open_.fetch_sub(1, std::memory_order_relaxed);
  std::lock_guard<std::mutex> l(clients_->mu);
  if (--clients_->open[c->ends.remote_ip] == 0) clients_->open.erase(c->ends.remote_ip);
}

void Transport::Serve(std::unique_ptr<Conn> c) {
  if (WorkerPool::Shedding()) {  // every worker is busy: this one runs on the loop's thread
    // (A TLS session is closed without a word: a plain 503 would read as a broken record.)
    if (c->ssl != nullptr) return Finish(std::move(c));
    SendRefusal(c->fd, http_errors::kUnavailable, "the daemon is at its request limit");
    return loop_->Linger(std::move(c), kRefusedLingerSeconds);
  }
  // How long a worker keeps a connection after an answer, for a next request that follows at
  // once (a client's loop of requests): a round trip on a LAN, far below a robot's think time.
  constexpr double kHold = 0.002;
  const int fd = c->fd;
  ConnState conn;
  conn.deadline = After(options_.header_timeout);
  t_conn = &conn;
  const auto stopping = [this] { return svr_sock_ == INVALID_SOCKET; };
  SocketStream stream(fd, c->ssl,
                      {options_.io_timeout, options_.max_header_bytes, options_.max_headers}, &conn,
                      stopping, &c->ends);
  double hold = 0.0;  // the loop and the listener hand a connection over when bytes came
  bool park = false;
  while (!stopping()) {
    if (!stream.Buffered()) {  // else: a pipelined request, already read
      const Gathered g = Gather(*c, hold);
      if (g == Gathered::kMore) park = true;
      if (g != Gathered::kHead) break;
      stream.Preload(std::move(c->in));
      c->in.clear();
    }
    hold = kHold;
    conn = ConnState{};
    conn.fd = fd;
    conn.stream = &stream;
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
    ++c->served;
    c->head_since = {};
    c->idle_until = After(options_.keep_alive);  // the wait for the next request starts
    if (conn.refusal != nullptr && !conn.answered && conn.received) {
      const std::string text = RefusalText(
          *conn.refusal, conn.refusal->http == 408 ? "the request did not arrive in time"
                                                   : "the request headers are too large");
      conn.deadline = After(options_.io_timeout);
      (void)stream.write(text.data(), text.size());
    }
    if (!stream.Flush()) break;  // the answer's writes were kept back until its end
    if (!ok || closed || conn.close_after || conn.refusal != nullptr) break;
  }
  t_conn = nullptr;
  if (park && !stopping()) return loop_->Park(std::move(c));
  if (c->ssl != nullptr && c->handshaken) (void)SSL_shutdown(c->ssl);  // close_notify, no wait
  // Lingering close (nginx's lingering_time and lingering_timeout), in the loop.
  loop_->Linger(std::move(c));
}

}  // namespace a3p::server
