// The clients end to end: the corridor simulator (the real a3p-corridor binary) against a real
// daemon, the over-HTTP run against the in-process one, and the TaskMachine through a daemon
// that is killed in the middle of an episode.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "a3p/task_machine.h"
#include "bench/experiment.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using nlohmann::json;

int RunSimulator(int port, const std::string& args) {
  const std::string cmd = std::string(A3P_CORRIDOR_PATH) +
                          " --server http://127.0.0.1:" + std::to_string(port) + " --quiet " +
                          args + " > /dev/null";
  return std::system(cmd.c_str());
}

TEST(ClientsTest, SimulatorAgainstDaemonLearnsThePapersPolicies) {
  TempDir dir;
  Daemon d(dir.Db());
  ASSERT_EQ(RunSimulator(d.port(), "--episodes 3000 --seed 3 --robots 2 --robot pr2"), 0);
  Api api(d.port());
  for (const char* robot : {"pr2-1", "pr2-2"}) {
    const json t = api.Get(std::string("/v1/robots/") + robot + "/tasks/corridor/table").json;
    EXPECT_EQ(t["entries"], 17) << robot;
    EXPECT_EQ(t["outcomes"], 9000) << robot;
    const json neutral =
        api.Get(std::string("/v1/robots/") + robot + "/tasks/corridor/policy?risk=1").json;
    EXPECT_EQ(neutral["policy"]["START"], "tuck");
    EXPECT_EQ(neutral["policy"]["NAV_PACKED"], "auto");
    const json averse =
        api.Get(std::string("/v1/robots/") + robot + "/tasks/corridor/policy?risk=0").json;
    EXPECT_EQ(averse["policy"]["START"], "keep");
    EXPECT_EQ(averse["policy"]["NAV_UNPACKED"], "auto");
    EXPECT_EQ(averse["policy"]["TASK"], "auto");
  }
}

TEST(ClientsTest, OverHttpTheSameSeedLearnsTheSameTableAsInProcess) {
  TempDir dir;
  Daemon d(dir.Db());
  ASSERT_EQ(RunSimulator(d.port(), "--episodes 2000 --seed 5 --robot r --task same"), 0);
  bench::ExperimentOptions o;
  o.seed = 5;
  o.episodes = 2000;
  const sim::Domain corridor = *sim::LoadDomain(sim::BundledDomainPath("corridor"));
  const auto in_process = bench::RunExperiment(corridor, o);
  Api api(d.port());
  const json t = api.Get("/v1/robots/r/tasks/same/table").json;
  EXPECT_EQ(t["entries"], in_process.table->entries());
  EXPECT_EQ(t["outcomes"], in_process.table->outcomes());
  int pairs = 0;
  for (const json& s : t["states"]) {
    for (const json& a : s["approaches"]) {
      const core::PairEntry* p = in_process.table->Find(s["state"], a["approach"]);
      ASSERT_NE(p, nullptr);
      ++pairs;
      EXPECT_EQ(a["n"].get<std::int64_t>(), p->n());
      EXPECT_EQ(a["q"].get<double>(), p->q());  // bit for bit: JSON doubles round-trip
      const auto modes = p->modes();
      ASSERT_EQ(a["modes"].size(), modes.size());
      for (std::size_t k = 0; k < modes.size(); ++k) {
        EXPECT_EQ(a["modes"][k]["mean"].get<double>(), modes[k].mean);
        EXPECT_EQ(a["modes"][k]["sd"].get<double>(), modes[k].sd);
        EXPECT_EQ(a["modes"][k]["n"].get<std::int64_t>(), modes[k].n);
      }
    }
  }
  EXPECT_EQ(pairs, 10);
}

TEST(ClientsTest, ReproductionOverHttpWritesTheSameResultsAsInProcess) {
#ifndef A3P_REPRODUCE_PATH
  GTEST_SKIP() << "bench/reproduce is not built (A3P_BUILD_BENCH=OFF)";
#else
  TempDir dir;
  Daemon d(dir.Db());
  const std::string http = (dir.path() / "http").string(), local = (dir.path() / "local").string();
  const std::string args = " --seeds 2 --episodes 1500 --policy-episodes 1000 --profile both";
  ASSERT_EQ(RunSimulator(d.port(), "--reproduce --out " + http + args), 0);
  ASSERT_EQ(
      std::system((std::string(A3P_REPRODUCE_PATH) + " --out " + local + args + " > /dev/null 2>&1")
                      .c_str()),
      0);
  auto load = [](const std::string& path) {
    std::ifstream in(path);
    return json::parse(in, nullptr, false);
  };
  const json a = load(http + "/results.json"), b = load(local + "/results.json");
  ASSERT_TRUE(a.is_object() && b.is_object());
  EXPECT_EQ(a["how"], "over HTTP");
  EXPECT_EQ(b["how"], "in process");
  for (const char* key : {"profiles", "oracle", "paper", "true_entries"}) {
    EXPECT_EQ(a[key], b[key]) << key;
  }
  EXPECT_TRUE(std::filesystem::exists(http + "/fig5_entries.dat"));
#endif
}

TEST(ClientsTest, MachineKeepsRunningWhileTheDaemonIsDownAndDeliversEveryStepOnce) {
  TempDir dir;
  Daemon d(dir.Db());
  client::ClientOptions co;
  co.server = d.url();
  co.timeout_seconds = 1.0;
  co.retries = 0;
  client::Client c(co);
  client::TaskMachine m(&c, "r", "resilient");
  std::atomic<int> ticks{0};
  auto step = [&](double secs) {
    return [&, secs] {
      ++ticks;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      return client::StepResult{"done", secs};
    };
  };
  m.AddLearningState("NAV", {{"auto", step(60)}, {"tele", step(120)}}, {{"done", "DOOR"}});
  m.AddPlainState("DOOR", step(3), {{"done", "TASK"}});
  m.AddLearningState("TASK", {{"auto", step(30)}}, {{"done", ""}});
  m.SetStart("NAV");
  const int episodes = 120;
  int fallbacks = 0;
  std::thread chaos([&] {
    while (ticks < 100) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    d.Kill9();  // in the middle of an episode, with reports in flight
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    d.Restart();
  });
  for (int e = 0; e < episodes; ++e) {
    client::RunOptions o;
    o.risk = 0.5;
    StatusOr<client::Trace> t = m.Run(o);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ASSERT_EQ(t->steps.size(), 3u);
    for (const auto& s : t->steps) fallbacks += s.fallback ? 1 : 0;
  }
  chaos.join();
  ASSERT_TRUE(m.Flush().ok());
  EXPECT_EQ(m.queued(), 0u);
  EXPECT_GT(fallbacks, 0) << "the daemon was never seen down: the test did not test anything";
  Api api(d.port());
  const json t = api.Get("/v1/robots/r/tasks/resilient/table").json;
  // Every episode: NAV (with DOOR's 3 s added) and TASK, each learned exactly once.
  EXPECT_EQ(t["outcomes"], 2 * episodes);
  std::int64_t nav = 0;
  for (const json& s : t["states"]) {
    for (const json& a : s["approaches"]) {
      if (s["state"] == "NAV") nav += a["n"].get<std::int64_t>();
      if (s["state"] == "NAV") {
        for (const json& mo : a["modes"])
          EXPECT_TRUE(mo["mean"] == 63.0 || mo["mean"] == 123.0) << mo;
      }
    }
  }
  EXPECT_EQ(nav, episodes);
}

}  // namespace
}  // namespace a3p::testing

namespace a3p::testing {
namespace {

std::string Capture(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  ::pclose(p);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

// The CLI makes a robot token with the admin's; the simulator, the C++ client and the task
// machine it drives then learn with it, over TLS verified against the test's own certificate.
// A token mistake costs no report: the machine runs on its defaults, keeps every report queued
// (a 401 is about the token, not the outcome), says so, and delivers them once the token works.
TEST(ClientsTest, ReportsRefusedForTheirTokenWaitForAWorkingOne) {
  TempDir dir;
  const std::string admin = "clients-test-admin-token-0123456789abcdef";
  std::ofstream(dir.path() / "admin.token") << admin << "\n";
  Daemon d(dir.Db(), {"--admin-token-file", (dir.path() / "admin.token").string()});
  client::ClientOptions co;
  co.server = d.url();
  co.retries = 0;
  client::Client c(co);  // no token
  client::TaskMachine m(&c, "r1", "door");
  m.AddLearningState("OPEN",
                     {{"auto",
                       [] {
                         return client::StepResult{"done", 4.0};
                       }}},
                     {{"done", ""}});
  for (int e = 0; e < 3; ++e) {
    StatusOr<client::Trace> t = m.Run({});
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    EXPECT_TRUE(t->steps[0].fallback);
    EXPECT_TRUE(t->steps[0].queued);
  }
  EXPECT_EQ(m.queued(), 3u);
  ASSERT_TRUE(m.credentials_problem().has_value());
  EXPECT_EQ(m.credentials_problem()->code(), StatusCode::kUnauthenticated);
  EXPECT_TRUE(m.refused().empty()) << "a report refused for its token was set aside";
  c.set_token(admin);
  ASSERT_TRUE(m.Flush().ok());
  EXPECT_EQ(m.queued(), 0u);
  EXPECT_FALSE(m.credentials_problem().has_value());
  StatusOr<client::TableView> table = c.Table("r1", "door");
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  EXPECT_EQ(table->outcomes, 3);
}

TEST(ClientsTest, TokensAndTlsFromTheCliAndTheSimulator) {
  TempDir dir;
  const std::string admin = "clients-test-admin-token-0123456789abcdef";
  std::ofstream(dir.path() / "admin.token") << admin << "\n";
  const std::string cert = (dir.path() / "cert.pem").string(),
                    key = (dir.path() / "key.pem").string();
  ASSERT_EQ(std::system(("openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=127.0.0.1 "
                         "-addext subjectAltName=IP:127.0.0.1 -keyout " +
                         key + " -out " + cert + " >/dev/null 2>&1")
                            .c_str()),
            0);
  Daemon d(dir.Db(), {"--admin-token-file", (dir.path() / "admin.token").string(), "--tls-cert",
                      cert, "--tls-key", key});
  const std::string server =
      " --server https://127.0.0.1:" + std::to_string(d.port()) + " --ca-file " + cert;
  const std::string cli = std::string(A3P_CLI_PATH) + server;
  const std::string robot_token =
      Capture("A3P_TOKEN=" + admin + " " + cli + " token create --role robot:sim-1 2>/dev/null");
  ASSERT_EQ(robot_token.rfind("a3p_", 0), 0u) << robot_token;
  const std::string sim = std::string(A3P_CORRIDOR_PATH) + server + " --quiet --episodes 300 ";
  EXPECT_EQ(std::system((sim + "--token " + robot_token + " --robot sim-1 >/dev/null").c_str()), 0);
  // The same token for another robot is refused; no token at all too.
  EXPECT_NE(
      std::system((sim + "--token " + robot_token + " --robot sim-2 >/dev/null 2>&1").c_str()), 0);
  EXPECT_NE(std::system((sim + "--robot sim-1 >/dev/null 2>&1").c_str()), 0);
  const std::string listed = Capture("A3P_TOKEN=" + admin + " " + cli + " token list");
  EXPECT_NE(listed.find("robot:sim-1"), std::string::npos) << listed;
  EXPECT_EQ(listed.find(robot_token), std::string::npos) << "a listing shows a secret";
  const std::string table =
      Capture(cli + " --token " + robot_token + " --json table --robot sim-1 --task corridor");
  EXPECT_NE(table.find("\"outcomes\":900"), std::string::npos) << table.substr(0, 200);
}

}  // namespace
}  // namespace a3p::testing
