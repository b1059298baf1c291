// a3pd on a replicated PostgreSQL (scripts/cluster.sh: etcd and two Patroni-managed PostgreSQL 15
// nodes with synchronous replication) while its machines die under load, one at a time
// (docs/ops.md, "Running a cluster"): the database's primary machine, then a3pd itself (kill -9,
// started again as a supervisor would), then the new primary's machine. Robots post through it
// all, with report ids and without. After each fault how long writes stopped is printed; at the
// end every acknowledged outcome is in the log exactly once, an unanswered one without an id at
// most once, and the tables equal the log and a rebuild from it.
//
// scripts/cluster-test.sh brings the cluster up and runs this with A3P_CLUSTER_DB (its connection
// string) and A3P_CLUSTER_SH (the script that kills and starts its nodes); without them, skipped.
#include <gtest/gtest.h>
#include <httplib.h>
#include <libpq-fe.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bench/child_process.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using Clock = std::chrono::steady_clock;

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

// scripts/cluster.sh with `args`: its stdout's first line, or nullopt when it failed.
std::optional<std::string> Cluster(const std::string& args) {
  FILE* p = ::popen((Env("A3P_CLUSTER_SH") + " " + args).c_str(), "r");
  if (p == nullptr) return std::nullopt;
  char line[256] = {};
  const bool read = std::fgets(line, sizeof line, p) != nullptr;
  const int status = ::pclose(p);
  if (status != 0) return std::nullopt;
  std::string out = read ? line : "";
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

// Rows of a query's first two columns, on a connection of the test's own (to the primary).
std::map<std::string, long long> Counts(const std::string& db, const char* sql) {
  std::map<std::string, long long> out;
  PGconn* c = PQconnectdb(db.c_str());
  PGresult* r = PQexec(c, sql);
  if (PQresultStatus(r) == PGRES_TUPLES_OK) {
    for (int i = 0; i < PQntuples(r); ++i) {
      out[PQgetvalue(r, i, 0)] = std::atoll(PQgetvalue(r, i, 1));
    }
  } else {
    ADD_FAILURE() << sql << ": " << PQerrorMessage(c);
  }
  PQclear(r);
  PQfinish(c);
  return out;
}

// a3pd kept running as a supervisor keeps it: started again on its port whenever it exits (it
// stops by itself, status 75, when a commit's outcome cannot be learnt; or it was killed), until
// the supervisor is destroyed.
class Supervised {
 public:
  explicit Supervised(std::string db) : db_(std::move(db)) {
    if (!Launch()) return;
    watcher_ = std::thread([this] { Watch(); });
  }
  ~Supervised() {
    stop_ = true;
    if (watcher_.joinable()) watcher_.join();
    std::lock_guard<std::mutex> l(mu_);
    if (pid_ > 0) proc::Stop(pid_, SIGTERM);
  }
  bool running() const { return port_ > 0; }
  int port() const { return port_; }
  int exits() const { return exits_; }
  // Whether there was a process to kill; the watcher reaps it and starts the next.
  bool Kill9() {
    std::lock_guard<std::mutex> l(mu_);
    return pid_ > 0 && ::kill(pid_, SIGKILL) == 0;
  }

 private:
  bool Launch() {
    const std::string listen = "127.0.0.1:" + std::to_string(port_.load());
    const proc::Child c =
        proc::Start({binary_, "--listen", listen, "--db", db_, "--no-request-log"}, log_, 30.0);
    if (c.pid <= 0) return false;
    std::lock_guard<std::mutex> l(mu_);
    pid_ = c.pid;
    port_ = c.port;
    // For scripts/cluster.sh down, should this test itself be killed before it stops a3pd.
    std::ofstream(Env("A3P_CLUSTER_RUN") + "/a3pd.pid") << pid_ << "\n";
    return true;
  }
  void Watch() {
    while (!stop_) {
      pid_t pid;
      {
        std::lock_guard<std::mutex> l(mu_);
        pid = pid_;
      }
      int status = 0;
      if (::waitpid(pid, &status, WNOHANG) != pid) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
      ++exits_;
      std::printf("a3pd exited (%s %d); started again\n", WIFEXITED(status) ? "status" : "signal",
                  WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
      {
        std::lock_guard<std::mutex> l(mu_);
        pid_ = -1;
      }
      // While the database is away a start fails too: tried again, as a supervisor would.
      while (!stop_ && !Launch()) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }

  const std::string db_;
  // This build's, or $A3P_DAEMON (as tests/daemon.h's Daemon, which the rebuild below uses).
  const std::string binary_ = Env("A3P_DAEMON").empty() ? A3P_DAEMON_PATH : Env("A3P_DAEMON");
  const std::string log_ = Env("A3P_CLUSTER_RUN") + "/a3pd.log";
  std::mutex mu_;
  pid_t pid_ = -1;  // under mu_
  std::atomic<int> port_{0};
  std::atomic<int> exits_{0};
  std::atomic<bool> stop_{false};
  std::thread watcher_;
};

// What the robots were told, and when writes stopped and resumed.
struct Tally {
  std::mutex mu;
  std::set<std::string> acked;             // report ids answered 200
  std::set<double> acked_without_id;       // durations of the posts without an id answered 200
  std::set<double> unanswered_without_id;  // ... and of those that got no answer (maybe logged)
  std::vector<std::string> failures;       // answers other than 200 and 503
  int refused = 0;                         // 503s and lost connections, each retried
  std::string without_retry_after;         // the first 503 without Retry-After
  std::vector<Clock::time_point> acks;     // when each 200 came, in order
  double slowest_s = 0;                    // the longest a post waited for its answer (or for none)
};

// One robot posting `count` outcomes of task t, each with a report id when `with_ids`, until
// answered 200: a 503 or a lost connection says "again" (only with an id is a resend after a lost
// connection safe; without, the post is counted as unanswered and the robot goes on).
void Robot(int port, const std::string& robot, bool with_ids, int count,
           const std::atomic<bool>& stop, Tally& tally) {
  httplib::Client client("127.0.0.1", port);
  client.set_connection_timeout(2);
  client.set_read_timeout(10);
  const std::string path = "/v1/robots/" + robot + "/tasks/t/outcomes";
  for (int i = 0; i < count && !stop; ++i) {
    const auto give_up = Clock::now() + std::chrono::seconds(60);
    const std::string id = robot + "-" + std::to_string(i);
    // Each post's duration its own (to the microsecond), so that a post without an id can be
    // found in the log.
    char duration[32];
    std::snprintf(duration, sizeof duration, "%.6f", 1.0 + i % 7 + i * 1e-6);
    const double value = std::strtod(duration, nullptr);
    std::string body = R"({"state":"A","approach":")" + std::string(i % 3 == 0 ? "x" : "y") +
                       R"(","duration":)" + duration;
    body += with_ids ? R"(,"report_id":")" + id + "\"}" : "}";
    for (bool again = true; again;) {
      const Clock::time_point sent = Clock::now();
      const httplib::Result r = client.Post(path, body, "application/json");
      {
        std::lock_guard<std::mutex> l(tally.mu);
        const Clock::time_point now = Clock::now();
        tally.slowest_s =
            std::max(tally.slowest_s, std::chrono::duration<double>(now - sent).count());
        again = false;
        if (r && r->status == 200) {
          if (with_ids) {
            tally.acked.insert(id);
          } else {
            tally.acked_without_id.insert(value);
          }
          tally.acks.push_back(now);
        } else if (r && r->status != 503) {
          tally.failures.push_back(std::to_string(r->status) + " " + r->body);
        } else if (!r && !with_ids) {
          ++tally.refused;
          tally.unanswered_without_id.insert(value);
        } else if (now > give_up) {
          tally.failures.push_back("no 200 for " + id + " in 60 s");
          return;
        } else {
          if (r && !r->has_header("Retry-After") && tally.without_retry_after.empty()) {
            tally.without_retry_after = r->body;
          }
          ++tally.refused;
          again = true;
        }
      }
      // Again after a pause, as a robot honouring Retry-After would (sooner: the test is short).
      if (again) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

// The longest the robots went without an acknowledgement from `fault` on: how long writes
// stopped, whether posts were refused meanwhile or held until the database answered.
double LongestPauseSince(Tally& tally, Clock::time_point fault) {
  std::lock_guard<std::mutex> l(tally.mu);
  Clock::time_point previous = fault;
  double longest = 0;
  for (auto i = std::lower_bound(tally.acks.begin(), tally.acks.end(), fault);
       i != tally.acks.end(); ++i) {
    longest = std::max(longest, std::chrono::duration<double>(*i - previous).count());
    previous = *i;
  }
  return longest;
}

// Waits until `n` more posts than now are acknowledged (bounded).
bool AckedMore(Tally& tally, std::size_t n) {
  std::size_t target;
  {
    std::lock_guard<std::mutex> l(tally.mu);
    target = tally.acked.size() + n;
  }
  const auto give_up = Clock::now() + std::chrono::seconds(60);
  for (;;) {
    {
      std::lock_guard<std::mutex> l(tally.mu);
      if (tally.acked.size() >= target) return true;
    }
    if (Clock::now() > give_up) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

TEST(ClusterFaultTest, MachinesDyingUnderLoadLoseAndDoubleNothing) {
  const std::string db = Env("A3P_CLUSTER_DB");
  if (db.empty() || Env("A3P_CLUSTER_SH").empty()) {
    GTEST_SKIP() << "run by scripts/cluster-test.sh, which brings the cluster up";
  }
  auto a3pd = std::make_unique<Supervised>(db);
  ASSERT_TRUE(a3pd->running()) << "a3pd did not start on the cluster";
  Tally tally;
  std::atomic<bool> stop{false};
  constexpr int kPosts = 100'000;  // in practice bounded by `stop`
  const std::vector<std::string> with_ids = {"r1", "r2", "r3"};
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
  for (const std::string& r : with_ids) {
    robots.emplace_back(Robot, a3pd->port(), r, true, kPosts, std::cref(stop), std::ref(tally));
  }
  robots.emplace_back(Robot, a3pd->port(), "r4", false, kPosts, std::cref(stop), std::ref(tally));

  ASSERT_TRUE(AckedMore(tally, 300)) << "the load did not get under way";
  struct Fault {
    const char* what;
    bool database;  // the primary's machine; else a3pd
  };
  const Fault faults[] = {
      {"kill -9 of the database primary's machine", true},
      {"kill -9 of a3pd", false},
      {"kill -9 of the new primary's machine", true},
  };
  for (const Fault& f : faults) {
    const int exits_before = a3pd->exits();
    std::optional<std::string> killed;  // the database node killed
    const Clock::time_point at = Clock::now();
    if (f.database) {
      killed = Cluster("kill-primary");
      ASSERT_TRUE(killed) << f.what << ": no primary was found to kill";
    } else {
      ASSERT_TRUE(a3pd->Kill9()) << f.what << ": no a3pd was running";
    }
    // Writes resume (within AckedMore's bound), well past the pause.
    ASSERT_TRUE(AckedMore(tally, 500)) << f.what << ": writes did not resume within 60 s";
    const double paused = LongestPauseSince(tally, at);
    std::printf("%s: writes stopped for %.2f s\n", f.what, paused);
    EXPECT_LT(paused, 30) << f.what;  // seconds, not until someone wakes up
    if (!killed) {
      EXPECT_GT(a3pd->exits(), exits_before) << f.what << ": a3pd did not stop";
      continue;
    }
    // The standby took over; then the machine comes back, and the cluster is whole again.
    EXPECT_NE(Cluster("primary").value_or(*killed), *killed) << f.what << ": no failover";
    ASSERT_TRUE(Cluster("start-node " + *killed)) << "node " << *killed << " did not start";
    ASSERT_TRUE(Cluster("wait-sync")) << "node " << *killed << " did not rejoin";
    ASSERT_TRUE(AckedMore(tally, 100));
  }
  stop = true;
  for (std::thread& t : robots) t.join();  // before the tally is read

  std::lock_guard<std::mutex> l(tally.mu);
  EXPECT_TRUE(tally.failures.empty()) << tally.failures.size() << " answers other than 200 "
                                      << "or 503, the first: " << tally.failures.front();
  EXPECT_EQ(tally.without_retry_after, "") << "a 503 without Retry-After";
  std::printf(
      "acknowledged: %zu with ids, %zu without; refused (and retried): %d; "
      "a3pd restarts: %d; the slowest answer %.2f s\n",
      tally.acked.size(), tally.acked_without_id.size(), tally.refused, a3pd->exits(),
      tally.slowest_s);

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
  const auto per_robot = Counts(db,
                                "SELECT r.name, count(*) FROM outcomes o JOIN tasks t ON "
                                "t.id = o.task_id JOIN robots r ON r.id = t.robot_id GROUP BY "
                                "r.name");

  // The tables a3pd answers from equal the log's counts, and a rebuild from the log.
  Api api(a3pd->port());
  std::map<std::string, std::string> tables;
  for (const std::string r : {"r1", "r2", "r3", "r4"}) {
    const Response t = api.Get("/v1/robots/" + r + "/tasks/t/table");
    ASSERT_EQ(t.status, 200) << r << ": " << t.body;
    EXPECT_EQ(t.json["outcomes"], per_robot.count(r) ? per_robot.at(r) : -1) << r;
    tables[r] = t.body;
  }
  // The last fault came after a3pd's restart: its link to the database was lost and opened
  // again, and /metrics says so (docs/ops.md, "Logs and metrics").
  const std::string metrics = api.Get("/metrics").body;
  const double reconnects = MetricValue(metrics, "a3p_database_reconnects_total");
  std::printf("since a3pd's restart: %.0f reconnects, %.0f commits in doubt\n", reconnects,
              MetricValue(metrics, "a3p_commits_in_doubt_total"));
  EXPECT_GE(reconnects, 1);
  a3pd.reset();  // one a3pd on the database at a time
  Daemon rebuilt(db, {"--no-request-log", "--rebuild"});
  Api again(rebuilt.port());
  for (const auto& [r, body] : tables) {
    EXPECT_EQ(again.Get("/v1/robots/" + r + "/tasks/t/table").body, body) << r;
  }
}

}  // namespace
}  // namespace a3p::testing
