// Bounded work per query (docs/architecture.md, "What a policy search costs"): a cyclic task of 200
// states is answered by the moment search, a query past its budget is 503 problem+json and costs
// nothing after, and SIGTERM stops the daemon within seconds while queries run. No search on the
// write path: an import of a fleet's 20-pair task leaves other robots' posts answered at once,
// its history's policies searched in the background.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tests/corridor_feed.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

std::string State(int i) { return "G" + std::to_string(1000 + i); }

// G_i -a-> G_i+1 (10 s), G_i -b-> G_i-1 (5 s); the task ends after G_199's a.
void FeedCycle(Api& api, int n) {
  json outcomes = json::array();
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 5; ++k) {
      json a = {{"state", State(i)}, {"approach", "a"}, {"duration", 10.0 + 0.1 * k}};
      if (i + 1 < n) {
        a["next_state"] = State(i + 1);
      } else {
        a["end"] = true;
      }
      outcomes.push_back(a);
      outcomes.push_back({{"state", State(i)},
                          {"approach", "b"},
                          {"duration", 5.0 + 0.1 * k},
                          {"next_state", State(std::max(0, i - 1))}});
    }
  }
  const Response r =
      api.Post("/v1/robots/r1/tasks/cycle/outcomes", json{{"outcomes", outcomes}}.dump());
  ASSERT_EQ(r.status, 200) << r.body;
  ASSERT_EQ(api.Put("/v1/robots/r1/tasks/cycle", json{{"start", State(0)}}.dump()).status, 200);
}

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

TEST(BoundedWorkTest, ACyclicTaskOf200StatesIsAnsweredOrRefusedWithinItsBudget) {
  TempDir dir;
  Daemon d(dir.Db(), {"--query-budget", "2", "--no-request-log"});
  Api api(d.port());
  FeedCycle(api, 200);
  auto t0 = Clock::now();
  const Response policy = api.Get("/v1/robots/r1/tasks/cycle/policy?risk=0.1");
  ASSERT_EQ(policy.status, 200) << policy.body.substr(0, 300);
  EXPECT_EQ(policy.json["method"], "moment-descent");
  EXPECT_EQ(policy.json["policy"][State(0)], "a");
  EXPECT_EQ(policy.json["policy"][State(199)], "a");
  EXPECT_LT(Seconds(t0), 2.5);
  t0 = Clock::now();
  const Response curve = api.Get("/v1/robots/r1/tasks/cycle/risk-curve?steps=1001");
  EXPECT_TRUE(curve.status == 200 || curve.status == 503) << curve.status;
  if (curve.status == 503) {
    EXPECT_EQ(curve.type, "application/problem+json");
    EXPECT_NE(curve.json["detail"].get<std::string>().find("budget"), std::string::npos);
  }
  EXPECT_LT(Seconds(t0), 3.0) << "the risk curve outlived its budget";
  EXPECT_EQ(api.Get("/healthz").status, 200);
}

// A budget spent before the search weighed a single policy (a microsecond) answers 503 on
// every query route; the daemon used to read past an empty policy and crash.
TEST(BoundedWorkTest, AQueryWhoseBudgetIsSpentAtOnceAnswers503) {
  TempDir dir;
  Daemon d(dir.Db(), {"--query-budget", "0.000001", "--no-request-log"});
  Api api(d.port());
  FeedUniformEpisodes(api, "r", "corridor", 300, 4, 300);
  const std::string t = "/v1/robots/r/tasks/corridor";
  for (const std::string& q :
       {t + "/decision?state=START&risk=0.5", t + "/decision?state=START&risk=0.5&explore=1",
        t + "/explore?state=START&greedy=risk&risk=0.5", t + "/policy?risk=0",
        t + "/risk-curve?steps=11"}) {
    const Response r = api.Get(q);
    EXPECT_EQ(r.status, 503) << q << ": " << r.body;
    // "Again, later", and when: every 503 says it (docs/api.md, "Errors").
    const httplib::Result again = api.raw().Get(q);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->get_header_value("Retry-After"), "1") << q;
  }
  // The fleet view answers what fitted: the rows, without policies.
  const Response fleet = api.Get("/v1/tasks/corridor/fleet?risk=0");
  EXPECT_EQ(fleet.status, 200) << fleet.body;
  EXPECT_EQ(fleet.json["complete"], false);
  EXPECT_FALSE(fleet.json["robots"][0].contains("policy"));
  EXPECT_EQ(api.Get("/healthz").status, 200) << "still serving";
  EXPECT_EQ(d.Stop(), 0);
}

TEST(BoundedWorkTest, SigtermStopsTheDaemonWhileQueriesRun) {
  TempDir dir;
  Daemon d(dir.Db(), {"--query-budget", "60", "--no-request-log"});
  {
    Api api(d.port());
    FeedCycle(api, 200);
  }
  std::vector<std::thread> queries;
  for (int i = 0; i < 2; ++i) {
    queries.emplace_back([&d] {
      Api api(d.port());
      (void)api.Get("/v1/robots/r1/tasks/cycle/risk-curve?steps=1001");
    });
  }
  // Both queries are in their handlers (the scrape counts itself) before the signal.
  {
    Api api(d.port());
    const auto give_up = Clock::now() + std::chrono::seconds(30);
    while (MetricValue(api.Get("/metrics").body, "a3p_http_requests_in_flight") < 3) {
      ASSERT_LT(Clock::now(), give_up) << "the queries never started";
    }
  }
  const auto t0 = Clock::now();
  EXPECT_EQ(d.Stop(), 0);
  EXPECT_LT(Seconds(t0), 5.0) << "SIGTERM waited for running queries";
  for (std::thread& t : queries) t.join();
}

}  // namespace
}  // namespace a3p::testing

namespace a3p::testing {
namespace {

// Listings come in pages that add up to the whole; the size limits refuse with 409 and store
// nothing.
TEST(BoundedWorkTest, ListingsArePagedAndSizesAreLimited) {
  TempDir dir;
  Daemon d(dir.Db(),
           {"--max-tasks-per-robot", "5", "--max-states-per-task", "3", "--no-request-log"});
  Api api(d.port());
  const std::string outcome = R"({"state":"S","approach":"a","duration":3})";
  for (int robot = 0; robot < 3; ++robot) {
    for (int task = 0; task < 5; ++task) {
      const Response r = api.Post(
          "/v1/robots/r" + std::to_string(robot) + "/tasks/t" + std::to_string(task) + "/outcomes",
          outcome);
      ASSERT_EQ(r.status, 200) << r.body;
    }
  }
  const Response sixth = api.Post("/v1/robots/r0/tasks/t5/outcomes", outcome);
  EXPECT_EQ(sixth.status, 409) << sixth.body;
  EXPECT_EQ(api.Post("/v1/import", "robot,task,state,approach,duration\nr0,t9,S,a,3\n", "text/csv")
                .status,
            409);
  const Response states = api.Post(
      "/v1/robots/r0/tasks/t0/outcomes",
      R"({"outcomes":[{"state":"S2","approach":"a","duration":3},{"state":"S3","approach":"a","duration":3},{"state":"S4","approach":"a","duration":3}]})");
  EXPECT_EQ(states.status, 409) << states.body;
  EXPECT_EQ(api.Get("/v1/robots/r0/tasks/t0/table").json["outcomes"], 1);
  // An import past 256 approaches in a state is refused whole, like a post.
  std::string wide = "robot,task,state,approach,duration\n";
  for (int a = 0; a < 257; ++a) wide += "r1,t0,S,a" + std::to_string(a) + ",3\n";
  const Response imported = api.Post("/v1/import", wide, "text/csv");
  EXPECT_EQ(imported.status, 409) << imported.body;
  EXPECT_NE(imported.body.find("approaches"), std::string::npos) << imported.body;
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/t0/table").json["outcomes"], 1);
  // Pages of 4 tasks: 15 tasks in 4 pages, in order, none twice.
  std::vector<std::string> seen;
  std::string cursor;
  for (int page = 0; page < 10; ++page) {
    const Response r = api.Get("/v1/summary?limit=4" + (cursor.empty() ? "" : "&cursor=" + cursor));
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.json["tasks"], 15);
    for (const auto& t : r.json["task_list"])
      seen.push_back(t["robot"].get<std::string>() + "/" + t["task"].get<std::string>());
    if (!r.json.contains("next_cursor")) break;
    cursor = r.json["next_cursor"];
  }
  EXPECT_EQ(seen.size(), 15u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(std::set<std::string>(seen.begin(), seen.end()).size(), 15u);
  const Response robots = api.Get("/v1/robots?limit=2");
  EXPECT_EQ(robots.json["robots"].size(), 2u);
  EXPECT_EQ(robots.json["next_cursor"], "r1");
  EXPECT_EQ(api.Get("/v1/robots?cursor=r1").json["robots"][0]["robot"], "r2");
  EXPECT_EQ(api.Get("/v1/robots/r0/tasks?limit=2&cursor=t1").json["tasks"][0]["task"], "t2");
  EXPECT_EQ(api.Get("/v1/summary?cursor=bad").status, 400);
  EXPECT_EQ(api.Get("/v1/summary?limit=0").status, 400);
}

// 10 robots' logs of a 5-state chain with 4 approaches each (20 pairs, two modes per pair),
// 2000 steps a robot, as NDJSON for /v1/import (the task of bench/dashboard_load.mjs).
std::string FleetLog() {
  std::string out;
  std::uint64_t seed = 7;
  const auto rand = [&seed] {
    seed = (seed * 1103515245 + 12345) % 2147483648;
    return static_cast<double>(seed) / 2147483648.0;
  };
  for (int r = 0; r < 10; ++r) {
    for (int e = 0; e < 400; ++e) {
      for (int s = 0; s < 5; ++s) {
        const int a = static_cast<int>(rand() * 4);
        const double mean = 10.0 * (s + 1) + 5.0 * a + (rand() < 0.1 ? 40.0 : 0.0);
        json row = {{"robot", "robot-" + std::to_string(r)},
                    {"task", "big"},
                    {"state", "S" + std::to_string(s)},
                    {"approach", "a" + std::to_string(a)},
                    {"duration", mean + rand() * 2}};
        if (s < 4) {
          row["next_state"] = "S" + std::to_string(s + 1);
        } else {
          row["end"] = true;
        }
        out += row.dump() + "\n";
      }
    }
  }
  return out;
}

TEST(BoundedWorkTest, AFleetImportLeavesOtherPostsAnsweredAndSearchesHistoryInTheBackground) {
  TempDir dir;
  Daemon d(dir.Db(), {"--no-request-log"});
  const std::string log = FleetLog();
  std::atomic<bool> importing{true};
  std::vector<double> waits;  // seconds per post made while the import ran
  std::thread poster([&] {
    Api api(d.port());
    for (int i = 0; i < 20000 && importing; ++i) {
      const auto t0 = Clock::now();
      const json o = {{"state", "S"}, {"approach", "a"}, {"duration", 1.0 + i % 7}};
      ASSERT_EQ(api.Post("/v1/robots/other/tasks/t/outcomes", o.dump()).status, 200);
      waits.push_back(Seconds(t0));
    }
  });
  Api api(d.port());
  const auto started = Clock::now();
  const Response imported = api.Post("/v1/import", log, "application/x-ndjson");
  const double import_seconds = Seconds(started);
  importing = false;
  poster.join();
  ASSERT_EQ(imported.status, 200) << imported.body.substr(0, 300);
  EXPECT_EQ(imported.json["accepted"], 20000);
  ASSERT_FALSE(waits.empty());
  // Generous (more under the sanitizers, scripts/check-sanitized.sh): a post waits at most for
  // one group commit, never for the history's searches (they took minutes on the writer).
  const double bound = std::getenv("A3P_SANITIZED") != nullptr ? 30.0 : 5.0;
  EXPECT_LT(*std::max_element(waits.begin(), waits.end()), bound) << waits.size() << " posts";
  // The history's policies come in the background, and then are there. The other robots' tasks
  // are deleted first: a deleted task leaves no searches behind (and the wait is one robot's).
  for (int r = 1; r < 10; ++r) {
    const Response gone = api.Delete("/v1/robots/robot-" + std::to_string(r) + "/tasks/big");
    ASSERT_LT(gone.status, 300) << gone.body;
  }
  // The searches run at a niceness of 10, behind everything else on the machine: polled every
  // 100 ms (a tight poll took the CPU they need), and given up on only after 5 minutes, as CI runs
  // a compiler or a sanitizer build beside this test on its two cores.
  const auto give_up = Clock::now() + std::chrono::seconds(300);
  while (MetricValue(api.Get("/metrics").body, "a3p_history_policies_pending") != 0) {
    ASSERT_LT(Clock::now(), give_up) << "the searches never finished";
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const Response h = api.Get("/v1/robots/robot-0/tasks/big/history");
  ASSERT_EQ(h.json["policies_pending"], 0);
  std::size_t with = 0;
  for (const json& p : h.json["points"]) with += p["policies"].empty() ? 0 : 1;
  EXPECT_GT(with, 0u);
  std::printf("import %.2f s, %zu posts meanwhile (slowest %.3f s), history settled %.1f s later\n",
              import_seconds, waits.size(), *std::max_element(waits.begin(), waits.end()),
              Seconds(started) - import_seconds);
}

}  // namespace
}  // namespace a3p::testing
