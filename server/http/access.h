// Who may call what (docs/ops.md, "Securing a3pd"): each route declares its Access
// (server/http/routes.cc), and one pure function decides whether a token's role reaches it.
//
//                 public  fleet read  robot read    robot write   import        admin
//   admin           yes      yes        yes           yes           yes           yes
//   reader          yes      yes        yes           -             -             -
//   robot:ID        yes      -          robot ID's    robot ID's    its rows only -
//
// (An import's rows are checked against the robot:ID as they stream:
// server/http/import_handler.cc.)
#pragma once

#include <optional>
#include <string_view>

#include "server/http/exchange.h"
#include "server/service/auth.h"
#include "server/wire/problem.h"

namespace a3p::server {

enum class Access {
  kUnset,       // not declared: the route table refuses to start with one
  kPublic,      // probes (/healthz, /readyz) and /v1/openapi.json (nothing in it is secret)
  kFleetRead,   // GETs across robots (/metrics, /v1/robots, /v1/summary, the fleet view, events)
  kRobotRead,   // GETs of one robot's tasks
  kRobotWrite,  // writes of one robot's tasks
  kImport,      // POST /v1/import
  kAdmin,       // tokens, backups
};

std::string_view AccessName(Access a);

// Whether `who` may call a route of `access`; `path_robot`: the robot its path names (empty for
// a route that names none).
bool MayCall(const Principal& who, Access access, std::string_view path_robot);

// Whether the request's Authorization header (`authorization`, empty when absent) may call `what`
// (METHOD PATH, for the message) of `access`: nullopt when it may (a robot token's robot is then
// q->robot_scope), else the problem: 401 without a valid bearer token (reply gets its
// WWW-Authenticate), 403 when the token's role does not reach. `auth` null or not enforced: every
// request may. The token itself is never logged nor echoed.
std::optional<Problem> AuthorizeOrProblem(const Auth* auth, std::string_view authorization,
                                          Access access, std::string_view path_robot,
                                          std::string_view what, Request* q, Reply* reply);

}  // namespace a3p::server
