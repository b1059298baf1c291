#include "core/table.h"

#include <gtest/gtest.h>

namespace a3p::core {
namespace {

TEST(TableTest, QLearningUpdateIsThePapersRuleInTimeToGo) {
  Table t(Profile::kRobust);
  t.Apply({"TASK", "auto", 30.0, std::nullopt, true});
  EXPECT_DOUBLE_EQ(t.Find("TASK", "auto")->q(), 3.0);  // 0 + 0.1 (30 + 0 - 0)
  t.Apply({"NAV", "auto", 60.0, "TASK", false});
  // Q(NAV, auto) = 0 + 0.1 (60 + min_a Q(TASK, a) - 0) = 0.1 * 63
  EXPECT_DOUBLE_EQ(t.Find("NAV", "auto")->q(), 6.3);
  t.Apply({"TASK", "auto", 30.0, std::nullopt, true});
  EXPECT_DOUBLE_EQ(t.Find("TASK", "auto")->q(), 3.0 + 0.1 * (30.0 - 3.0));
}

TEST(TableTest, CountsNextStatesAndEnds) {
  Table t(Profile::kRobust);
  t.Apply({"A", "x", 1.0, "B", false});
  t.Apply({"A", "x", 1.0, "B", false});
  t.Apply({"A", "x", 1.0, "C", false});
  t.Apply({"A", "x", 1.0, std::nullopt, true});
  const auto p = t.Find("A", "x")->next_probabilities();
  EXPECT_DOUBLE_EQ(p.at("B"), 0.5);
  EXPECT_DOUBLE_EQ(p.at("C"), 0.25);
  EXPECT_DOUBLE_EQ(p.at(kEnd), 0.25);
  EXPECT_TRUE(t.IsNamedAsNext("B"));
  EXPECT_FALSE(t.IsNamedAsNext("A"));
}

TEST(TableTest, EntriesCountConfirmedModesAndEventsNameTheChange) {
  Table t(Profile::kPaper);
  std::vector<Event> events;
  t.Apply({"S", "a", 60.0, std::nullopt, true}, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, EventKind::kModeCreated);
  EXPECT_EQ(t.entries(), 1);
  events.clear();
  t.Apply({"S", "a", 60.5, std::nullopt, true}, &events);
  EXPECT_TRUE(events.empty());
  t.Apply({"S", "a", 240.0, std::nullopt, true}, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, EventKind::kModeCreated);
  EXPECT_EQ(events[0].mean, 240.0);
  EXPECT_EQ(events[0].entries, 2);
  EXPECT_EQ(t.entries(), 2);
}

TEST(TableTest, ReplayOfTheSameLogGivesABitIdenticalTable) {
  std::vector<Outcome> log;
  std::uint64_t x = 88172645463325252ULL;
  for (int i = 0; i < 20000; ++i) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    const double u = static_cast<double>(x >> 11) * 0x1.0p-53;
    const bool out = (x & 31) == 0;
    log.push_back({(x & 64) ? "NAV" : "START", (x & 128) ? "auto" : "tele",
                   (out ? 240.0 : 60.0) + 4.0 * (u - 0.5),
                   (x & 64) ? std::nullopt : std::optional<std::string>("NAV"), (x & 64) != 0});
  }
  for (Profile p : {Profile::kPaper, Profile::kRobust}) {
    Table a(p), b(p);
    for (const Outcome& o : log) a.Apply(o);
    for (const Outcome& o : log) b.Apply(o);
    EXPECT_TRUE(a.Equals(b));
    EXPECT_TRUE(Table(a).Equals(a));
    b.Apply(log.front());
    EXPECT_FALSE(a.Equals(b));
  }
}

}  // namespace
}  // namespace a3p::core
