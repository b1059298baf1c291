// Transport: a3pd's connections. cpp-httplib parses and answers requests
// (httplib::Server::process_request), but the connection loop, the socket stream and the worker
// pool are ours, because 0.11's own bound a read only per call (a trickle of one byte a second
// never times out), keep every header line it is sent, close before a refused body is read (the
// client sees a broken pipe, not the 413), and queue connections behind a fixed pool.
//
// What holds per connection:
//  - a request's headers arrive within `header_timeout` of its first byte, its body (and the
//    answer's writing) within `body_timeout` of the headers; no single read or write waits more
//    than `io_timeout`. A late request is answered 408 when nothing of it was answered yet.
//  - headers are at most `max_header_bytes` and `max_headers` lines (431, then closed);
//  - at most `max_per_client` connections per client address: more are answered 429 at once;
//  - a connection the daemon closes first is closed lingering: its write side shut, unread
//    input read and dropped while the client keeps sending (a pause of `linger` ends it), for at
//    most `linger_total` (a client still sending a refused body, of any size, reads the
//    answer), then closed;
//  - the pool has `threads` workers and grows to `max_connections` when every worker is busy,
//    so a slow client delays no other; past that, new connections get 503 at once;
//  - TLS (`tls_cert`, `tls_key`, PEM) when configured: OpenSSL, TLS 1.2 or later, the handshake
//    under the header deadline.
//
// Thread safety: the hooks (HeadersRead, AnswerWritten, ...) act on the calling worker's own
// connection; they are called from cpp-httplib's handlers, which run on it.
#pragma once

#include <httplib.h>

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>

#include "a3p/errors.h"
#include "a3p/status.h"

namespace a3p::server {

struct TransportOptions {
  int threads = 128;             // workers kept
  int max_connections = 1024;    // workers at most (one per open connection)
  int max_per_client = 64;       // open connections per client address; 0: no cap (behind a proxy)
  double header_timeout = 10.0;  // seconds from a request's first byte to the end of its headers
  double body_timeout = 120.0;   // seconds from the headers to the end of the body and answer
  double io_timeout = 30.0;      // seconds one read or write may wait without progress
  double keep_alive = 2.0;       // seconds an idle connection is kept
  double linger = 2.0;           // seconds of silence that end a lingering close
  double linger_total = 30.0;    // seconds a closing connection drains unread input at most
  std::size_t max_header_bytes = 64 << 10;
  std::size_t max_headers = 100;
  std::string tls_cert, tls_key;  // PEM files; both or neither
};

class Transport : public httplib::Server {
 public:
  explicit Transport(TransportOptions options);
  ~Transport() override;

  // Loads the TLS certificate and key, when configured. REQUIRES: called before listening.
  Status Init();
  bool tls() const { return ssl_ctx_ != nullptr; }

  // Hooks for the request handlers, about the calling worker's connection:
  // the headers are read (the body deadline starts);
  static void HeadersRead();
  // the answer was written; `close`: it said Connection: close, so the connection ends;
  static void AnswerWritten(bool close);
  // the answer is a stream (server-sent events) that lasts until its client or the daemon
  // ends it: no deadline for the whole answer, each write still bounded by `io_timeout`;
  static void Streaming();
  // the current request's Accept-Encoding (cpp-httplib is not shown it: it would compress);
  static const std::string& AcceptEncoding();
  // the bytes of the current request's body read so far (the access log's bytes_in).
  static std::size_t BodyBytes();
  // Whether the client of the current request closed its connection (a query it no longer
  // waits for can stop).
  static bool ClientGone();
  // Why the current request failed in the transport (a limit or a deadline), for the error
  // handler's answer; null when it did not.
  static const HttpError* TransportRefusal();

  // Connections a worker serves now (idle keep-alive ones included; refused ones not).
  int open_connections() const { return open_.load(std::memory_order_relaxed); }

 private:
  struct Clients;
  bool process_and_close_socket(socket_t sock) override;
  void Serve(int fd);

  TransportOptions options_;
  void* ssl_ctx_ = nullptr;  // SSL_CTX*, kept opaque so this header needs no OpenSSL
  std::unique_ptr<Clients> clients_;
  std::atomic<int> open_{0};
};

}  // namespace a3p::server
