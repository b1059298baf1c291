// Test harness: the real a3pd binary on a temporary database and a free port, and an HTTP client
// that records every response so the run can be validated against schemas/openapi.yaml.
#pragma once

#include <httplib.h>
#include <signal.h>
#include <sys/types.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace a3p::testing {

// A temporary directory removed at the end of the test.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  // The test's database `name` for a3pd's --db: a SQLite file here, or, when the test runs on
  // PostgreSQL (A3P_TEST_ENGINE=postgres: ctest's "postgres/" tests), a new schema of the
  // process's throw-away server (tests/pg_server.h), the same one for the same name.
  std::string Db(const std::string& name = "a3p");

 private:
  std::filesystem::path path_;
  std::map<std::string, std::string> schemas_;
};

class Daemon {
 public:
  // Starts a3pd --listen 127.0.0.1:0 --db DB [extra...] and waits for "listening on"; the
  // binary is this build's, or $A3P_DAEMON.
  explicit Daemon(std::string db, std::vector<std::string> extra = {});
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  void Start();
  // Starts again on the port it had (clients reconnect to the same address).
  void Restart();
  void Kill9();  // SIGKILL, then reap
  int Stop();    // SIGTERM, then reap; the exit status
  bool running() const { return pid_ > 0; }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // Its stderr (the access log and messages), a file that lives as long as the daemon.
  const std::string& log_path() const { return log_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

 private:
  std::string db_;
  std::string log_;             // its stderr
  bool temporary_log_ = false;  // removed with the daemon
  std::vector<std::string> extra_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::string listen_ = "127.0.0.1:0";
};

struct Response {
  int status = 0;  // 0: no answer (transport error)
  std::string type;
  std::string body;
  nlohmann::json json;  // parsed body, or discarded
};

// An HTTP client of one daemon; every answer is captured for the schema check.
class Api {
 public:
  explicit Api(int port);
  Response Get(const std::string& path);
  Response Post(const std::string& path, const std::string& body,
                const std::string& type = "application/json");
  Response Put(const std::string& path, const std::string& body,
               const std::string& type = "application/json");
  Response Delete(const std::string& path);
  httplib::Client& raw() { return client_; }

 private:
  Response Finish(const std::string& method, const std::string& path, httplib::Result r);
  httplib::Client client_;
};

// A command's exit code (-1: killed by a signal), stdout and stderr.
struct Ran {
  int code = -1;
  std::string out, err;
};
// Runs `command` with sh; stdout and stderr apart (stderr through a file in `dir`).
Ran Sh(const std::string& command, const TempDir& dir);

// A process's resident set in KiB (/proc/PID/status), -1 when it cannot be read.
long ResidentKb(pid_t pid);

// The value of the unlabelled series `name` in a /metrics answer; -1 when it is not there.
double MetricValue(const std::string& metrics, const std::string& name);

// Records one answer for the schema check (thread-safe).
void Capture(const std::string& method, const std::string& path, const Response& r);

}  // namespace a3p::testing
