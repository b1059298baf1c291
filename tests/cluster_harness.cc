#include "tests/cluster_harness.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <httplib.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "bench/child_process.h"

extern char** environ;

namespace a3p::testing {

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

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

std::map<std::string, long long> Counts(const std::string& db, const std::string& sql) {
  std::map<std::string, long long> out;
  PGconn* c = PQconnectdb(db.c_str());
  PGresult* r = PQexec(c, sql.c_str());
  if (PQresultStatus(r) == PGRES_TUPLES_OK) {
    for (int i = 0; i < PQntuples(r); ++i) {
      out[PQgetvalue(r, i, 0)] = std::atoll(PQgetvalue(r, i, 1));
    }
  } else {
    std::fprintf(stderr, "%s: %s\n", sql.c_str(), PQerrorMessage(c));
  }
  PQclear(r);
  PQfinish(c);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Supervised

Supervised::Supervised(std::string name, std::string db, std::vector<std::string> args)
    : name_(std::move(name)), db_(std::move(db)), args_(std::move(args)) {
  if (!Launch()) return;
  watcher_ = std::thread([this] { Watch(); });
}

Supervised::~Supervised() {
  stop_ = true;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::kill(pid_, SIGCONT);  // a paused one stops too
    }
  }
  if (watcher_.joinable()) watcher_.join();  // it reaps the last one
}

bool Supervised::Signal(int sig) {
  std::lock_guard<std::mutex> l(mu_);
  return pid_ > 0 && ::kill(pid_, sig) == 0;
}

bool Supervised::Launch() {
  // This build's a3pd, or $A3P_DAEMON (as tests/daemon.h's Daemon).
  static const std::string binary = Env("A3P_DAEMON").empty() ? A3P_DAEMON_PATH : Env("A3P_DAEMON");
  std::vector<std::string> cmd = {binary, "--listen", "127.0.0.1:" + std::to_string(port_.load()),
                                  "--db", db_};
  cmd.insert(cmd.end(), args_.begin(), args_.end());
  const proc::Child c = proc::Start(cmd, Env("A3P_CLUSTER_RUN") + "/" + name_ + ".log", 30.0);
  if (c.pid <= 0) return false;
  std::lock_guard<std::mutex> l(mu_);
  if (stop_) {  // the destructor came meanwhile: it signalled the one before
    proc::Stop(c.pid, SIGTERM);
    return false;
  }
  pid_ = c.pid;
  port_ = c.port;
  std::ofstream(Env("A3P_CLUSTER_RUN") + "/" + name_ + ".pid") << pid_ << "\n";
  return true;
}

void Supervised::Watch() {
  for (;;) {
    pid_t pid;
    {
      std::lock_guard<std::mutex> l(mu_);
      pid = pid_;
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    {
      std::lock_guard<std::mutex> l(mu_);
      pid_ = -1;
    }
    if (stop_) return;
    ++exits_;
    std::printf("%s exited (%s %d); started again\n", name_.c_str(),
                WIFEXITED(status) ? "status" : "signal",
                WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
    // While the database is away a start fails too: tried again, as a supervisor would.
    while (!Launch()) {
      if (stop_) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Edge

namespace {

int FreePort() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  ::close(s);
  return ntohs(a.sin_port);
}

bool Accepts(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = ::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return ok;
}

}  // namespace

Edge::Edge(const std::vector<int>& node_ports)
    : dir_(Env("A3P_CLUSTER_RUN") + "/edge"), port_(FreePort()) {
  std::filesystem::create_directories(dir_);
  std::ofstream conf(dir_ + "/nginx.conf");
  // One process, no master: it runs as the test's user and dies with one signal.
  conf << "daemon off; master_process off; worker_processes 1;\n"
       << "pid " << dir_ << "/nginx.pid; error_log " << dir_ << "/nginx.err;\n"
       << "events { worker_connections 1024; }\n"
       << "http {\n  access_log off;\n";
  for (const char* t : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"}) {
    conf << "  " << t << "_temp_path " << dir_ << "/" << t << ";\n";
  }
  // The robot id of the path (docs/ops.md, "Running a cluster"); max_fails=0: a node that
  // refuses a connection is skipped for that request only, so robots are not rehashed.
  conf << "  map $uri $a3p_robot { ~^/v1/robots/(?<r>[^/]+)/ $r; default \"\"; }\n"
       << "  upstream a3p {\n    hash $a3p_robot consistent;\n";
  for (int p : node_ports) conf << "    server 127.0.0.1:" << p << " max_fails=0;\n";
  conf << "    keepalive 16;\n  }\n"
       << "  server {\n    listen 127.0.0.1:" << port_ << ";\n"
       << "    location / {\n      proxy_pass http://a3p;\n      proxy_http_version 1.1;\n"
       << "      proxy_set_header Connection \"\";\n      proxy_set_header A3P-Forwarded-By \"\";\n"
       << "      proxy_connect_timeout 1s;\n"
       << "      proxy_read_timeout 15s;\n      proxy_next_upstream error;\n"
       << "      proxy_next_upstream_tries 3;\n    }\n  }\n}\n";
  conf.close();
  Start();
}

Edge::~Edge() {
  if (pid_ > 0) proc::Stop(pid_, SIGKILL);
}

bool Edge::Start() {
  const std::string conf = dir_ + "/nginx.conf", prefix = dir_ + "/";
  const char* argv[] = {"/usr/sbin/nginx", "-p", prefix.c_str(), "-c", conf.c_str(), nullptr};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  const std::string out = dir_ + "/nginx.out";
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, argv[0], &fa, nullptr, const_cast<char**>(argv), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return false;
  pid_ = pid;
  std::ofstream(Env("A3P_CLUSTER_RUN") + "/nginx.pid") << pid_ << "\n";
  for (const auto give_up = Clock::now() + std::chrono::seconds(10); Clock::now() < give_up;) {
    if (Accepts(port_)) return true;
    if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {  // it exited: its log says why
      pid_ = -1;
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // until it listens, bounded
  }
  return false;
}

bool Edge::Restart() {
  if (pid_ > 0) proc::Stop(pid_, SIGKILL);
  pid_ = -1;
  return Start();
}

// ---------------------------------------------------------------------------------------------
// Robots

void Robot(std::vector<int> ports, const std::string& robot, bool with_ids,
           const std::atomic<bool>& stop, Tally& tally) {
  std::vector<std::unique_ptr<httplib::Client>> clients;
  for (int p : ports) {
    clients.push_back(std::make_unique<httplib::Client>("127.0.0.1", p));
    clients.back()->set_connection_timeout(2);
    clients.back()->set_read_timeout(5);  // a robot gives up on a silent node and sends again
  }
  const std::string path = "/v1/robots/" + robot + "/tasks/t/outcomes";
  for (int i = 0; !stop; ++i) {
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
    for (int attempt = 0;; ++attempt) {
      httplib::Client& client = *clients[static_cast<std::size_t>(i + attempt) % clients.size()];
      const Clock::time_point sent = Clock::now();
      const httplib::Result r = client.Post(path, body, "application/json");
      bool again = false;
      {
        std::lock_guard<std::mutex> l(tally.mu);
        const Clock::time_point now = Clock::now();
        tally.slowest_s =
            std::max(tally.slowest_s, std::chrono::duration<double>(now - sent).count());
        // No answer from a3pd: the connection was lost, or the edge had none to give (502, 504).
        const bool unanswered = !r || r->status == 502 || r->status == 504;
        if (r && r->status == 200) {
          if (with_ids) {
            tally.acked.insert(id);
          } else {
            tally.acked_without_id.insert(value);
          }
          tally.acks[robot].push_back(now);
          tally.acked_cv.notify_all();
        } else if (r && !unanswered && r->status != 503) {
          tally.failures.push_back(std::to_string(r->status) + " " + r->body);
        } else if (unanswered && !with_ids) {
          ++tally.refused;
          tally.unanswered_without_id.insert(value);
        } else if (now > give_up) {
          tally.failures.push_back("no 200 for " + id + " in 60 s");
          return;
        } else {
          if (r && r->status == 503 && !r->has_header("Retry-After") &&
              tally.without_retry_after.empty()) {
            tally.without_retry_after = r->body;
          }
          ++tally.refused;
          again = true;
        }
      }
      if (!again) break;
      // Again after a pause, as a robot honouring Retry-After would (sooner: the test is short).
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (stop && !with_ids) break;
    }
  }
}

std::pair<double, std::string> LongestPauseSince(Tally& tally, Clock::time_point fault) {
  std::lock_guard<std::mutex> l(tally.mu);
  std::pair<double, std::string> longest{0.0, ""};
  for (const auto& [robot, acks] : tally.acks) {
    Clock::time_point previous = fault;
    for (auto i = std::lower_bound(acks.begin(), acks.end(), fault); i != acks.end(); ++i) {
      const double gap = std::chrono::duration<double>(*i - previous).count();
      if (gap > longest.first) longest = {gap, robot};
      previous = *i;
    }
  }
  return longest;
}

bool AckedMore(Tally& tally, std::size_t n) {
  std::unique_lock<std::mutex> l(tally.mu);
  const std::size_t target = tally.acked.size() + n;
  return tally.acked_cv.wait_for(l, std::chrono::seconds(60),
                                 [&] { return tally.acked.size() >= target; });
}

}  // namespace a3p::testing
