#include "server/wire/wire.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace a3p::server::wire {
namespace {

TEST(WireTest, OneOutcomeOrABatchParse) {
  std::vector<StepIn> out;
  EXPECT_FALSE(ParseOutcomes(
      R"({"state":"S","approach":"a","duration":2.5,"next_state":"T","report_id":"x-1","at":"2026-01-01T00:00:00Z"})",
      {}, &out));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].next_state, "T");
  EXPECT_EQ(out[0].duration, 2.5);
  EXPECT_FALSE(ParseOutcomes(
      R"({"outcomes":[{"state":"S","approach":"a","duration":1},{"state":"S","approach":"b","duration":2,"end":true}]})",
      {}, &out));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[1].end);
}

TEST(WireTest, EveryFieldErrorIsNamedByPointer) {
  std::vector<StepIn> out;
  const auto p = ParseOutcomes(
      R"({"outcomes":[{"state":"S","approach":"a","duration":1},{"state":"bad id","duration":"x","zzz":1}]})",
      {}, &out);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->http, 400);
  std::vector<std::string> pointers;
  for (const FieldError& e : p->errors) pointers.push_back(e.pointer);
  EXPECT_EQ(pointers, (std::vector<std::string>{"/outcomes/1/zzz", "/outcomes/1/state",
                                                "/outcomes/1/duration"}));
  EXPECT_TRUE(out.empty());  // a bad batch yields nothing
}

TEST(WireTest, DepthAndBatchLimitsAreEnforcedBeforeParsing) {
  std::vector<StepIn> out;
  Limits limits;
  limits.max_batch = 2;
  std::string deep(100, '[');
  EXPECT_EQ(ParseOutcomes(deep, limits, &out)->http, 400);
  const auto p = ParseOutcomes(
      R"({"outcomes":[{"state":"S","approach":"a","duration":1},{"state":"S","approach":"a","duration":1},{"state":"S","approach":"a","duration":1}]})",
      limits, &out);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->http, 413);
}

TEST(WireTest, EpisodeMarksItsLastStepAsTheEnd) {
  std::vector<StepIn> out;
  EXPECT_FALSE(ParseEpisode(
      R"({"episode":"e","steps":[{"state":"A","approach":"x","duration":1},{"state":"B","duration":2}]})",
      {}, &out));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].episode, "e");
  EXPECT_FALSE(out[0].end);
  EXPECT_TRUE(out[1].end);
}

TEST(WireTest, ProblemJsonHasTheRfc9457MembersAndTheCanonicalCode) {
  const auto j = nlohmann::json::parse(EncodeProblem(ProblemFrom(NotFoundError("no task"))));
  EXPECT_EQ(j["status"], 404);
  EXPECT_EQ(j["code"], "not_found");
  EXPECT_EQ(j["detail"], "no task");
  EXPECT_EQ(j["title"], "Not Found");
  EXPECT_EQ(ProblemFrom(UnavailableError("x")).http, 503);
  EXPECT_EQ(ProblemFrom(InvalidArgumentError("x")).http, 400);
  EXPECT_EQ(ProblemFrom(FailedPreconditionError("x")).http, 409);
}

}  // namespace
}  // namespace a3p::server::wire
