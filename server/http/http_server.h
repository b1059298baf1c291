// HttpServer: the transport of the v1 API (docs/api.md) on cpp-httplib. Requests are dispatched
// by the route table (server/http/routes.h), not by cpp-httplib's regexes. Before a handler runs,
// the dispatcher matches the route (404, or 405 with Allow), validates the path ids, refuses
// unknown or repeated query parameters, and reads a JSON body (content type 415, size 413);
// answers of cacheable routes come from the answer cache when the task has not changed. Every
// error is problem+json, a handler's exception too (500).
//
// Connections: server/net/transport.h (deadlines, header limits, per-client caps, the elastic pool,
// lingering close, TLS). Before a body is read, a request with both Content-Length and
// Transfer-Encoding, or with a Transfer-Encoding other than chunked, is refused (400): behind a
// proxy that reads them differently it could smuggle a request. The accept backlog is 1024.
//
// Thread safety: Run() blocks; Stop() may be called from any thread (e.g. a signal handler thread).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "a3p/status.h"
#include "server/net/transport.h"
#include "server/service/service.h"
#include "server/wire/limits.h"

namespace a3p::server {

class Auth;

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 7433;  // 0: any free port
  TransportOptions transport;
  double query_budget = 1.0;  // seconds a query may compute (policy, decision, risk curve)
  bool log_requests = true;
  Limits limits;
  // Origins whose pages may call the API from a browser (CORS); "*": any. Empty: none (the
  // dashboard a3pd serves itself needs none: same origin).
  std::vector<std::string> cors_origins;
};

class HttpServer {
 public:
  // `auth` null: no tokens are ever asked for (a3pd --insecure-no-auth, in-process tests).
  HttpServer(Service* service, HttpOptions options, Auth* auth = nullptr);
  ~HttpServer();
  // Binds; returns the bound port. REQUIRES: called once, before Run.
  StatusOr<int> Bind();
  // Serves until Stop(); in-flight requests finish.
  Status Run();
  void Stop();
  bool tls() const;

  struct RouteInfo {
    std::string method, pattern;
    std::string request_schema, response_schema;  // schemas/NAME.json; empty: none
    std::vector<std::string> params;              // the query parameters it takes
  };
  // The route table, for the test that ties it to schemas/openapi.yaml.
  std::vector<RouteInfo> Routes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace a3p::server
