// What the cluster fault test (tests/cluster_fault_test.cc) runs and watches: scripts/cluster.sh
// (the database's machines), a3pd nodes kept running as a supervisor would, the edge in front of
// them (nginx, hashing on the robot id), and robots posting outcomes, with a tally of what they
// were told. Every process is stopped by its PID; its PID is also written to the run folder, so
// that `scripts/cluster.sh down` stops what a killed test left.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace a3p::testing {

using Clock = std::chrono::steady_clock;

std::string Env(const char* name);

// scripts/cluster.sh with `args`: its stdout's first line, or nullopt when it failed.
std::optional<std::string> Cluster(const std::string& args);

// Rows of a query's first two columns (key, number), on a connection of the test's own.
std::map<std::string, long long> Counts(const std::string& db, const std::string& sql);

// a3pd (with `args` after --listen and --db) kept running as a supervisor keeps it: started
// again on its port whenever it exits, until destroyed. `name`: its PID file's, in the run folder.
class Supervised {
 public:
  Supervised(std::string name, std::string db, std::vector<std::string> args = {});
  ~Supervised();
  Supervised(const Supervised&) = delete;
  Supervised& operator=(const Supervised&) = delete;
  bool running() const { return port_ > 0; }
  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_.load()); }
  int exits() const { return exits_; }
  // Whether there was a process to signal (SIGKILL: the watcher starts the next).
  bool Signal(int sig);

 private:
  bool Launch();
  void Watch();

  const std::string name_, db_;
  const std::vector<std::string> args_;
  std::mutex mu_;
  pid_t pid_ = -1;  // under mu_
  std::atomic<int> port_{0};
  std::atomic<int> exits_{0};
  std::atomic<bool> stop_{false};
  std::thread watcher_;
};

// nginx in front of the nodes, on a port of its own that stays the same across Restart: each
// robot's requests go to one node (a consistent hash of the robot id in the path), the next when
// that one refuses connections.
class Edge {
 public:
  explicit Edge(const std::vector<int>& node_ports);
  ~Edge();
  bool running() const { return pid_ > 0; }
  int port() const { return port_; }
  // Stopped (SIGKILL: it drops every connection), then started on the same port.
  bool Restart();

 private:
  bool Start();
  std::string dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

// What the robots were told, and when.
struct Tally {
  std::mutex mu;
  std::set<std::string> acked;             // report ids answered 200
  std::set<double> acked_without_id;       // durations of the posts without an id answered 200
  std::set<double> unanswered_without_id;  // ... and of those that got no answer (maybe logged)
  std::vector<std::string> failures;       // answers other than 200 and "again"
  int refused = 0;                         // 503s, gateway errors and lost connections, retried
  std::string without_retry_after;         // the first 503 without Retry-After
  std::map<std::string, std::vector<Clock::time_point>> acks;  // when each 200 came, per robot
  double slowest_s = 0;              // the longest a post waited for its answer (or none)
  std::condition_variable acked_cv;  // an acknowledgement came
};

// One robot posting outcomes of its task t until `stop`, each with a report id when `with_ids`,
// until answered 200: a 503, an edge's 502 or 504 or a lost connection says "again" (only with
// an id is a resend after no answer safe; without, the post is counted unanswered and the robot
// goes on). Each post goes to ports[i % ports.size()]: one port, or several nodes in turn (a
// client that bypasses the edge).
void Robot(std::vector<int> ports, const std::string& robot, bool with_ids,
           const std::atomic<bool>& stop, Tally& tally);

// The longest any robot went without an acknowledgement from `fault` on (each robot's own
// posts: one stopped while the others go on counts), and which robot it was.
std::pair<double, std::string> LongestPauseSince(Tally& tally, Clock::time_point fault);
// Waits until `n` more posts than now are acknowledged (bounded: 60 s).
bool AckedMore(Tally& tally, std::size_t n);

}  // namespace a3p::testing
