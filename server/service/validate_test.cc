#include "server/service/validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace a3p::server {
namespace {

TEST(ValidateTest, IdsFollowTheSpecPattern) {
  for (const std::string& ok :
       std::vector<std::string>{"a", "NAV_PACKED", "r1.arm-2", "0", std::string(64, 'x')}) {
    EXPECT_TRUE(ValidId(ok)) << ok;
  }
  for (const std::string& bad : std::vector<std::string>{"", "-a", ".a", "_a", "a b", "a/b", "é",
                                                         "a\n", std::string(65, 'x')}) {
    EXPECT_FALSE(ValidId(bad)) << bad;
  }
}

TEST(ValidateTest, TimestampsAreRfc3339DateTimes) {
  for (const char* ok :
       {"2026-12-13T15:04:05Z", "2026-12-13t15:04:05z", "2026-12-13T15:04:05.123456789Z",
        "2026-12-13T15:04:05+02:00", "2024-02-29T00:00:00-11:30", "2026-06-30T23:59:60Z"}) {
    EXPECT_TRUE(ValidTimestamp(ok)) << ok;
  }
  // What loggers write: a space for the T, no offset (read as UTC).
  for (const char* ok : {"2026-12-13 15:04:05Z", "2026-12-13T15:04:05", "2026-12-13 15:04:05.25"}) {
    EXPECT_TRUE(ValidTimestamp(ok)) << ok;
  }
  EXPECT_EQ(TimestampMs("2026-12-13T15:04:05"), TimestampMs("2026-12-13T15:04:05Z"));
  EXPECT_EQ(TimestampMs("2026-12-13 15:04:05.25"), TimestampMs("2026-12-13T15:04:05.250Z"));
  for (const char* bad :
       {"2026-12-13", "2026-13-01T00:00:00Z", "2026-02-29T00:00:00Z", "2026-04-31T00:00:00Z",
        "2026-12-13T24:00:00Z", "2026-12-13T15:04:05+2:00", "2026-12-13T15:04:05.Z",
        "2026-12-13T15:04:05 ", "2026-12-13_15:04:05", "yesterday"}) {
    EXPECT_FALSE(ValidTimestamp(bad)) << bad;
  }
}

TEST(ValidateTest, TimestampsReadAsUnixMilliseconds) {
  EXPECT_EQ(TimestampMs("1970-01-01T00:00:00Z"), 0);
  EXPECT_EQ(TimestampMs("2023-11-14T22:13:20Z"), 1'700'000'000'000);  // date -d @1700000000
  EXPECT_EQ(TimestampMs("2023-11-14T23:13:20.123456+01:00"), 1'700'000'000'123);
  EXPECT_EQ(TimestampMs("2023-11-14T21:43:20.5-00:30"), 1'700'000'000'500);
  EXPECT_EQ(TimestampMs("2024-02-29T00:00:00Z"), 1'709'164'800'000);
  EXPECT_EQ(TimestampMs("1969-12-31T23:59:59Z"), -1000);
  EXPECT_FALSE(TimestampMs("2026-02-29T00:00:00Z").has_value());
}

TEST(ValidateTest, DurationsArePositiveFiniteAndBounded) {
  EXPECT_FALSE(DurationProblem(1e-6).has_value());
  EXPECT_FALSE(DurationProblem(1e7).has_value());
  for (double bad :
       {0.0, -0.0, -1.0, 1e-9, 1e-320, 1e7 * 1.0000001, double{NAN}, double{INFINITY}}) {
    EXPECT_TRUE(DurationProblem(bad).has_value()) << bad;
  }
}

TEST(ValidateTest, NumbersParseWhole) {
  EXPECT_EQ(ParseNumber("0.25"), 0.25);
  EXPECT_EQ(ParseNumber("1e-3"), 1e-3);
  EXPECT_FALSE(std::signbit(*ParseNumber("-0")));
  EXPECT_FALSE(std::signbit(*ParseNumber("-0.0e5")));
  for (const char* bad : {"", "1.5x", " 1", "nan", "inf", "1e400", "0x10"})
    EXPECT_FALSE(ParseNumber(bad).has_value()) << bad;
}

}  // namespace
}  // namespace a3p::server
