// A change as one node announces it reads back the same on the others, numbered; anything else
// is no announcement (it is another process's text: a bad one never reaches a stream).
#include "server/service/change_relay.h"

#include <gtest/gtest.h>

namespace a3p::server {
namespace {

using Announcement = ChangeRelay::Announcement;

TEST(ChangeRelayTest, AnAnnouncedChangeReadsBackTheSame) {
  Change c{7, Change::Kind::kTableEvent, "r-1.x", "door_2", 1766361600123, 42, 3, std::nullopt, ""};
  c.event = core::Event{
      core::EventKind::kModeSplit, "a state:with 7: colons", "tele op", 12.5, 3, std::nullopt};
  const std::optional<Announcement> back =
      ChangeRelay::Decode(ChangeRelay::Encode({"n2", "r9.1", 12, c}));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->origin, "n2");
  EXPECT_EQ(back->run, "r9.1");
  EXPECT_EQ(back->number, 12u);
  ASSERT_TRUE(back->change.has_value());
  const Change& b = *back->change;
  EXPECT_EQ(b.origin, "n2");
  EXPECT_EQ(b.kind, c.kind);
  EXPECT_EQ(b.robot, c.robot);
  EXPECT_EQ(b.task, c.task);
  EXPECT_EQ(b.at_ms, c.at_ms);
  EXPECT_EQ(b.outcomes, 42);
  EXPECT_EQ(b.entries, 3);
  ASSERT_TRUE(b.event.has_value());
  EXPECT_EQ(b.event->kind, core::EventKind::kModeSplit);
  EXPECT_EQ(b.event->state, c.event->state);
  EXPECT_EQ(b.event->approach, "tele op");
  EXPECT_EQ(b.event->mean, 12.5);
  EXPECT_EQ(b.event->entries, 3);
  c.kind = Change::Kind::kDeleted;
  c.event.reset();
  const std::optional<Announcement> deleted =
      ChangeRelay::Decode(ChangeRelay::Encode({"n1", "r1", 1, c}));
  ASSERT_TRUE(deleted.has_value() && deleted->change.has_value());
  EXPECT_EQ(deleted->change->kind, Change::Kind::kDeleted);
  EXPECT_FALSE(deleted->change->event.has_value());
}

TEST(ChangeRelayTest, ABeatAndAGapAreAboutNoTask) {
  const std::optional<Announcement> beat =
      ChangeRelay::Decode(ChangeRelay::Encode({"n3", "r1", 40, std::nullopt}));
  ASSERT_TRUE(beat.has_value());
  EXPECT_EQ(beat->number, 40u);
  EXPECT_FALSE(beat->change.has_value());
  Change gap;
  gap.kind = Change::Kind::kGap;
  const std::optional<Announcement> back =
      ChangeRelay::Decode(ChangeRelay::Encode({"n3", "r1", 41, gap}));
  ASSERT_TRUE(back.has_value() && back->change.has_value());
  EXPECT_EQ(back->change->kind, Change::Kind::kGap);
  gap.robot = "r";  // a gap names no task
  EXPECT_FALSE(ChangeRelay::Decode(ChangeRelay::Encode({"n3", "r1", 42, gap})).has_value());
}

TEST(ChangeRelayTest, AnythingElseIsNoAnnouncement) {
  const Change c{1, Change::Kind::kOutcomes, "r", "t", 5, 1, 1, std::nullopt, ""};
  const std::string good = ChangeRelay::Encode({"n1", "r1", 1, c});
  ASSERT_TRUE(ChangeRelay::Decode(good).has_value());
  ASSERT_TRUE(ChangeRelay::Decode("a3p22:n12:r11:11:02:r11:t1:51:11:1").has_value()) << "by hand";
  for (const std::string& bad :
       {std::string(), std::string("a3p2"), "a3p1" + good.substr(4),
        good.substr(0, good.size() - 1), good + "x", good + "99999999:x",
        std::string("a3p22:n12:r11:0"),                               // numbers start at 1
        std::string("a3p22:n12:r11:11:92:r11:t1:51:11:1"),            // no such kind
        std::string("a3p22:n12:r11:11:-1:r11:t1:51:11:1"),            // nor this one
        std::string("a3p20:2:r11:11:02:r11:t1:51:11:1"),              // no origin
        std::string("a3p22:n12:r11:11:02:r11:t2:+51:11:1"),           // not a number
        std::string("a3p22:n12:r11:11:02:r13:t/x1:51:11:1"),          // not an id
        std::string("a3p22:n12:r11:11:02:r11:t1:51:11:16:drift")}) {  // half an event
    EXPECT_FALSE(ChangeRelay::Decode(bad).has_value()) << bad;
  }
}

}  // namespace
}  // namespace a3p::server
