// Several a3pd nodes on one PostgreSQL database (docs/ops.md, "Running a cluster"): each task is
// answered by the node that holds its lease and any node forwards to it; a node that stops hands
// its tasks on at once, and the next answers the same figures; a node paused past its lease
// never writes for the task again. (The database's own failover: tests/cluster_fault_test.cc.)
#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/daemon.h"
#include "tests/event_stream.h"
#include "tests/pg_server.h"

namespace a3p::testing {
namespace {

using Clock = std::chrono::steady_clock;

// A query's first column, as numbers, on a connection of the test's own.
std::vector<long long> Column(const std::string& db, const std::string& sql) {
  PGconn* c = PQconnectdb(db.c_str());
  PGresult* r = PQexec(c, sql.c_str());
  std::vector<long long> out;
  if (PQresultStatus(r) == PGRES_TUPLES_OK) {
    for (int i = 0; i < PQntuples(r); ++i) {
      out.push_back(PQgetisnull(r, i, 0) ? -1 : std::atoll(PQgetvalue(r, i, 0)));
    }
  }
  PQclear(r);
  PQfinish(c);
  return out;
}

std::string Outcome(const std::string& id, double duration) {
  return R"({"state":"A","approach":"x","duration":)" + std::to_string(duration) +
         R"(,"report_id":")" + id + "\"}";
}

class ClusterNodesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    test::PgServer* pg = test::SharedPgServer(&why);
    if (pg == nullptr && std::getenv("CI") != nullptr) FAIL() << "CI needs PostgreSQL: " << why;
    if (pg == nullptr) GTEST_SKIP() << "no PostgreSQL here: " << why;
    db_ = pg->NewSchema();
  }
  // A node of the cluster; its lease lasts `lease_ms` unrenewed.
  std::unique_ptr<Daemon> Node(const std::string& name, int lease_ms = 2000,
                               std::vector<std::string> more = {}) {
    std::vector<std::string> args{
        "--node",           name, "--lease-ms",      std::to_string(lease_ms),
        "--snapshot-every", "16", "--no-request-log"};
    args.insert(args.end(), more.begin(), more.end());
    return std::make_unique<Daemon>(db_, std::move(args));
  }
  // Posts until answered 200 (a 503 says "again"), within `bound`; the last status.
  static int PostUntilAnswered(Api& api, const std::string& path, const std::string& body,
                               std::chrono::seconds bound = std::chrono::seconds(30)) {
    const auto give_up = Clock::now() + bound;
    for (;;) {
      const Response r = api.Post(path, body);
      if (r.status != 503 && r.status != 0) return r.status;
      if (Clock::now() > give_up) return r.status;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // as Retry-After asks, bounded
    }
  }
  double Metric(int port, const std::string& name) {
    Api api(port);
    return MetricValue(api.Get("/metrics").body, name);
  }
  // The task's log: each row's lease epoch, in log order.
  std::vector<long long> Epochs(const std::string& robot) {
    return Column(db_,
                  "SELECT o.epoch FROM outcomes o JOIN tasks t ON t.id = o.task_id JOIN robots r "
                  "ON r.id = t.robot_id WHERE r.name = '" +
                      robot + "' ORDER BY o.id");
  }

  std::string db_;
};

TEST_F(ClusterNodesTest, AnyNodeAnswersForAnyTaskAndEachTaskHasOneWriter) {
  auto a = Node("a"), b = Node("b");
  Api via_a(a->port()), via_b(b->port());
  const std::string r1 = "/v1/robots/r1/tasks/t";
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(via_a.Post(r1 + "/outcomes", Outcome("a" + std::to_string(i), 2 + i)).status, 200);
  }
  // Node b holds nothing of r1/t: it forwards, and a answers.
  for (int i = 0; i < 5; ++i) {
    const Response r = via_b.Post(r1 + "/outcomes", Outcome("b" + std::to_string(i), 3 + i));
    ASSERT_EQ(r.status, 200) << r.body;
  }
  const Response again = via_b.Post(r1 + "/outcomes", Outcome("a0", 2));
  ASSERT_EQ(again.status, 200);
  EXPECT_EQ(again.json["duplicates"], 1) << again.body;
  const Response table_a = via_a.Get(r1 + "/table"), table_b = via_b.Get(r1 + "/table");
  ASSERT_EQ(table_a.status, 200);
  EXPECT_EQ(table_a.body, table_b.body);
  EXPECT_EQ(table_a.json["outcomes"], 10) << table_a.body;
  const Response missing = via_b.Get("/v1/robots/r9/tasks/t/table");
  EXPECT_EQ(missing.status, 404) << missing.body;
  // A task first seen by b is b's.
  ASSERT_EQ(via_b.Post("/v1/robots/r2/tasks/t/outcomes", Outcome("c0", 4)).status, 200);
  EXPECT_EQ(Metric(a->port(), "a3p_cluster_leases_held"), 1);
  EXPECT_EQ(Metric(b->port(), "a3p_cluster_leases_held"), 1);
  EXPECT_GE(Metric(b->port(), "a3p_cluster_forwards_total"), 7);
  EXPECT_EQ(Metric(a->port(), "a3p_cluster_forwards_total"), 0);
  // One writer per task: every row of r1/t was written under the one epoch a took.
  const std::vector<long long> epochs = Epochs("r1");
  ASSERT_EQ(epochs.size(), 10u);
  for (long long e : epochs) EXPECT_EQ(e, epochs.front());
  EXPECT_GT(epochs.front(), 0);
  // A refused write makes nothing, on the node that would have taken the new task.
  EXPECT_EQ(via_b.Post("/v1/robots/r5/tasks/t/outcomes", R"({"state":"A","duration":-1})").status,
            400);
  EXPECT_EQ(via_a.Get("/v1/robots/r5/tasks/t/table").status, 404);
  EXPECT_TRUE(Column(db_, "SELECT count(*) FROM robots WHERE name = 'r5'") ==
              std::vector<long long>{0});
  // A deletion through either node: the holder deletes, the lease goes with the task.
  const Response deleted = via_b.Delete(r1);
  EXPECT_EQ(deleted.status, 204) << deleted.body;
  EXPECT_EQ(via_a.Get(r1 + "/table").status, 404);
  EXPECT_EQ(via_b.Get(r1 + "/table").status, 404);
  EXPECT_TRUE(Epochs("r1").empty());
  EXPECT_EQ(Metric(a->port(), "a3p_cluster_leases_lost_total"), 0) << "a deletion is no loss";
  // And made again, through the other node: a task new to the cluster.
  ASSERT_EQ(via_b.Post(r1 + "/outcomes", Outcome("a0", 2)).status, 200);
  EXPECT_EQ(via_a.Get(r1 + "/table").json["outcomes"], 1);
}

TEST_F(ClusterNodesTest, ANodeThatStopsHandsItsTasksOnAndTheNextAnswersTheSame) {
  auto a = Node("a", 60'000), b = Node("b", 60'000);  // a lease that never lapses in this test
  Api via_a(a->port()), via_b(b->port());
  const std::string t = "/v1/robots/r1/tasks/t";
  for (int i = 0; i < 50; ++i) {  // past a few snapshots (--snapshot-every 16), and a tail
    ASSERT_EQ(via_a.Post(t + "/outcomes", Outcome("a" + std::to_string(i), 2 + i % 5)).status, 200);
  }
  const Response before = via_a.Get(t + "/table");
  const Response policy_before = via_a.Get(t + "/policy?risk=1");
  ASSERT_EQ(before.status, 200);
  ASSERT_EQ(a->Stop(), 0);  // releases its leases: b takes them at once, not after 60 s
  const auto t0 = Clock::now();
  const Response after = via_b.Get(t + "/table");
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(after.status, 200) << after.body;
  EXPECT_LT(took, 30.0);
  EXPECT_EQ(after.body, before.body);
  EXPECT_EQ(via_b.Get(t + "/policy?risk=1").body, policy_before.body);
  EXPECT_EQ(Metric(b->port(), "a3p_cluster_lease_takes_total"), 1);
  ASSERT_EQ(via_b.Post(t + "/outcomes", Outcome("b0", 3)).status, 200);
  ASSERT_EQ(via_b.Post(t + "/outcomes", Outcome("a7", 4)).json["duplicates"], 1);
  std::printf("a stopped: b answered the task in %.3f s\n", took);
}

// A fleet-wide read, on any node, lists every node's tasks once: the node asks the others for
// their part and says who answered. A node that died is named as missing until its leases lapse;
// then the asking node takes its tasks, and lists them again. Waits are on conditions, bounded.
TEST_F(ClusterNodesTest, FleetWideReadsListEveryNodesTasksAndSayWhoAnswered) {
  auto a = Node("a"), b = Node("b");
  Api via_a(a->port()), via_b(b->port());
  ASSERT_EQ(via_a.Post("/v1/robots/r1/tasks/t1/outcomes", Outcome("1", 2)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r1/tasks/t2/outcomes", Outcome("2", 3)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r2/tasks/t1/outcomes", Outcome("3", 4)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r2/tasks/t1/outcomes", Outcome("4", 5)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r1/tasks/t3/outcomes", Outcome("5", 6)).status, 200);
  // Until `ok` holds of GET `path` on `api` (each node reads who holds what every lease/3).
  const auto until = [](Api& api, const std::string& path, const auto& ok) {
    const auto give_up = Clock::now() + std::chrono::seconds(20);
    Response r = api.Get(path);
    while (!ok(r) && Clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      r = api.Get(path);
    }
    return r;
  };
  const auto both = [](const Response& r) { return r.json["cluster"]["nodes"] == 2; };
  for (Api* api : {&via_a, &via_b}) {
    const Response s = until(*api, "/v1/summary", both);
    ASSERT_EQ(s.status, 200) << s.body;
    EXPECT_EQ(s.json["tasks"], 4) << s.body;
    EXPECT_EQ(s.json["robots"], 2) << s.body;
    EXPECT_EQ(s.json["outcomes"], 5) << s.body;
    EXPECT_EQ(s.json["cluster"]["answered"], 2) << s.body;
    EXPECT_TRUE(s.json["cluster"]["missing"].empty()) << s.body;
    const Response robots = api->Get("/v1/robots");
    ASSERT_EQ(robots.status, 200) << robots.body;
    ASSERT_EQ(robots.json["robots"].size(), 2u) << robots.body;
    EXPECT_EQ(robots.json["robots"][0]["tasks"], 3) << "r1's tasks are on two nodes";
    EXPECT_EQ(robots.json["robots"][1]["outcomes"], 2) << robots.body;
    const Response tasks = api->Get("/v1/robots/r1/tasks");
    ASSERT_EQ(tasks.status, 200) << tasks.body;
    ASSERT_EQ(tasks.json["tasks"].size(), 3u) << tasks.body;
    EXPECT_EQ(tasks.json["tasks"][1]["task"], "t2") << tasks.body;
    // Paged one at a time: every task once, wherever it is.
    std::vector<std::string> paged;
    std::string cursor;
    for (int i = 0; i < 5; ++i) {
      const Response page =
          api->Get("/v1/robots/r1/tasks?limit=1" + (cursor.empty() ? "" : "&cursor=" + cursor));
      ASSERT_EQ(page.status, 200) << page.body;
      for (const auto& t : page.json["tasks"]) paged.push_back(t["task"]);
      if (!page.json.contains("next_cursor")) break;
      cursor = page.json["next_cursor"];
    }
    EXPECT_EQ(paged, (std::vector<std::string>{"t1", "t2", "t3"}));
    const Response fleet = api->Get("/v1/tasks/t1/fleet?risk=1");
    ASSERT_EQ(fleet.status, 200) << fleet.body;
    ASSERT_EQ(fleet.json["robots"].size(), 2u) << fleet.body;
    EXPECT_EQ(fleet.json["robots"][0]["robot"], "r1");
    EXPECT_EQ(fleet.json["robots"][1]["approach"], "x") << "the owner's policy, " << fleet.body;
    EXPECT_TRUE(fleet.json["complete"]) << fleet.body;
    const Response fleet_page = api->Get("/v1/tasks/t1/fleet?limit=1");
    ASSERT_EQ(fleet_page.json["robots"].size(), 1u) << fleet_page.body;
    EXPECT_EQ(fleet_page.json["next_cursor"], "r1") << fleet_page.body;
    EXPECT_EQ(api->Get("/v1/tasks/t9/fleet").status, 404);
    EXPECT_EQ(api->Get("/v1/robots/r9/tasks").status, 404);
  }
  // b dies: a names it as missing, until b's leases lapse (2 s) and a takes b's tasks.
  b->Kill9();
  const Response gap = via_a.Get("/v1/summary");
  ASSERT_EQ(gap.status, 200) << gap.body;
  ASSERT_EQ(gap.json["cluster"]["missing"].size(), 1u) << "b's leases hold 2 s: " << gap.body;
  EXPECT_EQ(gap.json["cluster"]["missing"][0]["node"], "b") << gap.body;
  EXPECT_EQ(gap.json["tasks"], 1) << gap.body;
  EXPECT_EQ(via_a.Get("/v1/robots/r2/tasks").status, 503) << "r2 may be on b: no 404";
  const Response whole = until(via_a, "/v1/summary", [](const Response& r) {
    return r.json["tasks"] == 4 && r.json["cluster"]["missing"].empty();
  });
  EXPECT_EQ(whole.json["tasks"], 4) << whole.body;
  EXPECT_EQ(whole.json["outcomes"], 5) << whole.body;
  EXPECT_EQ(whole.json["cluster"]["nodes"], 1) << whole.body;
  EXPECT_EQ(whole.json["cluster"]["unloaded"], 0) << whole.body;
  std::printf("right after b died, a's summary: %d tasks, missing %s\n",
              gap.json["tasks"].get<int>(), gap.json["cluster"]["missing"].dump().c_str());
  // A node that starts on a database whose tasks nobody holds lists them all at its first read.
  a.reset();
  auto c = Node("c");
  Api via_c(c->port());
  const Response cold =
      until(via_c, "/v1/summary", [](const Response& r) { return r.json["tasks"] == 4; });
  EXPECT_EQ(cold.json["tasks"], 4) << cold.body;
  EXPECT_EQ(Metric(c->port(), "a3p_cluster_leases_held"), 4);
}

// A robot's tasks are counted over the cluster, not per node: two nodes do not give a robot
// twice --max-tasks-per-robot, through posts or definitions.
TEST_F(ClusterNodesTest, ARobotsTasksAreCountedOverEveryNode) {
  auto a = Node("a", 2000, {"--max-tasks-per-robot", "2"});
  auto b = Node("b", 2000, {"--max-tasks-per-robot", "2"});
  Api via_a(a->port()), via_b(b->port());
  ASSERT_EQ(via_a.Post("/v1/robots/r1/tasks/t1/outcomes", Outcome("1", 2)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r1/tasks/t2/outcomes", Outcome("2", 2)).status, 200);
  const Response third = via_a.Post("/v1/robots/r1/tasks/t3/outcomes", Outcome("3", 2));
  EXPECT_EQ(third.status, 409) << third.body;
  EXPECT_NE(third.body.find("--max-tasks-per-robot"), std::string::npos) << third.body;
  EXPECT_EQ(via_b.Put("/v1/robots/r1/tasks/t4", R"({"profile":"robust"})").status, 409);
  EXPECT_EQ(via_a.Post("/v1/robots/r2/tasks/t3/outcomes", Outcome("4", 2)).status, 200)
      << "another robot has room";
  EXPECT_TRUE(Column(db_, "SELECT count(*) FROM tasks") == std::vector<long long>{3});
}

// A change stream on any node shows every node's changes: b's task's outcomes, definition and
// deletion reach a client of a's stream, filters applying, each once.
TEST_F(ClusterNodesTest, AChangeStreamOnOneNodeShowsEveryNodesChanges) {
  auto a = Node("a"), b = Node("b");
  Api via_a(a->port()), via_b(b->port());
  Stream on_a(a->port()), on_b(b->port()), r2_only(a->port(), {}, "?robot=r2");
  ASSERT_EQ(on_a.Status(), 200);
  ASSERT_EQ(on_b.Status(), 200);
  ASSERT_EQ(r2_only.Status(), 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r1/tasks/t/outcomes", Outcome("1", 2)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r2/tasks/t/outcomes", Outcome("2", 3)).status, 200);
  ASSERT_EQ(via_a.Post("/v1/robots/r3/tasks/t/outcomes", Outcome("3", 4)).status, 200);
  for (Stream* s : {&on_a, &on_b}) {
    for (const char* robot : {"r1", "r2", "r3"}) {
      EXPECT_TRUE(s->WaitFor(std::string(R"("robot":")") + robot + R"(","task":"t")", 10))
          << robot << ": " << s->text();
    }
  }
  ASSERT_EQ(via_b.Delete("/v1/robots/r2/tasks/t").status, 204);
  EXPECT_TRUE(r2_only.WaitFor("event: deleted", 10)) << r2_only.text();
  EXPECT_TRUE(on_a.WaitFor("event: deleted", 10)) << on_a.text();
  EXPECT_EQ(r2_only.text().find("r1"), std::string::npos) << r2_only.text();
  // Each change once on each node: none heard back by its own node, none told on again.
  for (Stream* s : {&on_a, &on_b}) {
    const std::string seen = s->text();
    std::size_t outcomes = 0;
    for (std::size_t at = seen.find("event: outcomes"); at != std::string::npos;
         at = seen.find("event: outcomes", at + 1)) {
      ++outcomes;
    }
    EXPECT_EQ(outcomes, 3u) << seen;
    EXPECT_EQ(seen.find("event: reset"), std::string::npos) << seen;
  }
  EXPECT_EQ(Metric(a->port(), "a3p_cluster_leases_held"), 1) << "a holds r3's task only";
}

// Node a is paused (SIGSTOP) longer than its lease while a post waits for it; node b takes the
// task over. When a resumes it must not write under its old lease: its post goes to b.
TEST_F(ClusterNodesTest, ANodePausedPastItsLeaseNeverWritesForTheTaskAgain) {
  auto a = Node("a", 1000), b = Node("b", 1000);
  Api via_a(a->port()), via_b(b->port());
  const std::string t = "/v1/robots/r1/tasks/t/outcomes";
  for (int i = 0; i < 5; ++i)
    ASSERT_EQ(via_a.Post(t, Outcome("a" + std::to_string(i), 2)).status, 200);
  ASSERT_EQ(::kill(a->pid(), SIGSTOP), 0);
  int paused_post = 0;
  std::thread held([&] {
    Api api(a->port());
    paused_post = PostUntilAnswered(api, t, Outcome("held", 5), std::chrono::seconds(60));
  });
  const auto t0 = Clock::now();
  const int taken = PostUntilAnswered(via_b, t, Outcome("b0", 3));
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  ::kill(a->pid(), SIGCONT);
  held.join();
  ASSERT_EQ(taken, 200);
  EXPECT_EQ(paused_post, 200);
  EXPECT_GE(Metric(b->port(), "a3p_cluster_lease_takes_total"), 1);
  EXPECT_GE(Metric(a->port(), "a3p_cluster_leases_lost_total"), 1);
  // The log: a's rows, then b's, each under its own epoch, never a's after b's.
  const std::vector<long long> epochs = Epochs("r1");
  ASSERT_EQ(epochs.size(), 7u);
  for (std::size_t i = 1; i < epochs.size(); ++i) EXPECT_LE(epochs[i - 1], epochs[i]) << i;
  EXPECT_LT(epochs.front(), epochs.back());
  // Both nodes answer the same: a forwards to b now.
  Api a2(a->port());
  const Response from_a = a2.Get("/v1/robots/r1/tasks/t/table");
  EXPECT_EQ(from_a.body, via_b.Get("/v1/robots/r1/tasks/t/table").body);
  EXPECT_EQ(from_a.json["outcomes"], 7);
  std::printf("a paused past its 1 s lease: b took the task over in %.3f s\n", took);
}

// The database restarts under the nodes (a crash: kill -9, then a start on the same data): each
// node's writer, lookups and lease keeper connect again by themselves, so the nodes keep their
// tasks rather than lose them when the lease keeper could not renew.
TEST_F(ClusterNodesTest, TheNodesKeepTheirTasksWhenTheDatabaseRestarts) {
  std::string why;
  test::PgServer* pg = test::SharedPgServer(&why);
  ASSERT_NE(pg, nullptr) << why;
  constexpr int kLeaseMs = 3000;
  auto a = Node("a", kLeaseMs), b = Node("b", kLeaseMs);
  Api via_a(a->port()), via_b(b->port());
  ASSERT_EQ(via_a.Post("/v1/robots/r1/tasks/t/outcomes", Outcome("a0", 2)).status, 200);
  ASSERT_EQ(via_b.Post("/v1/robots/r2/tasks/t/outcomes", Outcome("b0", 2)).status, 200);
  Stream on_a(a->port());  // b's changes reach it through the database
  ASSERT_EQ(on_a.Status(), 200);
  ASSERT_TRUE(pg->Crash());
  ASSERT_TRUE(pg->Restart());
  // Through the other node each time: a lookup, a forward and the owner's commit after the
  // restart.
  EXPECT_EQ(PostUntilAnswered(via_b, "/v1/robots/r1/tasks/t/outcomes", Outcome("a1", 3)), 200);
  EXPECT_EQ(PostUntilAnswered(via_a, "/v1/robots/r2/tasks/t/outcomes", Outcome("b1", 3)), 200);
  // Two leases' time of renewals after the restart: none lost (renewals failing for ever would
  // lose both within one lease).
  for (const auto until = Clock::now() + std::chrono::milliseconds(2 * kLeaseMs);
       Clock::now() < until;) {
    ASSERT_EQ(Metric(a->port(), "a3p_cluster_leases_lost_total"), 0);
    ASSERT_EQ(Metric(b->port(), "a3p_cluster_leases_lost_total"), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // a bounded watch
  }
  EXPECT_EQ(Metric(a->port(), "a3p_cluster_leases_held"), 1);
  EXPECT_EQ(Metric(b->port(), "a3p_cluster_leases_held"), 1);
  EXPECT_EQ(via_b.Get("/v1/robots/r1/tasks/t/table").json["outcomes"], 2);
  // What b told while the database was away is lost: a's stream says so, then hears b again.
  ASSERT_EQ(via_b.Post("/v1/robots/r2/tasks/t/outcomes", Outcome("b2", 4)).status, 200);
  EXPECT_TRUE(on_a.WaitUntil(
      [](const std::string& t) {
        const std::size_t reset = t.find("event: reset");
        return reset != std::string::npos &&
               t.find(R"("robot":"r2","task":"t","at")", reset) != std::string::npos;
      },
      15))
      << on_a.text();
}

// An import makes the tasks it writes its node's; a row of a task another node holds refuses it
// whole, naming that node, and nothing of it is stored.
TEST_F(ClusterNodesTest, AnImportTakesTheLeasesItNeedsAndLeavesAnotherNodesTasksAlone) {
  auto a = Node("a", 60'000), b = Node("b", 60'000);
  Api via_a(a->port()), via_b(b->port());
  ASSERT_EQ(via_a.Post("/v1/robots/r1/tasks/t/outcomes", Outcome("a0", 2)).status, 200);
  std::string csv = "robot,task,state,approach,duration\n";
  for (int i = 0; i < 20; ++i) csv += "r2,t,A,x," + std::to_string(2 + i % 3) + "\n";
  const Response mine = via_b.Post("/v1/import", csv, "text/csv");
  ASSERT_EQ(mine.status, 200) << mine.body;
  EXPECT_EQ(mine.json["rows"], 20);
  EXPECT_EQ(via_a.Get("/v1/robots/r2/tasks/t/table").json["outcomes"], 20) << "forwarded to b";
  const Response theirs = via_b.Post("/v1/import", csv + "r1,t,A,x,9\n", "text/csv");
  EXPECT_EQ(theirs.status, 409) << theirs.body;
  EXPECT_NE(theirs.body.find(a->url()), std::string::npos) << theirs.body;
  EXPECT_EQ(via_b.Get("/v1/robots/r2/tasks/t/table").json["outcomes"], 20);
  EXPECT_EQ(via_b.Get("/v1/robots/r1/tasks/t/table").json["outcomes"], 1);
}

// Tokens live in the database the nodes share: one made or revoked through a node holds on the
// others within their refresh (a second), and a forwarded request carries its token to the owner.
TEST_F(ClusterNodesTest, ATokenMadeOrRevokedThroughOneNodeHoldsOnEveryNode) {
  TempDir dir;
  const std::string admin = "cluster-admin-token-0123456789abcdefghijkl";
  const std::string file = (dir.path() / "admin.token").string();
  { std::ofstream(file) << admin << "\n"; }
  auto node = [&](const std::string& name) {
    return std::make_unique<Daemon>(
        db_,
        std::vector<std::string>{"--node", name, "--admin-token-file", file, "--no-request-log"});
  };
  auto a = node("a"), b = node("b");
  auto as = [](const Daemon& d, const std::string& token) {
    Api api(d.port());
    api.raw().set_bearer_token_auth(token);
    return api;
  };
  Api admin_a = as(*a, admin);
  const Response made =
      admin_a.Post("/v1/tokens", R"({"role":"robot:r1","name":"made through a"})");
  ASSERT_EQ(made.status, 201) << made.body;
  const std::string secret = made.json.value("token", "");
  const std::string id = made.json.value("id", "");
  Api robot_b = as(*b, secret);
  const std::string post = "/v1/robots/r1/tasks/t/outcomes";
  // Until b has read the new token: 401; then 200 (within a bounded wait).
  int status = 0;
  for (const auto give_up = Clock::now() + std::chrono::seconds(10); Clock::now() < give_up;) {
    status = robot_b.Post(post, Outcome("t0", 2)).status;
    if (status != 401) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // a poll, bounded above
  }
  ASSERT_EQ(status, 200);
  EXPECT_EQ(robot_b.Post("/v1/robots/r2/tasks/t/outcomes", Outcome("t1", 2)).status, 403);
  // Its task is b's now: through a, the token is checked by both nodes.
  Api robot_a = as(*a, secret);
  EXPECT_EQ(robot_a.Post(post, Outcome("t2", 2)).status, 200);
  ASSERT_EQ(admin_a.Delete("/v1/tokens/" + id).status, 204);
  for (const auto give_up = Clock::now() + std::chrono::seconds(10); Clock::now() < give_up;) {
    status = robot_b.Post(post, Outcome("t3", 2)).status;
    if (status == 401) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // a poll, bounded above
  }
  EXPECT_EQ(status, 401);
  EXPECT_EQ(robot_a.Post(post, Outcome("t4", 2)).status, 401);
}

}  // namespace
}  // namespace a3p::testing
