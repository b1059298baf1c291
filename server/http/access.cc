#include "server/http/access.h"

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
