#include "tests/pg_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <grp.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>
#include <vector>

namespace a3p::test {
namespace {

const std::filesystem::path kBin = "/usr/lib/postgresql/15/bin";  // Debian's postgresql-15

int FreePort() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  int port = 0;
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &n) == 0) {
    port = ntohs(a.sin_port);
  }
  ::close(s);
  return port;
}

// Forks `argv` (as the postgres user when we are root), its output to `log`; the child gets
// SIGQUIT (PostgreSQL's immediate shutdown) when the thread that forked it ends.
pid_t Spawn(const std::vector<std::string>& argv, const std::filesystem::path& log) {
  const passwd* pw = ::geteuid() == 0 ? ::getpwnam("postgres") : nullptr;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  if (pw != nullptr &&
      (::setgroups(0, nullptr) != 0 || ::setgid(pw->pw_gid) != 0 || ::setuid(pw->pw_uid) != 0)) {
    ::_exit(126);
  }
  ::prctl(PR_SET_PDEATHSIG, SIGQUIT);       // after setuid, which clears it
  if (::getppid() != parent) ::_exit(125);  // the parent died before it was set
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
  }
  ::close_range(3, ~0U, 0);  // nothing of the test's (sockets, pipes) lives on in the server
  ::execv(args[0], args.data());
  ::_exit(127);
}

bool Exited(pid_t pid) {
  int status = 0;
  return ::waitpid(pid, &status, WNOHANG) == pid;
}

}  // namespace

std::optional<std::string> PgServer::Unavailable() {
  for (const char* b : {"initdb", "postgres"}) {
    if (::access((kBin / b).c_str(), X_OK) != 0) {
      return (kBin / b).string() + " is missing: install postgresql-15 (scripts/setup.sh)";
    }
  }
  if (::geteuid() == 0 && ::getpwnam("postgres") == nullptr) {
    return "running as root and there is no postgres user to run PostgreSQL as";
  }
  return std::nullopt;
}

std::unique_ptr<PgServer> PgServer::Start(std::string* why) {
  if (auto u = Unavailable()) {
    *why = *u;
    return nullptr;
  }
  std::unique_ptr<PgServer> s(new PgServer());
  std::string tmpl = (std::filesystem::temp_directory_path() / "a3p-pg-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) {
    *why = "mkdtemp failed";
    return nullptr;
  }
  s->dir_ = tmpl;
  if (const passwd* pw = ::geteuid() == 0 ? ::getpwnam("postgres") : nullptr) {
    if (::chown(s->dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0) {
      *why = "cannot give " + s->dir_.string() + " to the postgres user";
      return nullptr;
    }
  }
  const pid_t init = Spawn({(kBin / "initdb").string(), "-D", (s->dir_ / "data").string(), "-U",
                            "a3p", "-A", "trust", "-E", "UTF8", "--no-sync", "--no-instructions"},
                           s->dir_ / "initdb.log");
  int status = 0;
  if (init < 0 || ::waitpid(init, &status, 0) != init || !WIFEXITED(status) ||
      WEXITSTATUS(status) != 0) {
    *why = "initdb failed (see " + (s->dir_ / "initdb.log").string() + ")";
    return nullptr;
  }
  if (!s->Launch(why)) return nullptr;
  return s;
}

bool PgServer::Serve(int port, std::chrono::steady_clock::time_point give_up) {
  port_ = port;
  pid_ = Spawn({(kBin / "postgres").string(), "-D", (dir_ / "data").string(), "-p",
                std::to_string(port), "-k", dir_.string(), "-h", "127.0.0.1", "-c", "fsync=off",
                "-c", "full_page_writes=off", "-c", "max_connections=60"},
               dir_ / "postgres.log");
  const std::string ping = conninfo() + " connect_timeout=2";
  bool exited = false;
  while (!(exited = Exited(pid_)) && std::chrono::steady_clock::now() < give_up) {
    if (PQping(ping.c_str()) == PQPING_OK) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // until it answers
  }
  if (!exited) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
  pid_ = -1;
  return false;
}

bool PgServer::Launch(std::string* why) {
  // A port taken between FreePort and the bind makes postgres exit: try another.
  for (int attempt = 0; attempt < 5; ++attempt) {
    if (Serve(FreePort(), std::chrono::steady_clock::now() + std::chrono::seconds(30))) {
      return true;
    }
  }
  *why = "postgres did not start (see " + (dir_ / "postgres.log").string() + ")";
  return false;
}

PgServer::~PgServer() {
  if (pid_ > 0) {
    ::kill(pid_, SIGINT);  // fast shutdown: no waiting for clients
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!Exited(pid_)) {
      if (std::chrono::steady_clock::now() > give_up) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));  // until it has exited
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

std::string PgServer::conninfo() const {
  return "host=127.0.0.1 port=" + std::to_string(port_) + " user=a3p dbname=postgres";
}

std::string PgServer::NewSchema() {
  const std::string name = "t" + std::to_string(::getpid()) + "_" + std::to_string(++schemas_);
  PGconn* c = PQconnectdb(conninfo().c_str());
  PGresult* r = PQexec(c, ("CREATE SCHEMA " + name).c_str());  // our own name: no user text
  PQclear(r);
  PQfinish(c);
  return conninfo() + " options='-csearch_path=" + name + "'";
}

bool PgServer::Crash() {
  if (pid_ <= 0) return false;
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return true;
}

bool PgServer::Restart() {
  // The same port, so that connection strings handed out stay right; the crashed server's
  // backends may hold it (and its shared memory) for a moment after the postmaster died.
  const int port = port_;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < give_up) {
    if (Serve(port, give_up)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the old backends leave
  }
  return false;
}

PgServer* SharedPgServer(std::string* why) {
  static std::string failed;
  static std::unique_ptr<PgServer> server = PgServer::Start(&failed);
  if (server == nullptr) *why = failed;
  return server.get();
}

}  // namespace a3p::test
