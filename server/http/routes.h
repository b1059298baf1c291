// The route table: the whole v1 API as data. Each route names its method and path pattern
// ({name} segments are path ids), its handler, the query parameters it takes, how it takes its
// body, whether its answer may be served from the answer cache, and its request and response
// schemas (schemas/NAME.json; server/http/routes_test.cc ties them to schemas/openapi.yaml).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "server/http/handlers.h"

namespace a3p::server {

enum class BodyKind {
  kNone,    // GET, DELETE
  kJson,    // read whole by the dispatcher (application/json, at most Limits::max_body)
  kStream,  // handed to the handler as a BodyReader (imports)
};

// Who may call a route (server/service/auth.h): set by the table from the route's method and path.
enum class Access {
  kPublic,      // probes (/healthz, /readyz) and /v1/openapi.json
  kFleetRead,   // GETs across robots (/metrics, /v1/robots, /v1/summary): admin, reader
  kRobotRead,   // GETs of one robot's tasks: admin, reader, robot:{robot}
  kRobotWrite,  // writes of one robot's tasks: admin, robot:{robot}
  kImport,      // POST /v1/import: admin; robot:ID for rows of robot ID only
  kAdmin,       // tokens
};

struct Route {
  std::string_view method;
  std::string_view pattern;
  void (Handlers::*handler)(Request&, Reply&);
  std::vector<std::string_view> params;  // the query parameters it takes
  BodyKind body = BodyKind::kNone;
  // A pure query of one task: its answer depends only on the task's version (unless the
  // handler marks it no_store), so it may be served from the answer cache.
  bool cacheable = false;
  // Probes and scrapers: unknown query parameters are ignored rather than refused.
  bool lenient_query = false;
  std::string_view request_schema;   // empty: none
  std::string_view response_schema;  // empty: none
  Access access = Access::kAdmin;    // set by the table
};

class RouteTable {
 public:
  RouteTable();

  struct Match {
    const Route* route = nullptr;  // null: no route for the method (see allowed) or the path
    std::vector<std::string> ids;  // the path ids, in pattern order
    std::vector<std::string> id_names;
    std::vector<std::string> allowed;  // methods of the path, when it matched but the method not
  };
  Match Find(std::string_view method, std::string_view path) const;
  const std::vector<Route>& routes() const { return routes_; }

 private:
  std::vector<Route> routes_;
  std::vector<std::vector<std::string>> segments_;  // per route
};

// Who may call `r`: from its method and path (see Access).
Access AccessOf(const Route& r);

// The non-empty segments of a path.
std::vector<std::string> SplitPath(std::string_view path);

}  // namespace a3p::server
