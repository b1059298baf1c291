// Report ids: the set that remembers them (server/service/id_set.h), and the service's idempotency
// on both engines — a resend counts once, an id reused for another outcome is refused, the
// retention window bounds memory, and a restart remembers what it must (docs/ops.md "Report ids").
#include <gtest/gtest.h>

#include "server/service/engines_test.h"
#include "server/service/id_set.h"
#include "server/service/import_session.h"

namespace a3p::server {
namespace {

using storage::ReportEntry;

ReportEntry Entry(std::uint64_t id, std::uint32_t outcome, std::uint32_t stamp_s) {
  return {storage::KeyOfReportId("id-" + std::to_string(id)), outcome, stamp_s};
}

TEST(IdSetTest, TellsNewSameAndDifferentOutcomesApart) {
  IdSet s;
  EXPECT_EQ(s.Find(Entry(1, 7, 0)), IdSet::Found::kNo);
  EXPECT_EQ(s.Insert(Entry(1, 7, 0)), IdSet::Found::kNo);
  EXPECT_EQ(s.Insert(Entry(1, 7, 5)), IdSet::Found::kSame);  // the time plays no part
  EXPECT_EQ(s.Insert(Entry(1, 8, 0)), IdSet::Found::kDifferent);
  EXPECT_EQ(s.Find(Entry(1, 8, 0)), IdSet::Found::kDifferent);
  EXPECT_EQ(s.size(), 1u);
  // The all-zero key (the empty slot's mark) is an id like any other.
  const ReportEntry zero{{0, 0}, 3, 0};
  EXPECT_EQ(s.Insert(zero), IdSet::Found::kNo);
  EXPECT_EQ(s.Find(zero), IdSet::Found::kSame);
  for (std::uint64_t i = 2; i < 10'000; ++i) ASSERT_EQ(s.Insert(Entry(i, 1, 0)), IdSet::Found::kNo);
  for (std::uint64_t i = 2; i < 10'000; ++i) ASSERT_EQ(s.Find(Entry(i, 1, 0)), IdSet::Found::kSame);
  EXPECT_EQ(s.Find(zero), IdSet::Found::kSame);
}

// Erasing keeps every other entry reachable (no probe sequence cut), whichever slots they share.
TEST(IdSetTest, EraseLeavesTheOthersFindable) {
  IdSet s;
  for (std::uint64_t i = 0; i < 5000; ++i) s.Insert(Entry(i, 1, 0));
  for (std::uint64_t i = 0; i < 5000; i += 3) s.Erase(Entry(i, 1, 0).key);
  s.Erase(Entry(99'999, 1, 0).key);  // not there: nothing happens
  for (std::uint64_t i = 0; i < 5000; ++i) {
    ASSERT_EQ(s.Find(Entry(i, 1, 0)), i % 3 == 0 ? IdSet::Found::kNo : IdSet::Found::kSame) << i;
  }
  EXPECT_EQ(s.size(), 5000u - 1667u);
}

// 10 M ids received over 10,000 s through a window of 1,000 s: the set never holds more than
// 1.5 windows' worth (a rebuild leaves room for half as many again), in at most 60 bytes each,
// and everything within the window is still there; without a window it holds all.
TEST(IdSetTest, AWindowBoundsTheSetByTheIdsItCovers) {
  constexpr std::uint32_t kWindow = 1000, kPerSecond = 1000, kSeconds = 10'000;
  IdSet s;
  std::size_t most = 0, most_bytes = 0;
  for (std::uint32_t t = 0; t < kSeconds; ++t) {
    for (std::uint32_t k = 0; k < kPerSecond; ++k) {
      s.Insert(Entry(std::uint64_t{t} * kPerSecond + k, 1, t), kWindow);
    }
    most = std::max(most, s.size());
    most_bytes = std::max(most_bytes, s.bytes());
  }
  EXPECT_LE(most, std::size_t{kWindow} * kPerSecond * 3 / 2 + 2 * kPerSecond);
  EXPECT_GE(s.size(), std::size_t{kWindow} * kPerSecond);
  EXPECT_LE(most_bytes, most * 60);  // all 10 M would take 240-360 MB
  for (std::uint32_t t = kSeconds - kWindow; t < kSeconds; t += 97) {
    EXPECT_EQ(s.Find(Entry(std::uint64_t{t} * kPerSecond + 5, 1, t)), IdSet::Found::kSame);
  }
  EXPECT_EQ(s.Find(Entry(5, 1, 0)), IdSet::Found::kNo);  // from the first second: forgotten

  IdSet all;
  for (std::uint64_t i = 0; i < 300'000; ++i)
    all.Insert(Entry(i, 1, static_cast<std::uint32_t>(i)));
  EXPECT_EQ(all.size(), 300'000u);
}

// A clock that was ahead and stepped back: what was received meanwhile is stamped in the future.
// Those entries do not make the set forget the present's (it is told the clock); without the
// clock, their time would end the window far ahead and forget every id of the present.
TEST(IdSetTest, EntriesFromAClockThatWasAheadForgetNothingOfThePresent) {
  constexpr std::uint32_t kWindow = 1000, kNow = 1'000'000, kAhead = kNow + 50 * kWindow;
  const auto fill = [&](IdSet& s, bool told) {
    const auto insert = [&](std::uint64_t id, std::uint32_t stamp, std::uint32_t now) {
      s.Insert(Entry(id, 1, stamp), kWindow, told ? now : UINT32_MAX);
    };
    for (std::uint64_t i = 0; i < 20'000; ++i) insert(i, kNow, kNow);
    for (std::uint64_t i = 0; i < 20'000; ++i) insert(100'000 + i, kAhead, kNow);
    for (std::uint64_t i = 0; i < 60'000; ++i) insert(200'000 + i, kNow + 1, kNow + 1);  // grows
  };
  IdSet told, blind;
  fill(told, true);
  fill(blind, false);
  for (std::uint64_t i = 0; i < 20'000; i += 7) {
    ASSERT_EQ(told.Find(Entry(i, 1, kNow)), IdSet::Found::kSame) << i;
  }
  EXPECT_EQ(told.Find(Entry(100'000, 1, kAhead)), IdSet::Found::kSame);  // kept, as any other
  EXPECT_EQ(blind.Find(Entry(0, 1, kNow)), IdSet::Found::kNo);           // what the clock prevents
}

// --- The service, on each engine ---

class ReportIdsTest : public EngineTest {
 protected:
  std::unique_ptr<Service> Open() {
    ServiceOptions o;
    o.snapshot_every = 50;
    o.report_id_window_s = 24 * 3600;
    return EngineTest::Open(o);
  }
  static std::vector<StepIn> Ids(int from, int n, double duration = 60.0) {
    std::vector<StepIn> out;
    for (int i = from; i < from + n; ++i) {
      StepIn x;
      x.state = "NAV";
      x.approach = "auto";
      x.duration = duration;
      x.report_id = "id-" + std::to_string(i);
      x.end = true;
      out.push_back(x);
    }
    return out;
  }
};

INSTANTIATE_TEST_SUITE_P(Engines, ReportIdsTest,
                         ::testing::Values(Engine::kSqlite, Engine::kPostgres), EngineName);

// Within the window, across restarts (the keys come back from the snapshots and the log's tail):
// a resend is a duplicate, another outcome under the id is refused and stores nothing.
TEST_P(ReportIdsTest, AResendCountsOnceAndAnotherOutcomeIsRefusedAcrossRestarts) {
  {
    auto s = Open();
    ASSERT_EQ(s->Ingest("r", "t", Ids(0, 120))->accepted, 120);  // two snapshots and a tail
  }
  auto s = Open();
  const StatusOr<IngestResult> again = s->Ingest("r", "t", Ids(0, 120));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->duplicates, 120);
  EXPECT_FALSE(again->conflict);
  std::vector<StepIn> mixed = Ids(200, 3);
  mixed.push_back(Ids(7, 1, 61.0)[0]);
  const StatusOr<IngestResult> refused = s->Ingest("r", "t", mixed);
  ASSERT_TRUE(refused.ok());
  ASSERT_TRUE(refused->conflict);
  EXPECT_EQ(*refused->conflict, 3u);
  EXPECT_EQ(refused->accepted, 0);
  EXPECT_EQ(s->Tasks()[0].outcomes, 120);
  EXPECT_EQ(s->Ingest("r", "t", Ids(200, 3))->accepted, 3);  // the request's other ids are free
}

// Past the window an id is forgotten once the set has grown past it: SQLite then counts a
// resend again; PostgreSQL's log still holds the id (a unique index), so it counts once there.
// Memory and log agree either way: a restart gives the same table.
TEST_P(ReportIdsTest, PastTheWindowTheMemoryForgetsAndEachEngineSaysWhatItDoes) {
  auto s = Open();
  ASSERT_EQ(s->Ingest("r", "t", Ids(0, 40))->accepted,
            40);                      // a statement of 32 rows, and single ones
  now_ms_ += 2 * 24 * 3600 * 1000LL;  // two days on: past the one-day window
  for (int i = 0; i < 20; ++i)
    ASSERT_EQ(s->Ingest("r", "t", Ids(1000 + 500 * i, 500))->accepted, 500);
  // Resent, with another task's rows of the same ids in the same group commit.
  const StatusOr<IngestResult> old = s->Ingest("r", "t", Ids(0, 40));
  ASSERT_TRUE(old.ok());
  ASSERT_EQ(s->Ingest("r", "u", Ids(0, 40))->accepted, 40);
  if (GetParam() == Engine::kSqlite) {
    EXPECT_EQ(old->accepted, 40);
  } else {
    EXPECT_EQ(old->accepted, 0);
    EXPECT_EQ(old->duplicates, 40);
  }
  // An import of the same ids, some with another outcome: left out on PostgreSQL (the log has
  // them), as new on SQLite; either way the memory holds what the log holds.
  now_ms_ += 2 * 24 * 3600 * 1000LL;
  for (int i = 0; i < 20; ++i)
    ASSERT_EQ(s->Ingest("r", "t", Ids(20'000 + 500 * i, 500))->accepted, 500);
  {
    std::unique_ptr<ImportSession> imp = s->BeginImport();
    for (const StepIn& step : Ids(0, 40, 60.0)) {
      ImportRow row{"r", "t", step, 1, false};
      if (step.report_id == "id-5") row.step.duration = 61.0;
      ASSERT_TRUE(imp->Add(std::move(row)).ok());
    }
    const StatusOr<ImportResult> got = imp->Finish();
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    EXPECT_EQ(got->accepted, GetParam() == Engine::kSqlite ? 40 : 0);
  }
  if (GetParam() == Engine::kSqlite) {
    // The import's outcomes are the ids' now: id-5's is 61 s.
    const StatusOr<IngestResult> a = s->Ingest("r", "t", Ids(0, 40));
    ASSERT_TRUE(a->conflict);
    EXPECT_EQ(*a->conflict, 5u);
    EXPECT_EQ(s->Ingest("r", "t", Ids(6, 34))->duplicates, 34);
  } else {
    // The log's outcomes, which memory does not hold past the window: left out, whatever sent.
    EXPECT_EQ(s->Ingest("r", "t", Ids(0, 40))->duplicates, 40);
    EXPECT_EQ(s->Ingest("r", "t", Ids(3, 1, 59.0))->duplicates, 1);
  }
  const std::int64_t outcomes = s->Tasks()[0].outcomes;
  EXPECT_EQ(outcomes,
            GetParam() == Engine::kSqlite ? 40 + 10'000 + 40 + 10'000 + 40 : 40 + 10'000 + 10'000);
  s.reset();
  auto back = Open();
  EXPECT_EQ(back->Tasks()[0].outcomes, outcomes);
  // The ids of the window are remembered after the restart too.
  EXPECT_EQ(back->Ingest("r", "t", Ids(20'000, 500))->duplicates, 500);
}

}  // namespace
}  // namespace a3p::server
