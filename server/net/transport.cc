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
  t_conn->phase = ConnState::Phase::kBody;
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
  open_.fetch_add(1, std::memory_order_relaxed);
  Serve(sock);
  open_.fetch_sub(1, std::memory_order_relaxed);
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
  ConnState conn;
  conn.deadline = After(options_.header_timeout);
  t_conn = &conn;
  SSL* ssl = nullptr;
  if (ssl_ctx_ != nullptr) {
    ssl = SSL_new(static_cast<SSL_CTX*>(ssl_ctx_));
    if (ssl != nullptr) SSL_set_fd(ssl, fd);
  }
  const auto stopping = [this] { return svr_sock_ == INVALID_SOCKET; };
  SocketStream stream(fd, ssl,
                      {options_.io_timeout, options_.max_header_bytes, options_.max_headers}, &conn,
                      stopping);
  const bool up = ssl_ctx_ == nullptr || (ssl != nullptr && stream.Handshake());
  for (int served = 0; up && !stopping(); ++served) {
    if (!stream.WaitForRequest(served == 0 ? options_.header_timeout : options_.keep_alive)) {
      break;
    }
    conn = ConnState{};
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
  // Lingering close (nginx's lingering_time and lingering_timeout): the client may still be
  // sending a body the daemon refused; what it sends is read and dropped while it keeps sending
  // (a pause of `linger` ends it), for at most `linger_total`, so that it reads the answer
  // instead of a reset, however large the body.
  ::shutdown(fd, SHUT_WR);
  const SteadyClock::time_point give_up = After(options_.linger_total);
  char scratch[16384];
  for (;;) {
    const SteadyClock::time_point pause_end = std::min(give_up, After(options_.linger));
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, MsUntil(pause_end)) <= 0) break;
    const ssize_t n = ::recv(fd, scratch, sizeof scratch, MSG_DONTWAIT);
    if (n <= 0 && !(n < 0 && (errno == EAGAIN || errno == EINTR))) break;
    if (SteadyClock::now() >= give_up) break;
  }
  ::close(fd);
}

}  // namespace a3p::server
