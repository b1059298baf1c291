// PgServer: a throw-away PostgreSQL 15 for tests: initdb into a temporary folder, a free
// loopback port, fsync off (a test's data need not survive power loss). As root, initdb and
// postgres run as the `postgres` user (PostgreSQL refuses root); the server dies with the
// thread that started it (PR_SET_PDEATHSIG) and is stopped by its PID.
//
// Each test takes its own schema (NewSchema): one server per test process serves them all.
//
// Thread safety: none.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace a3p::test {

class PgServer {
 public:
  // Why no server can be started here (the binaries are missing), or nullopt.
  static std::optional<std::string> Unavailable();
  // Started, or nullptr with the reason in *why.
  static std::unique_ptr<PgServer> Start(std::string* why);
  ~PgServer();  // fast shutdown by PID; the folder removed
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  // A connection string to a new, empty schema (the search path of the connection).
  std::string NewSchema();
  // The server's connection string (database `postgres`, no schema chosen).
  std::string conninfo() const;
  int port() const { return port_; }
  pid_t pid() const { return pid_; }

  // kill -9 of the postmaster (its backends follow), then a start on the same data: the
  // committed survives (a crash, not a power loss: fsync is off).
  bool Crash();
  bool Restart();

 private:
  PgServer() = default;
  bool Launch(std::string* why);
  // Starts postgres on `port`: true once it answers, false when it exits or `give_up` passes.
  bool Serve(int port, std::chrono::steady_clock::time_point give_up);

  std::filesystem::path dir_;
  int port_ = 0;
  pid_t pid_ = -1;
  int schemas_ = 0;
};

// The process's server, started at first use (nullptr, with the reason, when none can be).
PgServer* SharedPgServer(std::string* why);

}  // namespace a3p::test
