// Task leases on PostgreSQL (storage/store.h, "Task leases"): who may take one and when, that a
// write which passed its check is never overtaken by a takeover, and that the database's clock
// alone decides expiry. SQLite has none and says so.
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <unistd.h>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "storage/store.h"
#include "storage/test_rows.h"
#include "tests/pg_server.h"

namespace a3p::storage {
namespace {

using Clock = std::chrono::steady_clock;

class LeaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    pg_ = test::SharedPgServer(&why);
    if (pg_ == nullptr && std::getenv("CI") != nullptr) FAIL() << "CI needs PostgreSQL: " << why;
    if (pg_ == nullptr) GTEST_SKIP() << "no PostgreSQL here: " << why;
    db_ = pg_->NewSchema();
    a_ = Open();
    b_ = Open();
    task_ = a_->EnsureTask("r", "t", "robust", 1)->id;
  }
  std::unique_ptr<Store> Open() {
    auto s = OpenStore(db_);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return std::move(s).value();
  }
  // Takes the lease for `owner` until it is its own (the holder's expired), within `bound`.
  Lease TakeWhenFree(Store& s, const std::string& owner, std::chrono::seconds bound) {
    const auto give_up = Clock::now() + bound;
    StatusOr<Lease> l = s.TakeLease(task_, owner, owner + ":8080", 2000);
    while (l.ok() && l->owner != owner && Clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a poll, bounded above
      l = s.TakeLease(task_, owner, owner + ":8080", 2000);
    }
    EXPECT_TRUE(l.ok()) << l.status().ToString();
    return l.ok() ? *l : Lease{};
  }

  test::PgServer* pg_ = nullptr;
  std::string db_;
  std::unique_ptr<Store> a_, b_;
  std::int64_t task_ = 0;
};

TEST_F(LeaseTest, ATakeBumpsTheEpochAndAnotherNodesUnexpiredLeaseStands) {
  const Lease first = *a_->TakeLease(task_, "a", "a:8080", 60'000);
  EXPECT_EQ(first.owner, "a");
  EXPECT_EQ(first.url, "a:8080");
  EXPECT_EQ(first.epoch, 1);
  EXPECT_GT(first.expires_in_ms, 50'000);
  const Lease refused = *b_->TakeLease(task_, "b", "b:8080", 60'000);  // a's, unexpired
  EXPECT_EQ(refused.owner, "a");
  EXPECT_EQ(refused.epoch, 1);
  // The same node taking again (a restart) gets a new epoch: its earlier incarnation is fenced.
  EXPECT_EQ(a_->TakeLease(task_, "a", "a:8081", 60'000)->epoch, 2);
  const auto renewed = *a_->RenewLeases("a", 60'000);
  ASSERT_EQ(renewed.size(), 1u);
  EXPECT_EQ(renewed[0], std::make_pair(task_, std::int64_t{2}));
  EXPECT_TRUE(b_->RenewLeases("b", 60'000)->empty());
  // Released (a node stopping): taken at once, with the next epoch.
  ASSERT_TRUE(a_->ReleaseLeases("a").ok());
  const Lease taken = *b_->TakeLease(task_, "b", "b:8080", 60'000);
  EXPECT_EQ(taken.owner, "b");
  EXPECT_EQ(taken.epoch, 3);
  EXPECT_TRUE(a_->RenewLeases("a", 60'000)->empty());  // a's is gone: nothing renewed
  // A deleted task takes its lease with it.
  ASSERT_TRUE(b_->DeleteTask(task_).ok());
  EXPECT_EQ(a_->TakeLease(task_, "a", "a:8080", 1000).status().code(), StatusCode::kNotFound);
}

// A write checks its lease first; the check holds the lease row until the write commits, so a
// takeover (the lease expired meanwhile: the writer paused) waits for it, and the writer's next
// check finds the lease lost. Never may both write under one epoch, nor the old owner after.
TEST_F(LeaseTest, AWriteThatPassedItsCheckIsNeverOvertakenAndTheOldOwnerIsFencedAfter) {
  // Long enough to outlast the check on a loaded machine; b's take waits for it to expire.
  const StatusOr<Lease> taken = a_->TakeLease(task_, "a", "a:8080", 2000);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  const Lease mine = *taken;
  const std::pair<std::int64_t, std::int64_t> held[] = {{task_, mine.epoch}};
  ASSERT_TRUE(a_->Begin().ok());
  const StatusOr<std::vector<std::int64_t>> check = a_->LostLeases("a", held);
  ASSERT_TRUE(check.ok()) << check.status().ToString();
  ASSERT_TRUE(check->empty());
  LogRow row = Row(task_, 1.0, "during");
  row.epoch = mine.epoch;
  ASSERT_TRUE(a_->InsertOutcome(&row).ok());
  // b's take blocks at once on the row a's check holds; once a commits, b polls until the lease
  // expired (by the database's clock) and takes it.
  std::atomic<bool> b_took{false};
  Lease b_lease;
  std::thread taker([&] {
    b_lease = TakeWhenFree(*b_, "b", std::chrono::seconds(30));
    b_took = true;
  });
  PGconn* watch = PQconnectdb(db_.c_str());
  bool waiting = false;
  for (const auto give_up = Clock::now() + std::chrono::seconds(30);
       !waiting && !b_took && Clock::now() < give_up;) {
    PGresult* r = PQexec(watch,
                         "SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock' "
                         "AND query LIKE 'INSERT INTO task_leases%'");
    waiting = PQresultStatus(r) == PGRES_TUPLES_OK && std::string(PQgetvalue(r, 0, 0)) != "0";
    PQclear(r);
    if (!waiting) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  PQfinish(watch);
  EXPECT_TRUE(waiting) << "b's take did not wait for a's write";
  EXPECT_FALSE(b_took) << "b took the lease while a's checked write was open";
  const Status committed = a_->Commit();
  taker.join();  // before any assertion can leave: b's take ends within its bound either way
  ASSERT_TRUE(committed.ok()) << committed.ToString();
  EXPECT_EQ(b_lease.owner, "b");
  EXPECT_EQ(b_lease.epoch, mine.epoch + 1);
  // a's next write: the check finds the lease lost, and a writes nothing.
  ASSERT_TRUE(a_->Begin().ok());
  const StatusOr<std::vector<std::int64_t>> lost = a_->LostLeases("a", held);
  ASSERT_TRUE(lost.ok()) << lost.status().ToString();
  EXPECT_EQ(*lost, std::vector<std::int64_t>{task_});
  a_->Rollback();
  // The log has a's row, under a's epoch, before any of b's.
  PGconn* c = PQconnectdb(db_.c_str());
  PGresult* r = PQexec(c, "SELECT epoch FROM outcomes ORDER BY id");
  ASSERT_EQ(PQntuples(r), 1);
  EXPECT_EQ(std::string(PQgetvalue(r, 0, 0)), std::to_string(mine.epoch));
  PQclear(r);
  PQfinish(c);
}

TEST(SqliteLeaseTest, OneFileHasOneDaemonAndSaysSo) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("a3p_leases_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto store = std::move(OpenStore((dir / "a3p.db").string())).value();
  const std::int64_t task = store->EnsureTask("r", "t", "robust", 1)->id;
  const StatusOr<Lease> l = store->TakeLease(task, "a", "a:8080", 1000);
  EXPECT_EQ(l.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(l.status().message().find("PostgreSQL"), std::string::npos);
  store.reset();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace a3p::storage
