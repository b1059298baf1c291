// HttpServer: the v1 API of SPEC §4 on cpp-httplib.
//
// One route table (method, path pattern, handler, request and response schema names) is the
// whole API; requests are dispatched by it, not by cpp-httplib's regexes. Before any handler runs:
// the route is matched and its path ids validated, the body's size and content type checked;
// handlers see typed values and answer errors through one mapping (Status -> problem+json).
//
// Connections: cpp-httplib serves one open connection per pool thread, so the pool is sized for
// the robots one daemon serves (`threads`, default 128): with keep-alive, connection 129 waits
// until another closes or idles out (keep-alive timeout). The accept backlog is raised to 1024.
//
// Thread safety: Run() blocks; Stop() may be called from any thread (e.g. a signal handler thread).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "a3p/status.h"
#include "server/metrics.h"
#include "server/service.h"
#include "server/wire.h"

namespace httplib {
class Server;
}

namespace a3p::server {

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 7433;  // 0: any free port
  int threads = 128;
  std::size_t max_body = 16 << 20;  // bytes; larger bodies get 413 (imports are streamed)
  int keep_alive_seconds = 2;       // also bounds how long SIGTERM waits for idle connections
  bool log_requests = true;
  wire::Limits limits;
};

class HttpServer {
 public:
  HttpServer(Service* service, HttpOptions options);
  ~HttpServer();
  // Binds; returns the bound port. REQUIRES: called once, before Run.
  StatusOr<int> Bind();
  // Serves until Stop(); in-flight requests finish.
  Status Run();
  void Stop();

  struct RouteInfo {
    std::string method, pattern;
    std::string request_schema, response_schema;  // schemas/NAME.json; empty: none
  };
  // The route table, for the test that ties it to schemas/openapi.yaml.
  std::vector<RouteInfo> Routes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace a3p::server
