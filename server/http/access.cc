#include "server/http/access.h"

#include <strings.h>

#include <string>

namespace a3p::server {

std::string_view AccessName(Access a) {
  switch (a) {
    case Access::kUnset:
      return "unset";
    case Access::kPublic:
      return "public";
    case Access::kFleetRead:
      return "fleet read";
    case Access::kRobotRead:
      return "robot read";
    case Access::kRobotWrite:
      return "robot write";
    case Access::kImport:
      return "import";
    case Access::kAdmin:
      return "admin";
  }
  return "unset";
}

std::optional<Problem> AuthorizeOrProblem(const Auth* auth, std::string_view authorization,
                                          Access access, std::string_view path_robot,
                                          std::string_view what, Request* q, Reply* reply) {
  if (access == Access::kPublic || auth == nullptr || !auth->enforced()) return std::nullopt;
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.size() <= kBearer.size() ||
      strncasecmp(authorization.data(), kBearer.data(), kBearer.size()) != 0) {
    reply->headers.emplace_back("WWW-Authenticate", "Bearer realm=\"a3p\"");
    return MakeProblem(http_errors::kUnauthorized,
                       "this route needs a token: Authorization: Bearer TOKEN",
                       {{"/headers/authorization", "is required"}});
  }
  const std::optional<Principal> who = auth->Check(authorization.substr(kBearer.size()));
  if (!who) {
    reply->headers.emplace_back("WWW-Authenticate",
                                "Bearer realm=\"a3p\", error=\"invalid_token\"");
    return MakeProblem(http_errors::kUnauthorized, "the token is not valid (unknown or revoked)",
                       {{"/headers/authorization", "is not a valid token"}});
  }
  using R = Principal::Role;
  if (who->role == R::kRobot) q->robot_scope = who->robot;
  if (MayCall(*who, access, path_robot)) return std::nullopt;
  const std::string role = who->role == R::kRobot    ? "robot:" + who->robot
                           : who->role == R::kReader ? "reader"
                                                     : "admin";
  return MakeProblem(http_errors::kForbidden, "a " + role + " token may not " + std::string(what));
}

bool MayCall(const Principal& who, Access access, std::string_view path_robot) {
  using Role = Principal::Role;
  if (access == Access::kUnset) return false;
  if (access == Access::kPublic || who.role == Role::kAdmin) return true;
  switch (who.role) {
    case Role::kReader:
      return access == Access::kFleetRead || access == Access::kRobotRead;
    case Role::kRobot:
      if (access == Access::kImport) return true;
      return (access == Access::kRobotRead || access == Access::kRobotWrite) &&
             !path_robot.empty() && path_robot == who.robot;
    case Role::kAdmin:
      return true;
  }
  return false;
}

}  // namespace a3p::server
