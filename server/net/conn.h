// Conn: one client connection. It is owned by one side at a time: the idle loop while it waits
// for a request or is being closed (server/net/idle_loop.h), a worker while it serves one
// (server/net/transport.h). Whoever ends it hands it to the transport's finish step, which
// closes the socket and releases the client's count.
#pragma once

#include <openssl/types.h>

#include <chrono>
#include <cstddef>
#include <string>

namespace a3p::server {

// A connection's two ends, read once when it is accepted (not per request: two system calls).
struct Endpoints {
  std::string remote_ip = "?", local_ip;
  int remote_port = 0, local_port = 0;
};

struct Conn {
  int fd = -1;
  SSL* ssl = nullptr;       // TLS session (null for plain TCP), kept from request to request
  bool handshaken = false;  // the TLS handshake is done
  Endpoints ends;           // ends.remote_ip: the client's address, for the per-address cap
  std::string in;           // bytes of the next request read before a worker parses it
  std::chrono::steady_clock::time_point head_since{};  // when `in` got its first byte
  // While it waits for a request (no byte of it yet): the end of that wait, set once per wait
  // (at accept, after each answer), so that parking it again (a TLS handshake or record that
  // comes a byte at a time) never extends it.
  std::chrono::steady_clock::time_point idle_until{};
  int served = 0;  // requests answered on it
  // Holds a place in the transport's counts (open, per address). A refused newcomer does not:
  // it only lingers until its answer is read.
  bool counted = true;
};

// Whether `in` holds a request's whole head (up to its empty line), or more than a head may be
// (`max_bytes`, `max_lines`): either way a worker can answer it now (the request, or 431).
// `from`: bytes of `in` already known to hold no end of a head.
bool HeadReady(const std::string& in, std::size_t from, std::size_t max_bytes,
               std::size_t max_lines);

}  // namespace a3p::server
