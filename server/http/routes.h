// The route table: the whole v1 API as data. Each route names its method and path pattern
// ({name} segments are path ids), its handler, who may call it (server/http/access.h), the query
// parameters it takes, how it takes its body, whether its answer may be served from the answer
// cache, and its request and response schemas (schemas/NAME.json). server/http/routes_test.cc
// ties all of it to schemas/openapi.yaml.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "server/http/access.h"
#include "server/http/handlers.h"

namespace a3p::server {

enum class BodyKind {
  kNone,    // GET, DELETE
  kJson,    // read whole by the dispatcher (application/json, at most Limits::max_body)
  kStream,  // handed to the handler as a BodyReader (imports)
};

// Written with designated initialisers, in this order; what a route leaves out is the default.
struct Route {
  std::string_view method;
  std::string_view pattern;  // a NUL-terminated literal (the access log prints it)
  void (Handlers::*handler)(Request&, Reply&);
  Access access = Access::kUnset;             // must be declared: RouteTable() aborts on kUnset
  std::vector<std::string_view> params = {};  // the query parameters it takes
  BodyKind body = BodyKind::kNone;
  // A pure query of one task: its answer depends only on the task's version (unless the
  // handler marks it no_store), so it may be served from the answer cache.
  bool cacheable = false;
  // Its answer shows the history, whose policies the background search fills in later: it is
  // cached by a version that those fills change too (Service::Version).
  bool shows_history = false;
  // Probes and scrapers: unknown query parameters are ignored rather than refused.
  bool lenient_query = false;
  std::string_view request_schema = {};   // empty: none
  std::string_view response_schema = {};  // empty: none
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

// The non-empty segments of a path.
std::vector<std::string> SplitPath(std::string_view path);

}  // namespace a3p::server
