// Three a3pd nodes on a replicated PostgreSQL (scripts/cluster.sh: etcd and two Patroni-managed
// PostgreSQL 15 nodes with synchronous replication) behind an edge that hashes on the robot id
// (docs/ops.md, "Running a cluster"), while its machines fail under load, one at a time: the
// database's primary machine (kill -9), the a3pd node owning the busiest task (kill -9, started
// again as a supervisor would), an owner paused past its lease (SIGSTOP, then SIGCONT: it must
// not write again), the new primary's machine, and the edge (killed, started again). Robots post
// through it all, through the edge with report ids and without, and one straight to the nodes in
// turn. After each fault how long writes stopped is printed; at the end every acknowledged
// outcome is in the log exactly once, an unanswered one without an id at most once, no task's
// log goes back to an older lease epoch, and every node answers tables equal to the log and to a
// rebuild from it.
//
// scripts/cluster-test.sh brings the database up and runs this with A3P_CLUSTER_DB (its connection
// string), A3P_CLUSTER_SH (the script that kills and starts its nodes) and A3P_CLUSTER_RUN (its
// folder); without them, skipped.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tests/cluster_harness.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

constexpr int kLeaseMs = 2000;

// The node that holds `robot`'s task's lease now ("" when none does).
std::string OwnerOf(const std::string& db, const std::string& robot) {
  const auto owner = Counts(db,
                            "SELECT l.owner, l.epoch FROM task_leases l JOIN tasks t ON t.id = "
                            "l.task_id JOIN robots r ON r.id = t.robot_id WHERE r.name = '" +
                                robot + "' AND l.expires_at > clock_timestamp()");
  return owner.empty() ? "" : owner.begin()->first;
}

TEST(ClusterFaultTest, MachinesDyingUnderLoadLoseAndDoubleNothing) {
  const std::string db = Env("A3P_CLUSTER_DB");
  if (db.empty() || Env("A3P_CLUSTER_SH").empty() || Env("A3P_CLUSTER_RUN").empty()) {
    GTEST_SKIP() << "run by scripts/cluster-test.sh, which brings the cluster up";
  }
  std::map<std::string, std::unique_ptr<Supervised>> nodes;
  std::vector<int> ports;
  for (const std::string name : {"n1", "n2", "n3"}) {
    nodes[name] = std::make_unique<Supervised>(
        "a3pd-" + name, db,
        std::vector<std::string>{"--node", name, "--lease-ms", std::to_string(kLeaseMs),
                                 "--max-connections-per-client", "0", "--no-request-log"});
    ASSERT_TRUE(nodes[name]->running()) << name << " did not start on the cluster";
    ports.push_back(nodes[name]->port());
  }
  auto edge = std::make_unique<Edge>(ports);
  ASSERT_TRUE(edge->running()) << "the edge (nginx) did not start";
  Tally tally;
  std::atomic<bool> stop{false};
  std::vector<std::thread> robots;
  // The robots stop, and are joined, however the test ends (a failed ASSERT returns early).
  struct JoinAll {
    std::atomic<bool>& stop;
    std::vector<std::thread>& threads;
    ~JoinAll() {
      stop = true;
      for (std::thread& t : threads) {
        if (t.joinable()) t.join();
      }
    }
  } join_all{stop, robots};
  const std::vector<int> via_edge = {edge->port()};
  for (const std::string r : {"r1", "r2"}) {
    robots.emplace_back(Robot, via_edge, r, true, std::cref(stop), std::ref(tally));
  }
  // A client that bypasses the edge, each post to the next node: forwarded, and taken over.
  robots.emplace_back(Robot, ports, "r3", true, std::cref(stop), std::ref(tally));
  robots.emplace_back(Robot, via_edge, "r4", false, std::cref(stop), std::ref(tally));

  ASSERT_TRUE(AckedMore(tally, 300)) << "the load did not get under way";
  enum class Kind { kDatabase, kNodeKilled, kNodePaused, kEdge };
  struct Fault {
    const char* what;
    Kind kind;
  };
  const Fault faults[] = {
      {"kill -9 of the database primary's machine", Kind::kDatabase},
      {"kill -9 of the a3pd node owning the busiest task", Kind::kNodeKilled},
      {"SIGSTOP of r3's task's owner past its lease, then SIGCONT", Kind::kNodePaused},
      {"kill -9 of the new primary's machine", Kind::kDatabase},
      {"a restart of the edge", Kind::kEdge},
  };
  for (const Fault& f : faults) {
    const Clock::time_point at = Clock::now();
    if (f.kind == Kind::kDatabase) {
      const std::optional<std::string> killed = Cluster("kill-primary");
      ASSERT_TRUE(killed) << f.what << ": no primary was found to kill";
      ASSERT_TRUE(AckedMore(tally, 500)) << f.what << ": writes did not resume within 60 s";
      // The standby took over; then the machine comes back, and the cluster is whole again.
      EXPECT_NE(Cluster("primary").value_or(*killed), *killed) << f.what << ": no failover";
      ASSERT_TRUE(Cluster("start-node " + *killed)) << "node " << *killed << " did not start";
      ASSERT_TRUE(Cluster("wait-sync")) << "node " << *killed << " did not rejoin";
    } else if (f.kind == Kind::kNodeKilled) {
      const auto busiest = Counts(db,
                                  "SELECT l.owner, count(*) FROM outcomes o JOIN task_leases l "
                                  "ON l.task_id = o.task_id GROUP BY l.owner ORDER BY 2 DESC "
                                  "LIMIT 1");
      ASSERT_FALSE(busiest.empty()) << "no task has an owner";
      Supervised& victim = *nodes.at(busiest.begin()->first);
      const int exits = victim.exits();
      ASSERT_TRUE(victim.Signal(SIGKILL)) << f.what;
      ASSERT_TRUE(AckedMore(tally, 500)) << f.what << ": writes did not resume within 60 s";
      EXPECT_GT(victim.exits(), exits) << f.what << ": it did not stop";
    } else if (f.kind == Kind::kNodePaused) {
      const std::string owner = OwnerOf(db, "r3");
      ASSERT_FALSE(owner.empty()) << "r3's task has no owner";
      Supervised& paused = *nodes.at(owner);
      ASSERT_TRUE(paused.Signal(SIGSTOP));
      // Another node takes the task over while the owner is stopped (r3's posts through the
      // other nodes find it gone), within a bound.
      std::string next = owner;
      for (const auto give_up = Clock::now() + std::chrono::seconds(30);
           (next == owner || next.empty()) && Clock::now() < give_up;) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));  // a bounded poll
        next = OwnerOf(db, "r3");
      }
      const double taken = std::chrono::duration<double>(Clock::now() - at).count();
      ASSERT_TRUE(paused.Signal(SIGCONT));
      EXPECT_NE(next, owner) << "nobody took r3's task over from the paused " << owner;
      std::printf("%s paused: %s took r3's task over after %.2f s\n", owner.c_str(), next.c_str(),
                  taken);
      ASSERT_TRUE(AckedMore(tally, 500)) << f.what << ": writes did not resume within 60 s";
    } else {
      ASSERT_TRUE(edge->Restart()) << "the edge did not start again";
      ASSERT_TRUE(AckedMore(tally, 500)) << f.what << ": writes did not resume within 60 s";
    }
    const auto [paused, robot] = LongestPauseSince(tally, at);
    std::printf("%s: writes stopped for %.2f s at most (%s's)\n", f.what, paused, robot.c_str());
    EXPECT_LT(paused, 30) << f.what;  // seconds, not until someone wakes up
    ASSERT_TRUE(AckedMore(tally, 100));
  }
  stop = true;
  for (std::thread& t : robots) t.join();  // before the tally is read

  std::lock_guard<std::mutex> l(tally.mu);
  EXPECT_TRUE(tally.failures.empty()) << tally.failures.size() << " answers other than 200 "
                                      << "or \"again\", the first: " << tally.failures.front();
  EXPECT_EQ(tally.without_retry_after, "") << "a 503 without Retry-After";
  int restarts = 0;
  for (const auto& [name, node] : nodes) restarts += node->exits();
  std::printf(
      "acknowledged: %zu with ids, %zu without; refused (and retried): %d; a3pd restarts: %d; "
      "the slowest answer %.2f s\n",
      tally.acked.size(), tally.acked_without_id.size(), tally.refused, restarts, tally.slowest_s);

  // The log: every acknowledged id, and no other (each robot resent every id until it was
  // acknowledged). The log's unique index on (task, report id) keeps an id once; what a retry
  // could count twice is the table, checked below against the log.
  const auto per_id = Counts(db,
                             "SELECT report_id, count(*) FROM outcomes WHERE report_id IS NOT "
                             "NULL GROUP BY report_id");
  std::size_t unacked = 0, lost = 0;
  for (const auto& [id, n] : per_id) unacked += tally.acked.count(id) == 0 ? 1 : 0;
  for (const std::string& id : tally.acked) lost += per_id.count(id) == 0 ? 1 : 0;
  EXPECT_EQ(lost, 0u) << "acknowledged outcomes missing from the log";
  EXPECT_EQ(unacked, 0u) << "ids in the log that were never acknowledged";
  // Without ids, post by post (by its duration): each acknowledged one logged once, each
  // unanswered one at most once, nothing else.
  std::map<double, long long> without;
  for (const auto& [d, n] : Counts(db,
                                   "SELECT o.duration, count(*) FROM outcomes o JOIN tasks t ON "
                                   "t.id = o.task_id JOIN robots r ON r.id = t.robot_id WHERE "
                                   "r.name = 'r4' GROUP BY o.duration")) {
    without[std::strtod(d.c_str(), nullptr)] = n;
  }
  std::size_t missing = 0, twice = 0, unsent = 0;
  for (const double d : tally.acked_without_id) missing += without.count(d) == 0 ? 1 : 0;
  for (const auto& [d, n] : without) {
    twice += n > 1 ? 1 : 0;
    unsent += tally.acked_without_id.count(d) + tally.unanswered_without_id.count(d) == 0 ? 1 : 0;
  }
  EXPECT_EQ(missing, 0u) << "acknowledged posts without an id missing from the log";
  EXPECT_EQ(twice, 0u) << "posts without an id logged twice";
  EXPECT_EQ(unsent, 0u) << "outcomes in the log that no robot sent";

  // Fencing: every row was written under a lease, and no task's log goes back to an older epoch
  // (a node that lost its lease wrote nothing after its successor). The epochs each task's log
  // went through are printed: a takeover is a new one.
  EXPECT_EQ(
      Counts(db, "SELECT 'unfenced', count(*) FROM outcomes WHERE epoch IS NULL").at("unfenced"),
      0);
  EXPECT_TRUE(Counts(db,
                     "SELECT task_id::text, count(*) FROM (SELECT task_id, epoch, lag(epoch) "
                     "OVER (PARTITION BY task_id ORDER BY id) AS before FROM outcomes) x WHERE "
                     "before > epoch GROUP BY task_id")
                  .empty())
      << "a task's log has a row of an older lease epoch after a newer one";
  for (const auto& [robot, epochs] : Counts(db,
                                            "SELECT r.name, count(DISTINCT o.epoch) FROM "
                                            "outcomes o JOIN tasks t ON t.id = o.task_id JOIN "
                                            "robots r ON r.id = t.robot_id GROUP BY r.name")) {
    std::printf("%s's task: written under %lld lease epochs\n", robot.c_str(), epochs);
  }
  EXPECT_GE(Counts(db,
                   "SELECT 'r3', count(DISTINCT o.epoch) FROM outcomes o JOIN tasks t ON t.id = "
                   "o.task_id JOIN robots r ON r.id = t.robot_id WHERE r.name = 'r3'")
                .at("r3"),
            2)
      << "r3's task was never taken over";

  // Every node answers each task's table, equal to the log's counts and to the other nodes'.
  const auto per_robot = Counts(db,
                                "SELECT r.name, count(*) FROM outcomes o JOIN tasks t ON "
                                "t.id = o.task_id JOIN robots r ON r.id = t.robot_id GROUP BY "
                                "r.name");
  std::map<std::string, std::string> tables;
  double reconnects = 0, takes = 0, lost_leases = 0;
  for (const auto& [name, node] : nodes) {
    Api api(node->port());
    for (const std::string r : {"r1", "r2", "r3", "r4"}) {
      const Response t = api.Get("/v1/robots/" + r + "/tasks/t/table");
      ASSERT_EQ(t.status, 200) << name << ", " << r << ": " << t.body;
      EXPECT_EQ(t.json["outcomes"], per_robot.count(r) ? per_robot.at(r) : -1) << name << r;
      if (tables.count(r) == 0) tables[r] = t.body;
      EXPECT_EQ(t.body, tables[r]) << name << " answers " << r << "'s table otherwise";
    }
    const std::string metrics = api.Get("/metrics").body;
    reconnects += MetricValue(metrics, "a3p_database_reconnects_total");
    takes += MetricValue(metrics, "a3p_cluster_lease_takes_total");
    lost_leases += MetricValue(metrics, "a3p_cluster_leases_lost_total");
  }
  std::printf("the nodes' metrics: %.0f database reconnects, %.0f lease takes, %.0f leases lost\n",
              reconnects, takes, lost_leases);
  EXPECT_GE(reconnects, 1);
  EXPECT_GE(lost_leases, 1) << "the paused node did not notice it lost its lease";
  edge.reset();
  nodes.clear();  // the cluster stopped: a rebuild runs on one daemon alone
  Daemon rebuilt(db, {"--no-request-log", "--rebuild"});
  Api again(rebuilt.port());
  for (const auto& [r, body] : tables) {
    EXPECT_EQ(again.Get("/v1/robots/" + r + "/tasks/t/table").body, body) << r;
  }
}

}  // namespace
}  // namespace a3p::testing
