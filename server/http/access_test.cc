#include "server/http/access.h"

#include <gtest/gtest.h>

namespace a3p::server {
namespace {

TEST(AccessTest, EachRoleReachesWhatTheTableSays) {
  const Principal admin{Principal::Role::kAdmin, "", "t1"};
  const Principal reader{Principal::Role::kReader, "", "t2"};
  const Principal r1{Principal::Role::kRobot, "r1", "t3"};
  struct Row {
    Access access;
    bool admin, reader, own_robot, other_robot;
  };
  // The table of server/http/access.h, row by row.
  const Row rows[] = {
      {Access::kPublic, true, true, true, true},
      {Access::kFleetRead, true, true, false, false},
      {Access::kRobotRead, true, true, true, false},
      {Access::kRobotWrite, true, false, true, false},
      {Access::kImport, true, false, true, true},
      {Access::kAdmin, true, false, false, false},
      {Access::kUnset, false, false, false, false},
  };
  for (const Row& row : rows) {
    SCOPED_TRACE(std::string(AccessName(row.access)));
    EXPECT_EQ(MayCall(admin, row.access, "r1"), row.admin);
    EXPECT_EQ(MayCall(reader, row.access, "r1"), row.reader);
    EXPECT_EQ(MayCall(r1, row.access, "r1"), row.own_robot);
    EXPECT_EQ(MayCall(r1, row.access, "r2"), row.other_robot);
  }
}

TEST(AccessTest, ARobotTokenReachesNoRouteThatNamesNoRobot) {
  const Principal r1{Principal::Role::kRobot, "r1", "t3"};
  EXPECT_FALSE(MayCall(r1, Access::kRobotRead, ""));
  EXPECT_FALSE(MayCall(r1, Access::kRobotWrite, ""));
}

}  // namespace
}  // namespace a3p::server
