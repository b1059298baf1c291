// SocketStream: the byte stream of one connection (plain or TLS) that cpp-httplib parses a
// request from and writes its answer to (httplib::Stream). What it holds, per call:
//  - reads are buffered (16 KiB), after the bytes preloaded; a wait for bytes or for room to write
//  lasts at most
//    `io_timeout` and never past the request's deadline (ConnState::deadline): a trickle of one
//    byte a second runs into the deadline, which marks the request 408 (ConnState::refusal);
//  - while the headers are read (ConnState::Phase::kHeaders), what the parser consumes is
//    counted: past `max_header_bytes` or `max_headers` lines a read fails and marks it 431;
//  - a stopping daemon (`stopping()`) ends reads at once and writes within a second;
//  - small writes are kept back until Flush (one send per small answer).
//
// Thread safety: one thread uses a stream (the worker serving its connection).
#pragma once

#include <httplib.h>
#include <openssl/types.h>

#include <chrono>
#include <cstddef>
#include <functional>
#include <string>

#include "a3p/errors.h"
#include "server/net/conn.h"

namespace a3p::server {

using SteadyClock = std::chrono::steady_clock;

// `seconds` from now.
SteadyClock::time_point After(double seconds);
// Milliseconds until `t`, at least 0 (a poll timeout).
int MsUntil(SteadyClock::time_point t);

class SocketStream;

// One request's progress on its connection: what the stream counts and the transport's hooks
// (server/net/transport.h) read and set.
struct ConnState {
  enum class Phase { kHeaders, kBody } phase = Phase::kHeaders;
  SteadyClock::time_point deadline;
  std::size_t header_bytes = 0, header_lines = 0, body_bytes = 0;
  bool close_after = false;            // the answer said Connection: close
  bool answered = false;               // an answer was written for the current request
  bool streaming = false;              // the answer is a stream: every write goes out at once
  bool received = false;               // a byte of the current request arrived
  const HttpError* refusal = nullptr;  // 408 or 431, set by the stream
  double body_timeout = 0.0;           // seconds, from the end of the headers
  int fd = -1;
  SocketStream* stream = nullptr;  // the connection's, for Transport::Streaming's flush
  std::string accept_encoding;  // the request's, hidden from cpp-httplib (server/net/transport.cc)
};

struct StreamLimits {
  double io_timeout = 30.0;  // seconds one read or write may wait without progress
  std::size_t max_header_bytes = 64 << 10;
  std::size_t max_headers = 100;
};

class SocketStream : public httplib::Stream {
 public:
  // `fd` non-blocking; `ssl` null for plain TCP, else an SSL set on `fd`; `ends` the socket's
  // (null: asked of the socket when cpp-httplib wants them). REQUIRES: `state` and `ends`
  // outlive the stream.
  SocketStream(int fd, SSL* ssl, StreamLimits limits, ConnState* state,
               std::function<bool()> stopping, const Endpoints* ends = nullptr);

  bool is_readable() const override;
  bool is_writable() const override;
  ssize_t read(char* ptr, size_t size) override;
  ssize_t write(const char* ptr, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  socket_t socket() const override { return fd_; }

  // Bytes that were read from the socket before the stream was made (the idle loop's): they are
  // read first.
  void Preload(std::string bytes);
  // Whether bytes are here to read without waiting.
  bool Buffered() const;
  // Writes what write() kept back; false when the peer cannot take it. An answer's small writes
  // (its head, then its body) are kept until its end, or 16 KiB, or the answer turns out to be a
  // stream (ConnState::streaming), so that a small answer is one send, not two.
  bool Flush();

 private:
  bool Pending() const;
  ssize_t WriteAll(const char* ptr, std::size_t size);
  int SslWant(int r) const;  // which way to wait after an SSL call returned r (0: an error)
  bool Wait(int events) const;
  ssize_t Fill();

  int fd_;
  SSL* ssl_;
  const Endpoints* ends_;
  StreamLimits limits_;
  ConnState* state_;
  std::function<bool()> stopping_;
  mutable SteadyClock::time_point stop_seen_{};
  char buf_[16384];
  std::size_t pos_ = 0, len_ = 0;
  std::string out_;    // writes kept back (Flush)
  std::string early_;  // Preload's bytes
  std::size_t early_pos_ = 0;
};

// A socket's two ends ("?" and 0 for what is unknown).
Endpoints EndpointsOf(int fd);

}  // namespace a3p::server
