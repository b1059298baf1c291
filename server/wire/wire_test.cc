#include "server/wire/wire.h"

#include <gtest/gtest.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "a3p/random.h"
#include "server/wire/simd_outcomes.h"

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

// An answer without events is written by hand (the common case); it must read as the tree's.
TEST(WireTest, AnIngestAnswerWithoutEventsIsTheSameJsonAsOneWith) {
  IngestResult r;
  r.accepted = 123456789012;
  r.duplicates = 7;
  EXPECT_EQ(EncodeIngest(r), R"({"accepted":123456789012,"duplicates":7,"events":[]})");
  const nlohmann::ordered_json plain = nlohmann::ordered_json::parse(EncodeIngest(r));
  r.events.push_back(core::Event{});
  nlohmann::ordered_json with = nlohmann::ordered_json::parse(EncodeIngest(r));
  ASSERT_EQ(with["events"].size(), 1u);
  with.erase("events");
  nlohmann::ordered_json without = plain;
  without.erase("events");
  EXPECT_EQ(with, without);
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

// The fast path (simdjson) takes a body only when the full parser would, and reads it alike:
// bodies made from valid outcomes by every kind of mistake a client makes, and valid ones in
// every form JSON allows (escapes, exponents, whitespace, key order).
TEST(WireTest, TheFastPathTakesWhatTheFullParserTakesAndReadsItAlike) {
  const std::vector<std::string> keys = {"state",   "approach",   "duration", "report_id",
                                         "episode", "next_state", "end",      "at",
                                         "zzz",     "State"};
  const std::vector<std::string> values = {R"("S")",
                                           R"("a.b-c_9")",
                                           R"("bad id")",
                                           R"("")",
                                           R"("\u0053")",
                                           R"("S\n")",
                                           "null",
                                           "true",
                                           "false",
                                           "0",
                                           "1e-7",
                                           "1e-6",
                                           "2.5",
                                           "25E-1",
                                           "-1",
                                           "1e7",
                                           "10000001",
                                           "1e400",
                                           "18446744073709551616",
                                           "12",
                                           R"("12")",
                                           "[]",
                                           "{}",
                                           R"({"x":1})",
                                           R"("2026-01-01T00:00:00Z")",
                                           R"("2026-13-01T00:00:00Z")",
                                           R"("x-1")",
                                           "\"\xC3\xA9\"",
                                           "\"\xFF\""};
  Rng rng(2);
  const auto pick = [&](std::size_t n) {
    return std::min(n - 1, static_cast<std::size_t>(rng.Uniform() * static_cast<double>(n)));
  };
  int fast = 0, full = 0;
  for (int n = 0; n < 20000; ++n) {
    auto object = [&] {
      std::string o = "{";
      // Mostly a valid outcome, then a few random members (a typo, a wrong type, a repeat).
      std::vector<std::pair<std::string, std::string>> m;
      if (rng.Uniform() < 0.9) m.push_back({"state", R"("S")"});
      if (rng.Uniform() < 0.8) m.push_back({"approach", R"("auto")"});
      if (rng.Uniform() < 0.9) m.push_back({"duration", rng.Uniform() < 0.5 ? "3" : "60.25"});
      const int extra = static_cast<int>(rng.Uniform() * 3);
      for (int e = 0; e < extra; ++e) {
        m.push_back({keys[pick(keys.size())], values[pick(values.size())]});
      }
      for (std::size_t i = m.size(); i > 1; --i) {
        std::swap(m[i - 1], m[pick(i)]);
      }
      for (std::size_t i = 0; i < m.size(); ++i) {
        o += (i ? (rng.Uniform() < 0.1 ? " ,\n " : ",") : "") + ("\"" + m[i].first + "\"") +
             (rng.Uniform() < 0.1 ? " : " : ":") + m[i].second;
      }
      return o + "}";
    };
    std::string body;
    const double shape = rng.Uniform();
    if (shape < 0.4) {
      body = object();
    } else {
      body = R"({"outcomes":[)";
      const int k = shape < 0.95 ? 1 + static_cast<int>(rng.Uniform() * 4) : 0;
      for (int i = 0; i < k; ++i) body += (i ? "," : "") + object();
      body += "]";
      if (rng.Uniform() < 0.05) body += R"(,"outcomes":[])";
      if (rng.Uniform() < 0.05) body += R"(,"more":1)";
      body += "}";
    }
    if (rng.Uniform() < 0.02) body += " x";                            // trailing garbage
    if (rng.Uniform() < 0.02) body = "\xEF\xBB\xBF" + body;            // a byte order mark
    if (rng.Uniform() < 0.02) body = body.substr(0, body.size() / 2);  // cut short
    Limits limits;
    if (rng.Uniform() < 0.05) limits.max_batch = 2;
    if (rng.Uniform() < 0.02) limits.max_depth = 2;
    std::vector<StepIn> a, b;
    const bool took = FastOutcomes(body, limits, &a);
    const bool valid = !ReadOutcomes(body, limits, &b).has_value();
    fast += took ? 1 : 0;
    full += valid ? 1 : 0;
    if (!took) {
      EXPECT_TRUE(a.empty()) << body;
      continue;
    }
    ASSERT_TRUE(valid) << "taken, but the full parser refuses: " << body;
    ASSERT_EQ(a.size(), b.size()) << body;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].state, b[i].state) << body;
      EXPECT_EQ(a[i].approach, b[i].approach) << body;
      EXPECT_EQ(a[i].duration, b[i].duration) << body;
      EXPECT_EQ(a[i].report_id, b[i].report_id) << body;
      EXPECT_EQ(a[i].episode, b[i].episode) << body;
      EXPECT_EQ(a[i].next_state, b[i].next_state) << body;
      EXPECT_EQ(a[i].at, b[i].at) << body;
      EXPECT_EQ(a[i].end, b[i].end) << body;
    }
  }
  // Not a vacuous check: most valid bodies take the fast path (all but those behind a byte
  // order mark or under a depth limit of 2), and a fair share of them is invalid.
  EXPECT_GT(full, 2000) << fast;
  EXPECT_GT(fast, full * 9 / 10);
  EXPECT_LT(full, 16000) << fast;
}

}  // namespace
}  // namespace a3p::server::wire
