// Log retention (docs/ops.md, "Log retention"), on both engines: a snapshot drops the old rows it
// covers, and the daemon still answers what it would have — after a restart, after a rebuild
// (which then starts from the snapshot) — remembers the report ids of its window, and refuses
// what would need the rows it dropped.
#include <gtest/gtest.h>

#include "core/bytes.h"
#include "server/service/engines_test.h"
#include "storage/faulty_store.h"

namespace a3p::server {
namespace {

constexpr std::int64_t kDayMs = 24 * 3600 * 1000LL;

class LogRetentionTest : public EngineTest {
 protected:
  std::unique_ptr<Service> Open(std::uint32_t retention_days = 1) {
    ServiceOptions o;
    o.snapshot_every = 50;
    o.report_id_window_s = 30 * 24 * 3600;
    o.log_retention_s = retention_days * 24 * 3600;
    return EngineTest::Open(o);
  }
  // Step k: one of two approaches, with the report id id-k.
  static StepIn Step(int k) {
    StepIn x;
    x.state = "NAV";
    x.approach = k % 3 ? "auto" : "tele";
    x.duration = (k % 3 ? 40.0 : 70.0) + (k * 7) % 11;
    x.report_id = "id-" + std::to_string(k);
    x.end = true;
    return x;
  }
  // Steps from..from+n, in requests of 10.
  static void Post(Service& s, int from, int n) {
    for (int i = from; i < from + n; i += 10) {
      std::vector<StepIn> steps;
      for (int k = i; k < i + 10; ++k) steps.push_back(Step(k));
      const StatusOr<IngestResult> r = s.Ingest("r", "t", steps);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      ASSERT_EQ(r->accepted, 10);
    }
  }
  // The rows the log holds now, read beside the service.
  std::int64_t LogRows() {
    auto store = storage::OpenStore(db_);
    EXPECT_TRUE(store.ok());
    const auto tasks = (*store)->Tasks();
    EXPECT_TRUE(tasks.ok() && tasks->size() == 1);
    return *(*store)->CountOutcomes(tasks->front().id);
  }
  // What queries read: the table, and where the history's points are (their policies are
  // searched in the background, at a moment of their own).
  static std::string Memory(const Service& s) {
    std::string out;
    EXPECT_TRUE(s.WithTask("r", "t", [&](const TaskState& t) {
                   out = t.table->Encode();
                   for (const HistoryPoint& p : t.history.points()) {
                     out += " " + std::to_string(p.log_id) + "@" + std::to_string(p.at_ms) + ":" +
                            std::to_string(p.outcomes);
                   }
                 }).ok());
    return out;
  }
  // 60 outcomes, two days, 50 more: the first 60 dropped at the snapshot at 100; then stopped.
  void CompactAndStop() {
    auto s = Open();
    Post(*s, 0, 60);
    now_ms_ += 2 * kDayMs;
    Post(*s, 60, 50);
    ASSERT_GT(Compacted(*s), 0);
  }
  static std::int64_t Compacted(const Service& s) {
    std::int64_t upto = -1;
    EXPECT_TRUE(s.WithTask("r", "t", [&](const TaskState& t) { upto = t.compacted_upto; }).ok());
    return upto;
  }
};

INSTANTIATE_TEST_SUITE_P(Engines, LogRetentionTest,
                         ::testing::Values(Engine::kSqlite, Engine::kPostgres), EngineName);

TEST_P(LogRetentionTest, OldRowsASnapshotCoversGoAndTheAnswersStay) {
  std::string live;
  {
    auto s = Open();
    Post(*s, 0, 120);  // snapshots at 50 and 100, all younger than the retention: kept
    EXPECT_EQ(LogRows(), 120);
    EXPECT_EQ(Compacted(*s), 0);
    now_ms_ += 2 * kDayMs;
    Post(*s, 120, 60);  // the snapshot at 150 drops the 120 old rows
    EXPECT_EQ(LogRows(), 60);
    EXPECT_GT(Compacted(*s), 0);
    EXPECT_EQ(s->Tasks()[0].outcomes, 180);
    live = Memory(*s);
    // The ids of the window are remembered though their rows are gone (on PostgreSQL too, whose
    // log's index no longer has them).
    const StatusOr<IngestResult> again = s->Ingest("r", "t", {Step(1), Step(2)});
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again->duplicates, 2);
  }
  {
    auto s = Open();
    EXPECT_EQ(Memory(*s), live) << "a restart answers otherwise";
    ASSERT_TRUE(s->Rebuild().ok());
    EXPECT_EQ(Memory(*s), live) << "a rebuild from the snapshot answers otherwise";
    EXPECT_EQ(s->Tasks()[0].outcomes, 180);
    Post(*s, 1000, 10);
    live = Memory(*s);
  }
  auto s = Open();
  EXPECT_EQ(Memory(*s), live) << "a restart after the rebuild answers otherwise";
  EXPECT_EQ(LogRows(), 70);
}

// What would re-learn the table from the whole log is refused once rows are gone; a definition
// that keeps the learning rules is stored as ever.
TEST_P(LogRetentionTest, ADefinitionThatReLearnsIsRefusedOnceTheLogIsCompacted) {
  auto s = Open();
  Post(*s, 0, 60);
  TaskDefinition def;
  def.start = "NAV";
  ASSERT_TRUE(s->PutDefinition("r", "t", def).ok());
  now_ms_ += 2 * kDayMs;
  Post(*s, 60, 50);
  ASSERT_GT(Compacted(*s), 0);
  const std::string before = Memory(*s);
  def.profile = core::Profile::kPaper;
  const Status refused = s->PutDefinition("r", "t", def);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition) << refused.ToString();
  EXPECT_NE(refused.message().find("--log-retention"), std::string::npos) << refused.message();
  EXPECT_EQ(Memory(*s), before);
  {
    auto store = std::move(storage::OpenStore(db_)).value();  // nothing of it was stored
    const auto tasks = store->Tasks();
    ASSERT_TRUE(tasks.ok() && tasks->size() == 1);
    EXPECT_EQ(tasks->front().profile, "robust");
    EXPECT_GT(tasks->front().compacted_upto, 0);
  }
  def.profile = core::Profile::kRobust;
  def.states = {{"NAV", {"auto", "tele", "shared"}, false}};
  EXPECT_TRUE(s->PutDefinition("r", "t", def).ok());
  s.reset();
  s = Open();
  EXPECT_TRUE(s->WithTask("r", "t", [](const TaskState& t) {
                 ASSERT_TRUE(t.definition);
                 EXPECT_EQ(t.definition->profile, core::Profile::kRobust);
                 EXPECT_EQ(t.definition->states.size(), 1u);
               }).ok());
}

// A snapshot this a3pd cannot read over a compacted log: it refuses to start rather than answer
// from the rows that are left.
TEST_P(LogRetentionTest, AnUnreadableSnapshotOverACompactedLogStopsTheStart) {
  ASSERT_NO_FATAL_FAILURE(CompactAndStop());
  {
    auto store = std::move(storage::OpenStore(db_)).value();
    const std::int64_t task = store->Tasks()->front().id;
    const std::optional<storage::SnapshotRecord> snap = *store->GetSnapshot(task);
    ASSERT_TRUE(snap);
    std::string future;  // the header every version keeps, then what this one does not know
    core::ByteWriter w(&future);
    core::ByteReader r(snap->data);
    std::int64_t magic, version, compacted;
    ASSERT_TRUE(r.Int(&magic) && r.Int(&version) && r.Int(&compacted));
    w.Int(magic);
    w.Int(version + 1);
    w.Int(compacted);
    w.String("a format of the future");
    ASSERT_TRUE(store->PutSnapshot({task, snap->upto, future}, {}).ok());
  }
  ServiceOptions o;
  o.log_retention_s = 24 * 3600;
  auto store = storage::OpenStore(db_);
  ASSERT_TRUE(store.ok());
  const auto s = Service::Open(std::move(store).value(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(s.status().message().find("compacted"), std::string::npos) << s.status().message();
}

// A snapshot that cannot be written takes its compaction with it (one transaction): the old rows
// stay until a snapshot that covers them is stored, and the memory says the log is whole.
TEST_P(LogRetentionTest, AFailedSnapshotDropsNoRow) {
  auto faulty = std::make_unique<storage::FaultyStore>(std::move(storage::OpenStore(db_)).value());
  storage::FaultyStore* f = faulty.get();
  ServiceOptions o;
  o.snapshot_every = 50;
  o.log_retention_s = 24 * 3600;
  o.clock = [this] { return now_ms_; };
  auto s = std::move(Service::Open(std::move(faulty), o)).value();
  Post(*s, 0, 60);
  now_ms_ += 2 * kDayMs;
  f->Fail(storage::FaultyStore::Op::kWriteSnapshotRow, 1);
  Post(*s, 60, 40);  // the snapshot at 100 fails, and its delete with it
  EXPECT_EQ(s->TakeStats().snapshot_failures, 1);
  EXPECT_EQ(LogRows(), 100);
  EXPECT_EQ(Compacted(*s), 0);
  Post(*s, 100, 10);  // tried again: stored, and the old rows go
  EXPECT_GT(Compacted(*s), 0);
  EXPECT_EQ(LogRows(), 50);
}

// The task itself records how far its log was compacted: a snapshot that went missing (a
// migration, a hand) stops the start rather than let a replay of what is left answer.
TEST_P(LogRetentionTest, ALostSnapshotOverACompactedLogStopsTheStart) {
  ASSERT_NO_FATAL_FAILURE(CompactAndStop());
  {
    auto store = std::move(storage::OpenStore(db_)).value();
    ASSERT_TRUE(
        store->DeleteRows(storage::Store::Rows::kSnapshot, store->Tasks()->front().id).ok());
  }
  auto store = storage::OpenStore(db_);
  ASSERT_TRUE(store.ok());
  const auto s = Service::Open(std::move(store).value(), ServiceOptions{});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(s.status().message().find("snapshot"), std::string::npos) << s.status().message();
}

}  // namespace
}  // namespace a3p::server
