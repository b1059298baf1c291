// The service over a fault-injecting store: a failed commit acknowledges nothing and applies
// nothing; replay gives back the same tables.
#include "server/service/service.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "storage/faulty_store.h"

namespace a3p::server {
namespace {

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("a3p_service_" + std::to_string(::getpid()) + "_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Db() const { return (dir_ / "a3p.db").string(); }
  std::filesystem::path dir_;
};

std::vector<StepIn> Steps(int n, int first_id) {
  std::vector<StepIn> s;
  for (int i = 0; i < n; ++i) {
    StepIn x;
    x.state = "NAV";
    x.approach = "auto";
    x.duration = 60.0 + 0.1 * ((first_id + i) % 7);  // an id names one outcome
    x.report_id = "id-" + std::to_string(first_id + i);
    x.end = true;
    s.push_back(x);
  }
  return s;
}

std::string Encoded(Service& s) {
  std::string out;
  EXPECT_TRUE(s.WithTask("r", "t", [&](const TaskState& t) { out = t.table->Encode(); }).ok());
  return out;
}

TEST_F(ServiceTest, FailedCommitAcknowledgesAndAppliesNothing) {
  auto faulty = std::make_unique<storage::FaultyStore>(std::move(*storage::OpenSqliteStore(Db())));
  storage::FaultyStore* f = faulty.get();
  auto service = std::move(*Service::Open(std::move(faulty)));
  ASSERT_TRUE(service->Ingest("r", "t", Steps(20, 0)).ok());
  const std::string before = Encoded(*service);
  f->FailCommits(1);
  const StatusOr<IngestResult> failed = service->Ingest("r", "t", Steps(5, 100));
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(Encoded(*service), before);
  // The same ids resent after the fault are new: nothing of the failed request was kept.
  const StatusOr<IngestResult> retried = service->Ingest("r", "t", Steps(5, 100));
  ASSERT_TRUE(retried.ok());
  EXPECT_EQ(retried->accepted, 5);
  EXPECT_EQ(retried->duplicates, 0);
}

TEST_F(ServiceTest, FailedInsertFailsTheWholeBatch) {
  auto faulty = std::make_unique<storage::FaultyStore>(std::move(*storage::OpenSqliteStore(Db())));
  storage::FaultyStore* f = faulty.get();
  auto service = std::move(*Service::Open(std::move(faulty)));
  f->FailInserts(1);
  EXPECT_FALSE(service->Ingest("r", "t", Steps(3, 0)).ok());
  std::int64_t outcomes = -1;
  ASSERT_TRUE(
      service->WithTask("r", "t", [&](const TaskState& t) { outcomes = t.table->outcomes(); })
          .ok());
  EXPECT_EQ(outcomes, 0);
}

TEST_F(ServiceTest, ReopeningGivesTheSameTableWithAndWithoutSnapshots) {
  std::string live;
  {
    ServiceOptions o;
    o.snapshot_every = 37;
    auto service = std::move(*Service::Open(std::move(*storage::OpenSqliteStore(Db())), o));
    for (int b = 0; b < 20; ++b) ASSERT_TRUE(service->Ingest("r", "t", Steps(13, b * 13)).ok());
    live = Encoded(*service);
  }
  auto service = std::move(*Service::Open(std::move(*storage::OpenSqliteStore(Db()))));
  EXPECT_EQ(Encoded(*service), live);
  ASSERT_TRUE(service->Rebuild().ok());
  EXPECT_EQ(Encoded(*service), live);
  const StatusOr<IngestResult> again = service->Ingest("r", "t", Steps(13, 0));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->duplicates, 13);  // report ids survive the snapshot and the rebuild
}

// A snapshot whose report-id hashes cannot be written is not stored at all (as after a crash
// between its two statements), is counted, and is tried again at the next chance: after a
// restart every acknowledged report id is still known.
TEST_F(ServiceTest, FailedSnapshotIsRetriedAndForgetsNoReportId) {
  {
    auto faulty =
        std::make_unique<storage::FaultyStore>(std::move(*storage::OpenSqliteStore(Db())));
    storage::FaultyStore* f = faulty.get();
    ServiceOptions o;
    o.snapshot_every = 10;
    auto service = std::move(*Service::Open(std::move(faulty), o));
    f->Fail(storage::FaultyStore::Op::kAppendReportKeys, 1000);  // for the service's life
    ASSERT_TRUE(service->Ingest("r", "t", Steps(12, 0)).ok());   // its snapshot fails
    EXPECT_EQ(service->TakeStats().snapshot_failures, 1);
    ASSERT_TRUE(service->Ingest("r", "t", Steps(3, 12)).ok());  // and is tried again
    EXPECT_EQ(service->TakeStats().snapshot_failures, 2);
  }  // the shutdown snapshot fails too
  auto service = std::move(*Service::Open(std::move(*storage::OpenSqliteStore(Db()))));
  const StatusOr<IngestResult> again = service->Ingest("r", "t", Steps(15, 0));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->duplicates, 15);
  EXPECT_EQ(again->accepted, 0);
}

// What the service stamps (created_at, received_ms, history points) comes from its clock.
TEST_F(ServiceTest, TimesComeFromTheInjectedClock) {
  std::int64_t now = 1'700'000'000'000;
  ServiceOptions o;
  o.clock = [&now] { return now; };
  auto service = std::move(*Service::Open(std::move(*storage::OpenSqliteStore(Db())), o));
  ASSERT_TRUE(service->Ingest("r", "t", Steps(2, 0)).ok());
  now += 120'000;  // two minutes later
  ASSERT_TRUE(service->Ingest("r", "t", Steps(2, 2)).ok());
  ASSERT_TRUE(service
                  ->WithTask("r", "t",
                             [&](const TaskState& t) {
                               EXPECT_EQ(t.created_ms, 1'700'000'000'000);
                               // A point per outcome while the log is short (stride 1).
                               ASSERT_EQ(t.history.points().size(), 4u);
                               EXPECT_EQ(t.history.points().front().at_ms, 1'700'000'000'000);
                               EXPECT_EQ(t.history.points().back().at_ms, 1'700'000'120'000);
                               EXPECT_EQ(t.history.points().back().outcomes, 4);
                               EXPECT_EQ(t.history.last_at_ms(), 1'700'000'120'000);
                             })
                  .ok());
  const std::vector<TaskSummary> tasks = service->Tasks();
  ASSERT_EQ(tasks.size(), 1u);
  EXPECT_EQ(tasks[0].last_ms, 1'700'000'120'000);
}

// A definition's event is not derived from the log: a rebuild (or a restart past it) keeps it,
// in log order among the table events the replay makes again.
TEST_F(ServiceTest, DefinitionEventsSurviveARebuildInLogOrder) {
  auto history = [](Service& s) {
    std::vector<std::pair<std::int64_t, bool>> out;  // (log id, definition)
    EXPECT_TRUE(s.WithTask("r", "t", [&](const TaskState& t) {
                   for (const HistoryEvent& e : t.history.events())
                     out.emplace_back(e.log_id, e.definition);
                 }).ok());
    return out;
  };
  std::vector<std::pair<std::int64_t, bool>> live;
  {
    auto service = std::move(*Service::Open(std::move(*storage::OpenSqliteStore(Db()))));
    TaskDefinition def;
    ASSERT_TRUE(service->PutDefinition("r", "t", def).ok());
    ASSERT_TRUE(service->Ingest("r", "t", Steps(20, 0)).ok());
    def.drift = core::DriftMode::kDetect;
    ASSERT_TRUE(service->PutDefinition("r", "t", def).ok());
    ASSERT_TRUE(service->Ingest("r", "t", Steps(20, 100)).ok());
    live = history(*service);
    ASSERT_TRUE(service->Rebuild().ok());
    EXPECT_EQ(history(*service), live) << "the rebuild lost or moved an event";
  }
  const long definitions =
      std::count_if(live.begin(), live.end(), [](auto& e) { return e.second; });
  EXPECT_EQ(definitions, 2);
  EXPECT_TRUE(
      std::is_sorted(live.begin(), live.end(), [](auto& a, auto& b) { return a.first < b.first; }));
  auto restarted = std::move(*Service::Open(std::move(*storage::OpenSqliteStore(Db()))));
  EXPECT_EQ(history(*restarted), live) << "a restart lost or moved an event";
}

}  // namespace
}  // namespace a3p::server
