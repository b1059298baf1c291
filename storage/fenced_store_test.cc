// The fenced store of a cluster's node (storage/fenced_store.h), on a throw-away PostgreSQL: a
// node writes a task's data only under the lease epoch its memory was loaded with, every kind of
// write is checked in its own transaction, and a node whose lease was taken over writes nothing.
#include "storage/fenced_store.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <cstdlib>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "storage/store.h"
#include "storage/test_rows.h"
#include "tests/pg_server.h"

namespace a3p::storage {
namespace {

// One query's single number, on a connection of the test's own (-1: no such answer).
long long Number(const std::string& db, const std::string& sql) {
  PGconn* c = PQconnectdb(db.c_str());
  PGresult* r = PQexec(c, sql.c_str());
  const long long n =
      PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1 && !PQgetisnull(r, 0, 0)
          ? std::atoll(PQgetvalue(r, 0, 0))
          : -1;
  PQclear(r);
  PQfinish(c);
  return n;
}

class FencedStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    test::PgServer* pg = test::SharedPgServer(&why);
    if (pg == nullptr && std::getenv("CI") != nullptr) FAIL() << "CI needs PostgreSQL: " << why;
    if (pg == nullptr) GTEST_SKIP() << "no PostgreSQL here: " << why;
    db_ = pg->NewSchema();
    leases_ = Open();
    task_ = leases_->EnsureTask("r", "t", "robust", 1)->id;
    fenced_ = MakeFencedStore(
        Open(), {"a", [this](std::int64_t t) { return t == task_ ? believed_ : std::nullopt; },
                 [this](std::span<const std::int64_t> tasks) {
                   lost_.insert(tasks.begin(), tasks.end());
                 }});
  }
  std::unique_ptr<Store> Open() {
    auto s = OpenStore(db_);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return std::move(s).value();
  }
  // Node a takes the lease and believes it holds it at that epoch.
  std::int64_t TakeForA() {
    const StatusOr<Lease> l = leases_->TakeLease(task_, "a", "http://a", 60'000);
    EXPECT_TRUE(l.ok() && l->owner == "a");
    believed_ = l.ok() ? l->epoch : 0;
    return *believed_;
  }
  // Node b takes the lease over (a's released, as if it had lapsed); a still believes its own.
  void TakeOverByB() {
    ASSERT_TRUE(leases_->ReleaseLeases("a", std::vector{std::pair{task_, *believed_}}).ok());
    const StatusOr<Lease> l = leases_->TakeLease(task_, "b", "http://b", 60'000);
    ASSERT_TRUE(l.ok() && l->owner == "b");
  }
  long long Count(const std::string& table) {
    return Number(db_,
                  "SELECT count(*) FROM " + table + " WHERE task_id = " + std::to_string(task_));
  }

  std::string db_;
  std::unique_ptr<Store> leases_, fenced_;
  std::int64_t task_ = 0;
  std::optional<std::int64_t> believed_;
  std::set<std::int64_t> lost_;
};

TEST_F(FencedStoreTest, TheHoldersWritesCommitAndTheLogNamesTheirEpoch) {
  const std::int64_t epoch = TakeForA();
  ASSERT_TRUE(fenced_->Begin().ok());
  LogRow row = Row(task_, 2.5);
  ASSERT_TRUE(fenced_->InsertOutcome(&row).ok());
  ASSERT_TRUE(fenced_->Commit().ok());
  EXPECT_EQ(Number(db_, "SELECT epoch FROM outcomes WHERE task_id = " + std::to_string(task_)),
            epoch);
  // Writes outside a transaction commit in one of their own.
  ASSERT_TRUE(fenced_->SetTaskDefinition(task_, "robust", "{}").ok());
  ASSERT_TRUE(fenced_->PutSnapshot({task_, row.id, "snap"}, {}).ok());
  EXPECT_EQ(Count("snapshots"), 1);
  // The holder deletes its task, whose lease row goes with it.
  ASSERT_TRUE(fenced_->DeleteTask(task_).ok());
  EXPECT_EQ(Number(db_, "SELECT count(*) FROM tasks"), 0);
  EXPECT_EQ(Count("task_leases"), 0);
  EXPECT_TRUE(lost_.empty());
}

TEST_F(FencedStoreTest, ATaskTheNodeDoesNotHoldIsRefusedBeforeAnythingIsWritten) {
  believed_.reset();
  ASSERT_TRUE(fenced_->Begin().ok());
  LogRow row = Row(task_, 2.5);
  EXPECT_EQ(fenced_->InsertOutcome(&row).code(), StatusCode::kUnavailable);
  fenced_->Rollback();
  EXPECT_EQ(fenced_->SetTaskDefinition(task_, "paper", "{}").code(), StatusCode::kUnavailable);
  EXPECT_EQ(fenced_->PutSnapshot({task_, 1, "snap"}, {}).code(), StatusCode::kUnavailable);
  EXPECT_EQ(fenced_->DeleteTask(task_).code(), StatusCode::kUnavailable);
  EXPECT_EQ(Count("outcomes"), 0);
  EXPECT_EQ(Count("snapshots"), 0);
  EXPECT_EQ(Number(db_, "SELECT count(*) FROM tasks WHERE profile = 'robust'"), 1);
  // Creating a task names it; it writes none of a task's data, so it needs no lease.
  EXPECT_TRUE(fenced_->EnsureTask("r", "u", "robust", 2).ok());
}

// A node that still believes its lease after another node took it over (it was paused, or cut
// off from the database) writes nothing at all, and learns that it lost the task.
TEST_F(FencedStoreTest, ANodeWhoseLeaseWasTakenOverWritesNothingAndIsToldSo) {
  TakeForA();
  TakeOverByB();
  ASSERT_TRUE(fenced_->Begin().ok());
  LogRow row = Row(task_, 2.5);
  ASSERT_TRUE(fenced_->InsertOutcome(&row).ok());  // inside the transaction: not yet checked
  EXPECT_EQ(fenced_->Commit().code(), StatusCode::kUnavailable);
  EXPECT_EQ(lost_, std::set<std::int64_t>{task_});
  EXPECT_EQ(Count("outcomes"), 0);
  // Every other kind of write, each in a transaction of its own.
  EXPECT_EQ(fenced_->SetTaskDefinition(task_, "paper", "{}").code(), StatusCode::kUnavailable);
  EXPECT_EQ(fenced_->PutSnapshot({task_, 1, "snap"}, {}).code(), StatusCode::kUnavailable);
  EXPECT_EQ(fenced_->ClearDerived(task_).code(), StatusCode::kUnavailable);
  EXPECT_EQ(
      fenced_->InsertEvents(std::vector{EventRecord{task_, 1, 1, "drift", "A", "x", 1.0, 1, ""}})
          .code(),
      StatusCode::kUnavailable);
  EXPECT_EQ(fenced_->DeleteTask(task_).code(), StatusCode::kUnavailable);
  EXPECT_EQ(Count("snapshots"), 0);
  EXPECT_EQ(Count("events"), 0);
  EXPECT_EQ(Number(db_, "SELECT count(*) FROM tasks WHERE profile = 'robust'"), 1);
  // The store goes on: the task's new holder's belief lets this node write again.
  believed_ = Number(db_, "SELECT epoch FROM task_leases WHERE task_id = " + std::to_string(task_));
  ASSERT_TRUE(fenced_->Begin().ok());
  ASSERT_TRUE(fenced_->InsertOutcome(&row).ok());
  EXPECT_EQ(fenced_->Commit().code(), StatusCode::kUnavailable);  // held by b, not by a
}

}  // namespace
}  // namespace a3p::storage
