// What a handler sees of a request and fills in of its answer: no transport types, so handlers
// are plain functions of values (server/http/handlers.h); server/http/http_server.cc translates.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "server/wire/problem.h"

namespace a3p::server {

// Feeds the body to `sink` chunk by chunk until it is read or `sink` returns false; false when
// the body was not read to its end.
using BodyReader = std::function<bool(const std::function<bool(const char*, std::size_t)>& sink)>;

// Another node's answer to a fleet-wide read this node sent on (Request::ask_peers).
struct PeerAnswer {
  std::string node, url;
  int status = 0;    // 0: none came
  std::string body;  // the answer's, or why none came
};

struct Request {
  std::string path;
  const std::multimap<std::string, std::string>* query = nullptr;  // decoded, sorted by name
  std::string media_type;        // of the body: lower case, without parameters
  std::vector<std::string> ids;  // path ids, in the route pattern's order
  std::string body;              // read by the dispatcher unless the route streams it
  BodyReader read_body;          // routes that stream their body only
  // A robot:ID token's robot: an import may carry rows of that robot only (server/service/auth.h).
  std::optional<std::string> robot_scope;
  std::optional<std::string> last_event_id;  // the Last-Event-ID header (GET /v1/events)
  // True once the request should be given up: its time budget ran out, its client left, or
  // the daemon is stopping (server/http/http_server.cc). Long work asks it between steps.
  std::function<bool()> cancelled;
  bool Cancelled() const { return cancelled && cancelled(); }
  // The answer takes as long as it must (a backup of a large database): the request's deadline
  // no longer applies to it; each read and write is still bounded (server/net/transport.h).
  std::function<void()> lift_deadline;
  // A node of a cluster: the request came from another node, to be answered for this node's
  // tasks alone (a part of a fleet-wide read).
  bool forwarded = false;
  // A node of a cluster, a request from a client: sends GET `path` with `query` and this
  // request's credentials to every other node holding tasks, at once, as a part of a fleet-wide
  // read; their answers. Null alone, or when the request came forwarded.
  std::function<std::vector<PeerAnswer>(const std::string& path,
                                        const std::multimap<std::string, std::string>& query)>
      ask_peers;
  void LiftDeadline() const {
    if (lift_deadline) lift_deadline();
  }
};

// A streamed answer (GET /v1/events): writes frames with `write` until `stop` says the client
// left or the daemon stops; `write` returns false once the connection failed.
using StreamWriter = std::function<void(const std::function<bool(std::string_view)>& write,
                                        const std::function<bool()>& stop)>;

struct Reply {
  int status = 200;
  std::string body;
  std::string type = "application/json";
  bool close = false;     // the request's body was not read to its end: close the connection
  bool no_store = false;  // the answer is not a function of the task's version (random draws)
  std::vector<std::pair<std::string, std::string>> headers;
  StreamWriter stream;  // set: the body is streamed (chunked) by it, `body` is unused
  bool asset = false;   // one of the dashboard's fixed files (compressed once)

  void Problem(const server::Problem& p);
  void Error(const Status& s) { Problem(ProblemFrom(s)); }
};

}  // namespace a3p::server
