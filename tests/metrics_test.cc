// /metrics as a Prometheus server reads it: every commit counted (posts and imports), bucket
// bounds that match the values people write in queries, the process_* and a3p_build_info series,
// per-task series bounded by --metrics-tasks, and `promtool check metrics` clean.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "a3p/version.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

// The value of the series line `name` (with its labels, exactly), or -1 when absent.
double Value(const std::string& metrics, const std::string& series) {
  const std::size_t at = metrics.find("\n" + series + " ");
  if (at == std::string::npos) return -1;
  return std::stod(metrics.substr(at + series.size() + 2));
}

std::string Csv(int robot_tasks) {
  std::string csv = "robot,task,state,approach,duration\n";
  for (int t = 0; t < robot_tasks; ++t) {
    for (int i = 0; i <= t; ++i) {
      csv += "r,t" + std::to_string(t) + ",S,a," + std::to_string(10 + i) + "\n";
    }
  }
  return csv;
}

TEST(MetricsTest, ImportsAndPostsAreCountedAndEverySeriesIsWellFormed) {
  TempDir dir;
  Daemon d(dir.Db(), {"--metrics-tasks", "3"});
  Api api(d.port());
  // Five tasks of 1..5 outcomes (15 rows) in one import: one commit.
  ASSERT_EQ(api.Post("/v1/import", Csv(5), "text/csv").status, 200);
  ASSERT_EQ(api.Post("/v1/robots/r/tasks/t0/outcomes",
                     R"({"outcomes":[{"state":"S","approach":"a","duration":3},)"
                     R"({"state":"S","approach":"a","duration":4}]})")
                .status,
            200);
  const Response m = api.Get("/metrics");
  ASSERT_EQ(m.status, 200);
  const std::string& text = m.body;
  EXPECT_EQ(Value(text, "a3p_steps_logged_total"), 17) << text;
  EXPECT_EQ(Value(text, "a3p_commits_total"), 2);
  EXPECT_EQ(Value(text, "a3p_commit_batch_rows_sum"), 17);

  // Bounds as people write them: le="0.005", never 0.0050000000000000001.
  EXPECT_NE(text.find("a3p_commit_duration_seconds_bucket{le=\"0.005\"}"), std::string::npos);
  EXPECT_NE(text.find("le=\"0.00025\""), std::string::npos);
  EXPECT_NE(text.find("le=\"2.5\""), std::string::npos);
  EXPECT_EQ(std::regex_search(text, std::regex(R"(le="[0-9.]*[0-9]{9,}")")), false)
      << "a bucket bound printed with more digits than it has";
  EXPECT_EQ(std::regex_search(text, std::regex(R"(\n[a-z_]+(\{[^}]*\})? [0-9.]+e\+)")), false)
      << "a whole number printed with an exponent";
  EXPECT_NE(text.find("\na3p_commit_batch_rows_bucket{le=\"16384\"} 2\n"), std::string::npos);

  // Per-task series: the three tasks with the most outcomes only (t4: 5, t3: 4, t0: 1 + 2).
  EXPECT_EQ(Value(text, R"(a3p_task_outcomes{robot="r",task="t4"})"), 5);
  EXPECT_EQ(Value(text, R"(a3p_task_outcomes{robot="r",task="t3"})"), 4);
  EXPECT_EQ(Value(text, R"(a3p_task_outcomes{robot="r",task="t0"})"), 3);
  EXPECT_EQ(Value(text, R"(a3p_task_outcomes{robot="r",task="t2"})"), -1);
  EXPECT_EQ(Value(text, "a3p_tasks"), 5);

  // The build and the process.
  EXPECT_EQ(Value(text, std::string("a3p_build_info{version=\"") + kVersion + "\",compiler=\"" +
                            kCompiler + "\"}"),
            1)
      << text.substr(text.find("a3p_build_info"), 200);
  EXPECT_GT(Value(text, "process_resident_memory_bytes"), 1e6);
  EXPECT_GT(Value(text, "process_open_fds"), 3);
  EXPECT_GE(Value(text, "process_cpu_seconds_total"), 0);
  const double start = Value(text, "process_start_time_seconds");
  const double now = static_cast<double>(std::time(nullptr));
  EXPECT_LT(std::abs(now - start), 120) << "start " << start << " now " << now;

  // And Prometheus' own linter has nothing to say (Debian's prometheus package has promtool).
  const std::string file = (dir.path() / "metrics.txt").string();
  std::ofstream(file) << text;
  FILE* p = ::popen(("promtool check metrics < " + file + " 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = ::pclose(p);
  ASSERT_NE(WEXITSTATUS(status), 127) << "promtool is missing: scripts/setup.sh installs it";
  EXPECT_EQ(status, 0) << out;
  EXPECT_EQ(out, "") << out;
}

// The access log (stderr, one JSON line per request): bytes_in is the body as received, sized
// or chunked.
TEST(MetricsTest, TheAccessLogCountsEveryBodyByte) {
  TempDir dir;
  const std::string db = dir.Db();
  Daemon d(db);
  Api api(d.port());
  const std::string post = R"({"state":"S","approach":"a","duration":2.5})";
  ASSERT_EQ(api.Post("/v1/robots/r/tasks/t/outcomes", post).status, 200);
  const std::string csv = Csv(3);
  std::size_t sent = 0;
  const httplib::Result chunked = api.raw().Post(
      "/v1/import",
      [&](std::size_t, httplib::DataSink& sink) {
        const std::size_t n = std::min<std::size_t>(7, csv.size() - sent);  // small chunks
        sink.write(csv.data() + sent, n);
        sent += n;
        if (sent == csv.size()) sink.done();
        return true;
      },
      "text/csv");
  ASSERT_TRUE(chunked);
  ASSERT_EQ(chunked->status, 200) << chunked->body;
  std::vector<nlohmann::json> lines;
  for (int i = 0; i < 100 && lines.size() < 2; ++i) {  // the line follows the answer
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    lines.clear();
    std::ifstream log(d.log_path());
    for (std::string l; std::getline(log, l);) {
      const nlohmann::json j = nlohmann::json::parse(l, nullptr, false);
      if (j.is_object() && j.value("method", "") == "POST") lines.push_back(j);
    }
  }
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["bytes_in"], post.size());
  EXPECT_EQ(lines[1]["route"], "/v1/import");
  EXPECT_EQ(lines[1]["bytes_in"], csv.size());
}

TEST(MetricsTest, NoPerTaskSeriesWithMetricsTasksZero) {
  TempDir dir;
  Daemon d(dir.Db(), {"--metrics-tasks", "0"});
  Api api(d.port());
  ASSERT_EQ(api.Post("/v1/import", Csv(2), "text/csv").status, 200);
  const Response m = api.Get("/metrics");
  EXPECT_EQ(m.body.find("a3p_task_outcomes"), std::string::npos);
  EXPECT_EQ(Value(m.body, "a3p_steps_logged_total"), 3);
}

}  // namespace
}  // namespace a3p::testing
