// Task leases on PostgreSQL (storage/store.h, "Task leases"): who may take one and when, that a
// write which passed its check is never overtaken by a takeover, and that the database's clock
// alone decides expiry. SQLite has none and says so.
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "storage/store.h"
#include "storage/test_rows.h"
#include "tests/pg_server.h"

namespace a3p::storage {
namespace {

using Clock = std::chrono::steady_clock;
using Held = std::vector<std::pair<std::int64_t, std::int64_t>>;  // (task, epoch)

// The value of a call that must succeed; a failure is reported, and a default stands in for it.
template <class T>
T Ok(StatusOr<T> s) {
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? std::move(s).value() : T{};
}

// Whether, within `bound`, some session waits on a lock running a statement that starts with
// `statement` (or `done` became true first: the waiter finished without being seen waiting).
bool SeenWaitingOnLock(const std::string& db, const std::string& statement,
                       const std::atomic<bool>& done, std::chrono::seconds bound) {
  PGconn* watch = PQconnectdb(db.c_str());
  const std::string query =
      "SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock' AND query LIKE '" +
      statement + "%'";
  bool waiting = false;
  for (const auto give_up = Clock::now() + bound; !waiting && !done && Clock::now() < give_up;) {
    PGresult* r = PQexec(watch, query.c_str());
    waiting = PQresultStatus(r) == PGRES_TUPLES_OK && std::string(PQgetvalue(r, 0, 0)) != "0";
    PQclear(r);
    if (!waiting) std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a bounded poll
  }
  PQfinish(watch);
  return waiting;
}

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
  const Lease first = Ok(a_->TakeLease(task_, "a", "a:8080", 60'000));
  EXPECT_EQ(first.owner, "a");
  EXPECT_EQ(first.url, "a:8080");
  EXPECT_EQ(first.epoch, 1);
  EXPECT_GT(first.expires_in_ms, 50'000);
  const Lease refused = Ok(b_->TakeLease(task_, "b", "b:8080", 60'000));  // a's, unexpired
  EXPECT_EQ(refused.owner, "a");
  EXPECT_EQ(refused.epoch, 1);
  // The same node taking again (a restart) gets a new epoch: its earlier incarnation is fenced.
  EXPECT_EQ(Ok(a_->TakeLease(task_, "a", "a:8081", 60'000)).epoch, 2);
  EXPECT_EQ(Ok(a_->RenewLeases("a", Held{{task_, 2}}, 60'000)), (Held{{task_, 2}}));
  EXPECT_TRUE(Ok(b_->RenewLeases("b", Held{{task_, 2}}, 60'000)).empty());  // not b's
  // Released (a node stopping): taken at once, with the next epoch.
  ASSERT_TRUE(a_->ReleaseLeases("a", Held{{task_, 2}}).ok());
  const Lease taken = Ok(b_->TakeLease(task_, "b", "b:8080", 60'000));
  EXPECT_EQ(taken.owner, "b");
  EXPECT_EQ(taken.epoch, 3);
  EXPECT_TRUE(Ok(a_->RenewLeases("a", Held{{task_, 2}}, 60'000)).empty());  // a's is gone
  // A deleted task takes its lease with it.
  ASSERT_TRUE(b_->DeleteTask(task_).ok());
  EXPECT_EQ(a_->TakeLease(task_, "a", "a:8080", 1000).status().code(), StatusCode::kNotFound);
}

// A node's earlier incarnation (the same name: a restart while the old process was paused, not
// dead) holds an older epoch. Its renewals and its release at stop touch only that epoch, so
// they neither keep alive nor give away what its successor took; its writes are fenced.
TEST_F(LeaseTest, AnEarlierIncarnationNeitherRenewsNorReleasesWhatItsSuccessorTook) {
  const Lease old_one = Ok(a_->TakeLease(task_, "a", "a:8080", 60'000));
  const Lease successor = Ok(b_->TakeLease(task_, "a", "a:8080", 60'000));  // same name
  ASSERT_EQ(successor.epoch, old_one.epoch + 1);
  EXPECT_TRUE(Ok(a_->RenewLeases("a", Held{{task_, old_one.epoch}}, 60'000)).empty());
  ASSERT_TRUE(a_->ReleaseLeases("a", Held{{task_, old_one.epoch}}).ok());
  const Lease after = Ok(b_->TakeLease(task_, "c", "c:8080", 60'000));
  EXPECT_EQ(after.owner, "a") << "the old incarnation's release gave away its successor's lease";
  EXPECT_EQ(after.epoch, successor.epoch);
  EXPECT_GT(after.expires_in_ms, 50'000);
  ASSERT_TRUE(a_->Begin().ok());
  EXPECT_EQ(Ok(a_->LostLeases("a", Held{{task_, old_one.epoch}})),
            std::vector<std::int64_t>{task_});
  a_->Rollback();
  // The successor's own renewal and release work: released, c takes it with the next epoch.
  EXPECT_EQ(Ok(b_->RenewLeases("a", Held{{task_, successor.epoch}}, 60'000)),
            (Held{{task_, successor.epoch}}));
  ASSERT_TRUE(b_->ReleaseLeases("a", Held{{task_, successor.epoch}}).ok());
  EXPECT_EQ(Ok(b_->TakeLease(task_, "c", "c:8080", 60'000)).epoch, successor.epoch + 1);
}

// Renewals lock lease rows in task order, as checks do: with a checked write holding only the
// higher task's row, a renewal of both holds the lower one while it waits for the higher. (In
// the other order it would wait holding nothing, and a check of both, lower first, could then
// deadlock with it.) It extends both once the write commits.
TEST_F(LeaseTest, ARenewalLocksInTaskOrderWaitsForACheckedWriteAndThenExtends) {
  const std::int64_t other = Ok(a_->EnsureTask("r", "u", "robust", 1)).id;
  const std::int64_t low = std::min(task_, other), high = std::max(task_, other);
  const Lease l1 = Ok(a_->TakeLease(low, "a", "a:8080", 60'000));
  const Lease l2 = Ok(a_->TakeLease(high, "a", "a:8080", 60'000));
  ASSERT_TRUE(a_->Begin().ok());
  ASSERT_TRUE(Ok(a_->LostLeases("a", Held{{high, l2.epoch}})).empty());  // holds high's row
  std::atomic<bool> renewed{false};
  StatusOr<Held> result = Held{};
  std::thread renewal([&] {
    result = b_->RenewLeases("a", Held{{high, l2.epoch}, {low, l1.epoch}}, 60'000);
    renewed = true;
  });
  // Seen waiting, then asked: is the lower row locked (by the renewal) already?
  EXPECT_TRUE(SeenWaitingOnLock(db_, "UPDATE task_leases", renewed, std::chrono::seconds(30)))
      << "the renewal did not wait for the checked write";
  PGconn* watch = PQconnectdb(db_.c_str());
  PQclear(PQexec(watch, "BEGIN"));
  PGresult* probe = PQexec(
      watch,
      ("SELECT 1 FROM task_leases WHERE task_id = " + std::to_string(low) + " FOR UPDATE NOWAIT")
          .c_str());
  EXPECT_EQ(PQresultStatus(probe), PGRES_FATAL_ERROR)
      << "the lower task's row was free: the renewal did not lock in task order";
  PQclear(probe);
  PQclear(PQexec(watch, "ROLLBACK"));
  PQfinish(watch);
  const Status committed = a_->Commit();
  renewal.join();
  ASSERT_TRUE(committed.ok()) << committed.ToString();
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(*result, (Held{{low, l1.epoch}, {high, l2.epoch}}));
}

// A write checks its lease first; the check holds the lease row until the write commits, so a
// takeover (the lease expired meanwhile: the writer paused) waits for it, and the writer's next
// check finds the lease lost. Never may both write under one epoch, nor the old owner after.
TEST_F(LeaseTest, AWriteThatPassedItsCheckIsNeverOvertakenAndTheOldOwnerIsFencedAfter) {
  // Long enough to outlast the check on a loaded machine (a sanitizer build under CI's load);
  // b's take waits for it to expire.
  const StatusOr<Lease> taken = a_->TakeLease(task_, "a", "a:8080", 6000);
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
  EXPECT_TRUE(SeenWaitingOnLock(db_, "INSERT INTO task_leases", b_took, std::chrono::seconds(30)))
      << "b's take did not wait for a's write";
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
