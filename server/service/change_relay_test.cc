// A change as one node announces it reads back the same on the others; anything else is no
// change (an announcement is another process's text: a bad one never reaches a stream).
#include "server/service/change_relay.h"

#include <gtest/gtest.h>

namespace a3p::server {
namespace {

TEST(ChangeRelayTest, AnAnnouncedChangeReadsBackTheSame) {
  Change c{7, Change::Kind::kTableEvent, "r-1.x", "door_2", 1766361600123, 42, 3, std::nullopt, ""};
  c.event = core::Event{
      core::EventKind::kModeSplit, "a state:with 7: colons", "tele op", 12.5, 3, std::nullopt};
  const std::optional<Change> back = ChangeRelay::Decode(ChangeRelay::Encode(c, "n2"));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->origin, "n2");
  EXPECT_EQ(back->kind, c.kind);
  EXPECT_EQ(back->robot, c.robot);
  EXPECT_EQ(back->task, c.task);
  EXPECT_EQ(back->at_ms, c.at_ms);
  EXPECT_EQ(back->outcomes, 42);
  EXPECT_EQ(back->entries, 3);
  ASSERT_TRUE(back->event.has_value());
  EXPECT_EQ(back->event->kind, core::EventKind::kModeSplit);
  EXPECT_EQ(back->event->state, c.event->state);
  EXPECT_EQ(back->event->approach, "tele op");
  EXPECT_EQ(back->event->mean, 12.5);
  EXPECT_EQ(back->event->entries, 3);
  c.kind = Change::Kind::kDeleted;
  c.event.reset();
  const std::optional<Change> deleted = ChangeRelay::Decode(ChangeRelay::Encode(c, "n1"));
  ASSERT_TRUE(deleted.has_value());
  EXPECT_EQ(deleted->kind, Change::Kind::kDeleted);
  EXPECT_FALSE(deleted->event.has_value());
}

TEST(ChangeRelayTest, AnythingElseIsNoChange) {
  const Change c{1, Change::Kind::kOutcomes, "r", "t", 5, 1, 1, std::nullopt, ""};
  const std::string good = ChangeRelay::Encode(c, "n1");
  ASSERT_TRUE(ChangeRelay::Decode(good).has_value());
  for (const std::string& bad :
       {std::string(), std::string("a3p1"), "a3p0" + good.substr(4),
        good.substr(0, good.size() - 1), good + "x", good + "99999999:x",
        std::string("a3p12:n11:92:r11:t"), std::string("a3p12:n11:-1:r1:t1:51:11:1"),
        std::string("a3p10:1:01:r1:t1:51:11:1")}) {
    EXPECT_FALSE(ChangeRelay::Decode(bad).has_value()) << bad;
  }
}

}  // namespace
}  // namespace a3p::server
