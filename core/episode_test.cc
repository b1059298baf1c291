#include "core/episode.h"

#include <gtest/gtest.h>

namespace a3p::core {
namespace {

TEST(EpisodeTest, PlainStateDurationsAreAddedToThePrecedingLearningState) {
  EpisodeAccumulator acc;
  EXPECT_TRUE(acc.Push({"NAV", "auto", 60.0, false}).empty());
  EXPECT_TRUE(acc.Push({"OPEN_DOOR", std::nullopt, 5.0, false}).empty());
  EXPECT_TRUE(acc.Push({"WAIT", std::nullopt, 2.5, false}).empty());
  const auto out = acc.Push({"TASK", "tele", 40.0, false});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].state, "NAV");
  EXPECT_EQ(out[0].approach, "auto");
  EXPECT_DOUBLE_EQ(out[0].duration, 67.5);
  EXPECT_EQ(out[0].next_state, "TASK");  // the next *learning* state
  EXPECT_FALSE(out[0].end);
}

TEST(EpisodeTest, EndReleasesThePendingOutcomeWithTheTrailingPlainStates) {
  EpisodeAccumulator acc;
  acc.Push({"TASK", "auto", 30.0, false});
  const auto out = acc.Push({"REPORT", std::nullopt, 1.0, true});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(out[0].duration, 31.0);
  EXPECT_TRUE(out[0].end);
  EXPECT_FALSE(acc.pending().has_value());
}

TEST(EpisodeTest, LearningStepThatEndsReleasesBothOutcomes) {
  EpisodeAccumulator acc;
  acc.Push({"START", "tuck", 20.0, false});
  const auto out = acc.Push({"TASK", "auto", 30.0, true});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].state, "START");
  EXPECT_EQ(out[0].next_state, "TASK");
  EXPECT_EQ(out[1].state, "TASK");
  EXPECT_TRUE(out[1].end);
}

TEST(EpisodeTest, PlainStepsBeforeAnyLearningStateAreNotLearned) {
  EpisodeAccumulator acc;
  EXPECT_TRUE(acc.Push({"BOOT", std::nullopt, 9.0, false}).empty());
  acc.Push({"NAV", "auto", 60.0, false});
  const auto out = acc.Push({"DONE", std::nullopt, 0.5, true});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(out[0].duration, 60.5);
}

TEST(EpisodeTest, PendingOutcomeCanBeRestored) {
  EpisodeAccumulator a;
  a.Push({"NAV", "auto", 60.0, false});
  a.Push({"DOOR", std::nullopt, 3.0, false});
  EpisodeAccumulator b;
  b.Restore(a.pending());
  const auto out = b.Push({"TASK", "auto", 30.0, false});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(out[0].duration, 63.0);
}

}  // namespace
}  // namespace a3p::core
