// Transport: a3pd's connections. cpp-httplib parses and answers requests
// (httplib::Server::process_request), but the connection loop, the socket stream and the worker
// pool are ours, because 0.11's own bound a read only per call (a trickle of one byte a second
// never times out), keep every header line it is sent, close before a refused body is read (the
// client sees a broken pipe, not the 413), and hold a thread for every open connection.
//
// A connection costs a thread only while it holds a request: an event loop (IdleLoop,
// server/net/idle_loop.h) holds it while it is idle, while its request's head trickles in and
// while it is closed; a worker takes it when a head is complete, serves it, keeps it for a moment
// in case its next request follows at once, and gives it back.
//
// What holds per connection:
//  - a request's headers arrive within `header_timeout` of its first byte, its body (and the
//    answer's writing) within `body_timeout` of the headers; no single read or write waits more
//    than `io_timeout`. A late request is answered 408 when nothing of it was answered yet.
//  - headers are at most `max_header_bytes` and `max_headers` lines (431, then closed);
//  - at most `max_per_client` connections per client address: more are answered 429 at once;
//  - at most `max_connections` open: past it, the one idle longest without sending a byte is
//    closed to make room (counted as shed); when every one is sending a request, 503 at once;
//    a refused connection lingers (below) for a second at most, uncounted, so that its request
//    arriving after the answer cannot reset the connection and destroy the answer;
//  - a connection the daemon closes first is closed lingering: its write side shut, unread
//    input read and dropped while the client keeps sending (a pause of `linger` ends it), for at
//    most `linger_total` (a client still sending a refused body, of any size, reads the
//    answer), then closed;
//  - the pool has `threads` workers and grows to `max_workers` when every worker is busy, so a
//    slow request delays no other; past that, a request gets 503 at once;
//  - TLS (`tls_cert`, `tls_key`, PEM) when configured: OpenSSL, TLS 1.2 or later, the handshake
//    under the header deadline (on a worker: the event loop holds TLS connections only between
//    requests).
//
// Thread safety: the hooks (HeadersRead, AnswerWritten, ...) act on the calling worker's own
// connection; they are called from cpp-httplib's handlers, which run on it.
#pragma once

#include <httplib.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "a3p/errors.h"
#include "a3p/status.h"
#include "server/net/conn.h"
#include "server/net/idle_loop.h"

namespace a3p::server {

class WorkerPool;

struct TransportOptions {
  int threads = 128;             // workers kept
  int max_workers = 1024;        // workers at most (one per request being served)
  int max_connections = 16384;   // open connections at most (lowered to the open-file limit)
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

  // Loads the TLS certificate and key, when configured, and fits `max_connections` under the
  // open-file limit (raising its soft value when it can). REQUIRES: called before listening.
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

  struct Counts {
    int open = 0;             // connections open (refused ones not)
    int idle = 0;             // held by the event loop: no request being served
    std::int64_t shed = 0;    // idle connections closed to make room, since start
    int max_connections = 0;  // the cap in force (the open-file limit may lower the option's)
  };
  Counts counts() const;

 private:
  struct Clients;
  bool process_and_close_socket(socket_t sock) override;
  // A new connection: counted, or refused and closed (null).
  std::unique_ptr<Conn> Admit(int fd);
  // Reads what `c` sent, without waiting but for `hold` seconds when nothing came yet (and the
  // TLS handshake's next step): kHead when a worker can answer it now (Conn::in holds a whole
  // head, or too much of one, or the client ended its side after part of one), kMore when the
  // loop should wait for more, kGone when the client is gone.
  enum class Gathered { kHead, kMore, kGone };
  Gathered Gather(Conn& c, double hold);
  // Serves requests on `c` while whole ones come; then parks it or closes it.
  void Serve(std::unique_ptr<Conn> c);
  // Answers a new connection `fd` that is refused (uncounted) at once, without waiting for it,
  // then closes it lingering.
  void Refuse(int fd, const HttpError& e, const std::string& detail);
  // Closes `c` for good and releases its counts.
  void Finish(std::unique_ptr<Conn> c);

  TransportOptions options_;
  void* ssl_ctx_ = nullptr;  // SSL_CTX*, kept opaque so this header needs no OpenSSL
  std::unique_ptr<Clients> clients_;
  std::unique_ptr<IdleLoop> loop_;
  WorkerPool* pool_ = nullptr;  // cpp-httplib's, alive while it listens
  std::atomic<int> open_{0};
  std::atomic<std::int64_t> shed_{0};
  std::atomic<int> refused_{0};  // refused connections lingering
};

}  // namespace a3p::server
