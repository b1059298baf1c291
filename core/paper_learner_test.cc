// Each rule of the `paper` profile (docs/contract.md §2 rules 1-4) on hand-made sequences.
#include <gtest/gtest.h>

#include <cmath>

#include "core/learner.h"

namespace a3p::core {
namespace {

std::unique_ptr<ModeLearner> Paper() { return MakeLearner(Profile::kPaper, {}); }

TEST(PaperLearnerTest, FirstDurationStartsModeWithSdOne) {
  auto l = Paper();
  EXPECT_EQ(l->Add(100.0), Change::kReshaped);
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].mean, 100.0);
  EXPECT_EQ(m[0].sd, 1.0);  // the paper's N(reward, 1)
  EXPECT_EQ(m[0].n, 1);
  EXPECT_EQ(m[0].probability, 1.0);
}

TEST(PaperLearnerTest, DurationWithinFourSdUpdatesModeWithWelford) {
  auto l = Paper();
  l->Add(100.0);
  EXPECT_EQ(l->Add(103.5), Change::kRefined);  // z = 3.5 against N(100, 1)
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].n, 2);
  EXPECT_DOUBLE_EQ(m[0].mean, 101.75);
  EXPECT_DOUBLE_EQ(m[0].sd, std::sqrt(2 * 1.75 * 1.75));
}

TEST(PaperLearnerTest, DurationBeyondFourSdOfEveryModeStartsNewMode) {
  auto l = Paper();
  l->Add(100.0);
  EXPECT_EQ(l->Add(104.5),
            Change::kReshaped);  // z = 4.5: a second sample of a wide mode, outside N(100, 1)
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[1].mean, 104.5);
  EXPECT_EQ(m[1].sd, 1.0);
}

TEST(PaperLearnerTest, DurationJoinsModeOfSmallestZ) {
  auto l = Paper();
  l->Add(100.0);
  l->Add(110.0);
  l->Add(106.5);  // z = 6.5 and 3.5: joins 110
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].n, 1);
  EXPECT_EQ(m[1].n, 2);
  EXPECT_DOUBLE_EQ(m[1].mean, 108.25);
}

TEST(PaperLearnerTest, ModesMergeWhenWelchCannotTellThemApart) {
  auto l = Paper();
  // Two modes of two samples each whose means are close relative to their spread.
  l->Add(100.0);
  l->Add(103.0);  // mode A: {100, 103}, sd 2.12
  l->Add(112.0);  // z = 4.95 from A: new mode B
  EXPECT_EQ(l->Modes().size(), 2u);
  EXPECT_EQ(l->Add(109.0),
            Change::kReshaped);  // joins B (z = 3): B = {112, 109}; Welch p(A, B) = 0.051 >= 0.01
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].n, 4);
  EXPECT_DOUBLE_EQ(m[0].mean, 106.0);
}

TEST(PaperLearnerTest, ModesStayApartWhenWelchSeparatesThem) {
  auto l = Paper();
  for (double x : {60.0, 61.0, 59.5, 60.5}) l->Add(x);
  for (double x : {240.0, 241.0, 239.0}) l->Add(x);
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].n, 4);
  EXPECT_EQ(m[1].n, 3);
}

TEST(PaperLearnerTest, ProbabilitiesAreSampleShares) {
  auto l = Paper();
  for (double x : {60.0, 61.0, 59.5, 60.5, 240.0}) l->Add(x);
  const auto m = l->Modes();
  ASSERT_EQ(m.size(), 2u);
  EXPECT_DOUBLE_EQ(m[0].probability, 0.8);
  EXPECT_DOUBLE_EQ(m[1].probability, 0.2);
  EXPECT_TRUE(m[1].outlier);
  EXPECT_FALSE(m[0].outlier);
}

TEST(PaperLearnerTest, ModeOfIdenticalDurationsTakesOnlyThatDuration) {
  auto l = Paper();
  l->Add(5.0);
  l->Add(5.0);  // sd 0 now
  EXPECT_EQ(l->Add(5.001), Change::kReshaped);
  EXPECT_EQ(l->Modes().size(), 2u);
}

}  // namespace
}  // namespace a3p::core
