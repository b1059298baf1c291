// A node's task leases (server/service/lease_keeper.h) on a throw-away PostgreSQL: renewed while
// the node lives, given up by its own clock when it cannot renew, reported lost when another node
// took them, and released when it stops. Waits are on conditions, each bounded.
#include "server/service/lease_keeper.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include "tests/pg_server.h"

namespace a3p::server {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

template <class F>
bool Within(std::chrono::milliseconds bound, F done) {
  for (const auto give_up = Clock::now() + bound; !done();) {
    if (Clock::now() > give_up) return false;
    std::this_thread::sleep_for(10ms);  // a poll, bounded above
  }
  return true;
}

class LeaseKeeperTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    test::PgServer* pg = test::SharedPgServer(&why);
    if (pg == nullptr && std::getenv("CI") != nullptr) FAIL() << "CI needs PostgreSQL: " << why;
    if (pg == nullptr) GTEST_SKIP() << "no PostgreSQL here: " << why;
    db_ = pg->NewSchema();
    other_ = Store();
    task_ = other_->EnsureTask("r", "t", "robust", 1)->id;
  }
  std::unique_ptr<storage::Store> Store() {
    auto s = storage::OpenStore(db_);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(s).value() : nullptr;
  }
  std::unique_ptr<LeaseKeeper> Keeper(const std::string& owner, std::chrono::milliseconds ttl) {
    return std::make_unique<LeaseKeeper>(Store(), LeaseKeeper::Options{owner, owner + ":8080", ttl},
                                         [this](std::int64_t task) {
                                           std::lock_guard<std::mutex> l(mu_);
                                           lost_.push_back(task);
                                         });
  }
  std::vector<std::int64_t> Lost() {
    std::lock_guard<std::mutex> l(mu_);
    return lost_;
  }

  std::string db_;
  std::unique_ptr<storage::Store> other_;  // another node's connection
  std::int64_t task_ = 0;
  std::mutex mu_;
  std::vector<std::int64_t> lost_;
};

// Renewed every ttl/3: two and a half leases' time later, nobody else can take it.
TEST_F(LeaseKeeperTest, ALiveNodeKeepsItsLeasesPastTheirTtl) {
  auto a = Keeper("a", 1500ms);
  const StatusOr<storage::Lease> taken = a->Take(task_);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  ASSERT_EQ(taken->owner, "a");
  EXPECT_EQ(a->EpochOf(task_), taken->epoch);
  std::this_thread::sleep_for(3750ms);  // the property is about time passing: 2.5 ttl
  const StatusOr<storage::Lease> b = other_->TakeLease(task_, "b", "b:8080", 1500);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->owner, "a");
  EXPECT_EQ(b->url, "a:8080");
  EXPECT_EQ(a->EpochOf(task_), taken->epoch);
  EXPECT_TRUE(Lost().empty());
}

// A node whose renewals cannot run (here its lease row is held by another transaction, as a
// paused process or a cut-off network would hold them back) stops trusting the lease by its own
// clock within ttl, then learns it lost it; a takeover after that has the next epoch. Stopped,
// the node releases nothing it no longer holds.
TEST_F(LeaseKeeperTest, ANodeThatCannotRenewStopsTrustingItsLeaseAndLearnsItLostIt) {
  auto a = Keeper("a", 1000ms);
  const StatusOr<storage::Lease> taken = a->Take(task_);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  PGconn* block = PQconnectdb(db_.c_str());
  ASSERT_EQ(PQstatus(block), CONNECTION_OK);
  PQclear(PQexec(block, "BEGIN"));
  PGresult* r = PQexec(block, "SELECT 1 FROM task_leases FOR UPDATE");
  ASSERT_EQ(PQresultStatus(r), PGRES_TUPLES_OK) << PQerrorMessage(block);
  PQclear(r);
  EXPECT_TRUE(Within(5000ms, [&] { return !a->EpochOf(task_).has_value(); }))
      << "a still trusts a lease it could not renew";
  // Past the database's expiry too, then the renewal is let through: it extends nothing. (The
  // property is about time passing: a renewal waiting since before the expiry may still extend
  // the lease when let through at once; lease_keeper.h.)
  std::this_thread::sleep_for(200ms);
  PQclear(PQexec(block, "COMMIT"));
  PQfinish(block);
  EXPECT_TRUE(Within(10'000ms, [&] { return !Lost().empty(); })) << "no loss reported";
  EXPECT_EQ(Lost(), std::vector<std::int64_t>{task_});
  const StatusOr<storage::Lease> b = other_->TakeLease(task_, "b", "b:8080", 60'000);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->owner, "b");
  EXPECT_EQ(b->epoch, taken->epoch + 1);
  a.reset();  // releases what it holds: nothing
  const StatusOr<storage::Lease> still = other_->TakeLease(task_, "c", "c:8080", 60'000);
  ASSERT_TRUE(still.ok());
  EXPECT_EQ(still->owner, "b");
}

// A node that stops releases its leases: another takes them at once, not after ttl.
TEST_F(LeaseKeeperTest, ANodeThatStopsReleasesItsLeasesAtOnce) {
  auto a = Keeper("a", 60'000ms);
  const StatusOr<storage::Lease> taken = a->Take(task_);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  const StatusOr<storage::Lease> refused = other_->TakeLease(task_, "b", "b:8080", 60'000);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused->owner, "a");
  a.reset();
  const StatusOr<storage::Lease> b = other_->TakeLease(task_, "b", "b:8080", 60'000);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->owner, "b");
  EXPECT_EQ(b->epoch, taken->epoch + 1);
}

// Another node's lease is answered as it stands (its holder and URL), and not held here.
TEST_F(LeaseKeeperTest, AnotherNodesLeaseIsNamedNotHeld) {
  ASSERT_TRUE(other_->TakeLease(task_, "b", "b:8080", 60'000).ok());
  auto a = Keeper("a", 60'000ms);
  const StatusOr<storage::Lease> l = a->Take(task_);
  ASSERT_TRUE(l.ok()) << l.status().ToString();
  EXPECT_EQ(l->owner, "b");
  EXPECT_EQ(l->url, "b:8080");
  EXPECT_FALSE(a->EpochOf(task_).has_value());
  EXPECT_TRUE(a->Trusted().empty());
}

}  // namespace
}  // namespace a3p::server
