#include "tests/daemon.h"

#include "bench/child_process.h"
#include "tests/pg_server.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string_view>
#include <thread>

namespace a3p::testing {
namespace {

std::mutex g_capture_mu;
std::vector<std::string> g_captured;

// At the end of the test binary: every captured answer must validate against the OpenAPI
// document and its schemas (Ajv, run by node).
class SchemaCheck : public ::testing::Environment {
 public:
  void TearDown() override {
    std::vector<std::string> lines;
    {
      std::lock_guard<std::mutex> l(g_capture_mu);
      lines.swap(g_captured);
    }
    if (lines.empty()) return;
    const auto file = std::filesystem::temp_directory_path() /
                      ("a3p_capture_" + std::to_string(::getpid()) + ".jsonl");
    {
      std::ofstream out(file);
      for (const std::string& l : lines) out << l << "\n";
    }
    const std::string cmd =
        "node " A3P_SOURCE_DIR "/tests/schema/validate.mjs '" + file.string() + "' 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string output;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p) != nullptr) output += buf;
    const int rc = ::pclose(p);
    std::filesystem::remove(file);
    EXPECT_EQ(rc, 0) << "responses that do not match their schemas:\n" << output;
  }
};

const auto* const kSchemaCheck = ::testing::AddGlobalTestEnvironment(new SchemaCheck);

}  // namespace

TempDir::TempDir() {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() /
          ("a3p_test_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::Db(const std::string& name) {
  const char* engine = std::getenv("A3P_TEST_ENGINE");
  if (engine == nullptr || std::string_view(engine) != "postgres") {
    return (path_ / (name + ".db")).string();
  }
  auto& schema = schemas_[name];
  if (schema.empty()) {
    std::string why;
    test::PgServer* pg = test::SharedPgServer(&why);
    if (pg == nullptr) throw std::runtime_error("no PostgreSQL for this test: " + why);
    schema = pg->NewSchema();
  }
  return schema;
}

Daemon::Daemon(std::string db, std::vector<std::string> extra)
    : db_(std::move(db)), extra_(std::move(extra)) {
  Start();
}

Daemon::~Daemon() {
  if (pid_ > 0) Stop();
  if (temporary_log_) std::remove(log_.c_str());
}

void Daemon::Start() {
  // Beside a SQLite file (in the test's folder); for a PostgreSQL connection string, in the
  // temporary folder (removed with the daemon).
  if (log_.empty()) {
    static std::atomic<int> n{0};
    log_ = db_.find('=') == std::string::npos
               ? db_ + ".log"
               : (std::filesystem::temp_directory_path() /
                  ("a3pd_" + std::to_string(::getpid()) + "_" + std::to_string(++n) + ".log"))
                     .string();
    temporary_log_ = db_.find('=') != std::string::npos;
  }
  const std::string& log = log_;
  // A3P_DAEMON: another build's a3pd (scripts/check-tsan.sh runs these tests against a
  // ThreadSanitizer build of the daemon alone).
  const char* daemon = std::getenv("A3P_DAEMON");
  std::vector<std::string> args{daemon != nullptr && *daemon != '\0' ? daemon : A3P_DAEMON_PATH,
                                "--listen", listen_, "--db", db_};
  args.insert(args.end(), extra_.begin(), extra_.end());
  const proc::Child child = proc::Start(args, log);
  ASSERT_TRUE(child.pid > 0 && child.first_line.rfind("listening on ", 0) == 0 && child.port > 0)
      << "a3pd did not start: '" << child.first_line << "' (log: " << log << ")";
  pid_ = child.pid;
  port_ = child.port;
}

void Daemon::Restart() {
  listen_ = "127.0.0.1:" + std::to_string(port_);
  Start();
}

void Daemon::Kill9() {
  proc::Stop(pid_, SIGKILL);
  pid_ = -1;
}

int Daemon::Stop() {
  const int code = proc::Stop(pid_, SIGTERM);
  pid_ = -1;
  return code;
}

Ran Sh(const std::string& command, const TempDir& dir) {
  const std::string err_file = (dir.path() / "stderr.txt").string();
  Ran r;
  FILE* p = ::popen((command + " 2>" + err_file).c_str(), "r");
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
  return r;
}

Api::Api(int port) : client_("127.0.0.1", port) {
  client_.set_keep_alive(true);
  client_.set_tcp_nodelay(true);
  client_.set_connection_timeout(5, 0);
  client_.set_read_timeout(60, 0);
}

Response Api::Finish(const std::string& method, const std::string& path, httplib::Result r) {
  Response out;
  if (!r) return out;
  out.status = r->status;
  out.type = r->get_header_value("Content-Type");
  out.body = r->body;
  out.json = nlohmann::json::parse(out.body, nullptr, false);
  Capture(method, path, out);
  return out;
}

Response Api::Get(const std::string& path) {
  return Finish("GET", path, client_.Get(path.c_str()));
}
Response Api::Post(const std::string& path, const std::string& body, const std::string& type) {
  return Finish("POST", path, client_.Post(path.c_str(), body, type.c_str()));
}
Response Api::Put(const std::string& path, const std::string& body, const std::string& type) {
  return Finish("PUT", path, client_.Put(path.c_str(), body, type.c_str()));
}
Response Api::Delete(const std::string& path) {
  return Finish("DELETE", path, client_.Delete(path.c_str()));
}

long ResidentKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

double MetricValue(const std::string& metrics, const std::string& name) {
  const std::string head = "\n" + name + " ";
  const std::size_t at = ("\n" + metrics).find(head);
  if (at == std::string::npos) return -1;
  return std::strtod(metrics.c_str() + at + head.size() - 1, nullptr);
}

void Capture(const std::string& method, const std::string& path, const Response& r) {
  const std::string bare = path.substr(0, path.find('?'));
  nlohmann::json line = {
      {"method", method}, {"path", bare}, {"status", r.status}, {"type", r.type}, {"body", r.body}};
  std::lock_guard<std::mutex> l(g_capture_mu);
  if (g_captured.size() < 20000) {
    g_captured.push_back(line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  }
}

}  // namespace a3p::testing
