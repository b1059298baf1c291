// The daemon end to end over HTTP: the corridor learned from reported outcomes, and every
// endpoint's answers (all validated against the schemas when the binary ends).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "a3p/random.h"
#include "a3p/testing/statistics.h"
#include "tests/corridor_feed.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using nlohmann::json;

std::string PolicyString(const json& policy) {
  std::string s = policy["START"].get<std::string>();
  const std::string nav = s == "tuck" ? "NAV_PACKED" : "NAV_UNPACKED";
  return s + " -> " + policy[nav].get<std::string>() + " -> " + policy["TASK"].get<std::string>();
}

class ApiTest : public ::testing::Test {
 protected:
  TempDir dir;
};

TEST_F(ApiTest, CorridorFedOverHttpLearnsSeventeenEntriesAndBothPolicies) {
  Daemon d(dir.Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "pr2", "corridor", 20000, 7);
  const Response table = api.Get("/v1/robots/pr2/tasks/corridor/table");
  ASSERT_EQ(table.status, 200);
  EXPECT_EQ(table.json["entries"], 17) << table.body;
  EXPECT_EQ(table.json["outcomes"], 60000);

  const Response neutral = api.Get("/v1/robots/pr2/tasks/corridor/policy?risk=1");
  ASSERT_EQ(neutral.status, 200) << neutral.body;
  EXPECT_EQ(PolicyString(neutral.json["policy"]), "tuck -> auto -> auto");
  EXPECT_EQ(neutral.json["start"], "START");
  const Response averse = api.Get("/v1/robots/pr2/tasks/corridor/policy?risk=0");
  ASSERT_EQ(averse.status, 200);
  EXPECT_EQ(PolicyString(averse.json["policy"]), "keep -> auto -> auto");
  EXPECT_NEAR(averse.json["expected_time"].get<double>(), 152.0, 1.0);
  EXPECT_EQ(averse.json["outlier_probability"], 0.0);

  const Response curve = api.Get("/v1/robots/pr2/tasks/corridor/risk-curve?steps=11");
  ASSERT_EQ(curve.status, 200);
  ASSERT_EQ(curve.json["switch_points"].size(), 1u);
  EXPECT_NEAR(curve.json["switch_points"][0]["risk"].get<double>(), 0.215, 0.02);
  EXPECT_EQ(curve.json["points"].size(), 11u);

  const Response decision =
      api.Get("/v1/robots/pr2/tasks/corridor/decision?state=NAV_PACKED&risk=1&deadline=100");
  ASSERT_EQ(decision.status, 200) << decision.body;
  EXPECT_EQ(decision.json["approach"], "auto");
  EXPECT_EQ(decision.json["alternatives"].size(), 3u);
  ASSERT_EQ(decision.json["outliers"].size(), 1u);
  EXPECT_NEAR(decision.json["outliers"][0]["mean"].get<double>(), 240.0, 1.0);
  EXPECT_NEAR(decision.json["outliers"][0]["probability"].get<double>(), 0.05, 0.01);
  EXPECT_NEAR(decision.json["deadline_probability"].get<double>(), 0.95, 0.01);

  const Response explore =
      api.Get("/v1/robots/pr2/tasks/corridor/decision?state=START&risk=0&explore=true");
  ASSERT_EQ(explore.status, 200);
  EXPECT_TRUE(explore.json["explored"].is_boolean());
}

TEST_F(ApiTest, DuplicateReportIdsAreCountedOnce) {
  Daemon d(dir.Db());
  Api api(d.port());
  const std::string one = R"({"state":"S","approach":"a","duration":5,"report_id":"r-1"})";
  EXPECT_EQ(api.Post("/v1/robots/r/tasks/t/outcomes", one).json["accepted"], 1);
  const Response again = api.Post("/v1/robots/r/tasks/t/outcomes", one);
  EXPECT_EQ(again.json["accepted"], 0);
  EXPECT_EQ(again.json["duplicates"], 1);
  // Sent again at another time (`at` may differ): the same outcome.
  const Response later = api.Post(
      "/v1/robots/r/tasks/t/outcomes",
      R"({"state":"S","approach":"a","duration":5,"report_id":"r-1","at":"2026-12-01T10:00:00Z"})");
  EXPECT_EQ(later.json["duplicates"], 1);
  const Response batch = api.Post(
      "/v1/robots/r/tasks/t/outcomes",
      R"({"outcomes":[{"state":"S","approach":"a","duration":5,"report_id":"r-2"},{"state":"S","approach":"a","duration":5,"report_id":"r-2"}]})");
  EXPECT_EQ(batch.json["accepted"], 1);
  EXPECT_EQ(batch.json["duplicates"], 1);
  EXPECT_EQ(api.Get("/v1/robots/r/tasks/t/table").json["outcomes"], 2);
}

// A report id names one outcome: sent again with another, the request is refused whole (409,
// the pointer naming the step's report_id), in each body shape and within one batch.
TEST_F(ApiTest, AReportIdReusedForAnotherOutcomeIsRefusedWhole) {
  Daemon d(dir.Db());
  Api api(d.port());
  const std::string path = "/v1/robots/r/tasks/t/outcomes";
  ASSERT_EQ(api.Post(path, R"({"state":"S","approach":"a","duration":5,"report_id":"r-1"})")
                .json["accepted"],
            1);
  const auto expect_conflict = [&](const std::string& route, const std::string& body,
                                   const std::string& pointer) {
    SCOPED_TRACE(body);
    const Response r = api.Post(route, body);
    EXPECT_EQ(r.status, 409);
    EXPECT_EQ(r.json["code"], "already_exists");
    ASSERT_TRUE(r.json["errors"].is_array());
    EXPECT_EQ(r.json["errors"][0]["pointer"], pointer);
    EXPECT_NE(r.json["detail"].get<std::string>().find("another outcome"), std::string::npos);
  };
  for (const char* other : {R"("duration":6)", R"("duration":5,"end":false,"next_state":"T")",
                            R"("duration":5,"episode":"e9")"}) {
    expect_conflict(path,
                    std::string(R"({"state":"S","approach":"a","report_id":"r-1",)") + other + "}",
                    "/report_id");
  }
  expect_conflict(path,
                  R"({"outcomes":[{"state":"S","approach":"a","duration":7,"report_id":"r-3"},)"
                  R"({"state":"S","approach":"b","duration":5,"report_id":"r-1"}]})",
                  "/outcomes/1/report_id");
  expect_conflict(path,
                  R"({"outcomes":[{"state":"S","approach":"a","duration":7,"report_id":"r-4"},)"
                  R"({"state":"S","approach":"a","duration":8,"report_id":"r-4"}]})",
                  "/outcomes/1/report_id");
  expect_conflict("/v1/robots/r/tasks/t/episodes",
                  R"({"episode":"e1","steps":[{"state":"S","approach":"a","duration":2},)"
                  R"({"state":"S","approach":"a","duration":3,"report_id":"r-1"}]})",
                  "/steps/1/report_id");
  // Nothing of the refused requests was stored; r-3 is still free.
  EXPECT_EQ(api.Get("/v1/robots/r/tasks/t/table").json["outcomes"], 1);
  EXPECT_EQ(api.Post(path, R"({"state":"S","approach":"a","duration":7,"report_id":"r-3"})")
                .json["accepted"],
            1);
}

TEST_F(ApiTest, EpisodesApplyStateDelayedRewards) {
  Daemon d(dir.Db());
  Api api(d.port());
  const Response r = api.Post("/v1/robots/r/tasks/t/episodes", R"({"episode":"e1","steps":[
      {"state":"NAV","approach":"auto","duration":60},
      {"state":"OPEN_DOOR","duration":5},
      {"state":"TASK","approach":"auto","duration":30},
      {"state":"REPORT","duration":1}]})");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json["accepted"], 4);
  const json t = api.Get("/v1/robots/r/tasks/t/table").json;
  EXPECT_EQ(t["outcomes"], 2);
  ASSERT_EQ(t["states"].size(), 2u);
  EXPECT_EQ(t["states"][0]["state"], "NAV");
  EXPECT_EQ(t["states"][0]["approaches"][0]["modes"][0]["mean"], 65.0);
  EXPECT_EQ(t["states"][0]["approaches"][0]["next_states"]["TASK"], 1.0);
  EXPECT_EQ(t["states"][1]["approaches"][0]["modes"][0]["mean"], 31.0);
  EXPECT_EQ(t["states"][1]["approaches"][0]["next_states"]["$end"], 1.0);
}

TEST_F(ApiTest, EpisodeSpreadOverRequestsKeepsItsPendingRewardAcrossARestart) {
  const std::string db = dir.Db();
  {
    Daemon d(db, {"--snapshot-every", "1"});
    Api api(d.port());
    ASSERT_EQ(api.Post("/v1/robots/r/tasks/t/outcomes",
                       R"({"state":"NAV","approach":"auto","duration":60,"episode":"e7"})")
                  .status,
              200);
    ASSERT_EQ(
        api.Post("/v1/robots/r/tasks/t/outcomes", R"({"state":"DOOR","duration":4,"episode":"e7"})")
            .status,
        200);
    d.Kill9();
  }
  Daemon d(db);
  Api api(d.port());
  ASSERT_EQ(
      api.Post("/v1/robots/r/tasks/t/outcomes",
               R"({"state":"TASK","approach":"auto","duration":30,"episode":"e7","end":true})")
          .status,
      200);
  const json t = api.Get("/v1/robots/r/tasks/t/table").json;
  EXPECT_EQ(t["states"][0]["state"], "NAV");
  EXPECT_EQ(t["states"][0]["approaches"][0]["modes"][0]["mean"], 64.0);
}

TEST_F(ApiTest, TaskDefinitionIsStoredAndChangesTheProfile) {
  Daemon d(dir.Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "r", "corridor", 300, 3);
  const Response put = api.Put("/v1/robots/r/tasks/corridor", R"({"profile":"paper","start":"START",
      "states":[{"state":"START","approaches":["tuck","keep"]},{"state":"NAV_PACKED","approaches":["auto","shared","tele","new"]},
                {"state":"NAV_UNPACKED","approaches":["auto","shared","tele"]},{"state":"TASK","approaches":["auto","tele"],"terminal":true}]})");
  ASSERT_EQ(put.status, 200) << put.body;
  EXPECT_EQ(put.json["profile"], "paper");
  EXPECT_EQ(put.json["definition"]["start"], "START");
  EXPECT_EQ(api.Get("/v1/robots/r/tasks/corridor/table").json["profile"], "paper");
  EXPECT_EQ(api.Get("/v1/robots/r/tasks/corridor").json["definition"]["states"].size(), 4u);
  // The untried approach of the definition is explored with urgency 1. Its answer has no
  // figures (nobody has an outcome of it); an explored tried approach answers its own.
  bool untried = false;
  for (int i = 0; i < 50 && !untried; ++i) {
    const Response r =
        api.Get("/v1/robots/r/tasks/corridor/decision?state=NAV_PACKED&risk=1&explore=true");
    ASSERT_EQ(r.status, 200);
    untried = r.json.value("untried", false) && r.json["approach"] == "new";
    if (untried) {
      for (const char* figure : {"expected_time", "cvar", "var", "method", "policy", "mixture"}) {
        EXPECT_FALSE(r.json.contains(figure)) << figure << " of an approach nobody tried";
      }
      EXPECT_TRUE(r.json["outliers"].empty());
      EXPECT_EQ(r.json["alternatives"].size(), 3u);
    } else {
      for (const json& alt : r.json["alternatives"]) {
        if (alt["approach"] == r.json["approach"]) {
          EXPECT_EQ(alt["expected_time"], r.json["expected_time"]) << r.body;
        }
      }
    }
  }
  EXPECT_TRUE(untried);
  // Booleans as every client spells them; anything else is refused naming the parameter.
  for (const char* spelling : {"true", "True", "TRUE", "1", "false", "False", "0"}) {
    EXPECT_EQ(api.Get(std::string("/v1/robots/r/tasks/corridor/decision?state=START&risk=1"
                                  "&explore=") +
                      spelling)
                  .status,
              200)
        << spelling;
  }
  const Response yes =
      api.Get("/v1/robots/r/tasks/corridor/decision?state=START&risk=1&explore=yes");
  EXPECT_EQ(yes.status, 400);
  EXPECT_EQ(yes.json["errors"][0]["pointer"], "/query/explore") << yes.body;
  EXPECT_EQ(api.Delete("/v1/robots/r/tasks/corridor").status, 204);
  EXPECT_EQ(api.Get("/v1/robots/r/tasks/corridor/table").status, 404);
}

TEST_F(ApiTest, ListingsSummaryHistoryHealthAndMetrics) {
  Daemon d(dir.Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "r1", "corridor", 2000, 5);
  FeedUniformEpisodes(api, "r2", "corridor", 100, 6);
  EXPECT_EQ(api.Get("/healthz").status, 200);
  EXPECT_EQ(api.Get("/readyz").status, 200);
  const json robots = api.Get("/v1/robots").json;
  ASSERT_EQ(robots["robots"].size(), 2u);
  EXPECT_EQ(robots["robots"][0]["robot"], "r1");
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks").json["tasks"][0]["task"], "corridor");
  EXPECT_EQ(api.Get("/v1/robots/nobody/tasks").status, 404);
  const json summary = api.Get("/v1/summary").json;
  EXPECT_EQ(summary["robots"], 2);
  EXPECT_EQ(summary["outcomes"], 6300);
  const json history = api.Get("/v1/robots/r1/tasks/corridor/history").json;
  EXPECT_FALSE(history["points"].empty());
  EXPECT_FALSE(history["events"].empty());
  EXPECT_EQ(history["events"][0]["kind"], "mode_created");
  const Response metrics = api.Get("/metrics");
  EXPECT_EQ(metrics.status, 200);
  EXPECT_NE(metrics.body.find("a3p_steps_logged_total 6300"), std::string::npos) << metrics.body;
  EXPECT_NE(metrics.body.find("a3p_commit_duration_seconds_bucket"), std::string::npos);
  EXPECT_NE(metrics.body.find("a3p_http_request_duration_seconds_bucket{route=\"/v1/robots/{robot}/"
                              "tasks/{task}/outcomes\""),
            std::string::npos);
}

TEST_F(ApiTest, ConfigFileFlagsAndEnvironmentAreHonouredAndCheckedAtStart) {
  const std::string cfg = (dir.path() / "a3pd.json").string();
  std::ofstream(cfg) << R"({"threads": 4, "log_requests": false, "snapshot_every": 10})";
  Daemon d(dir.Db(), {"--config", cfg});
  Api api(d.port());
  EXPECT_EQ(api.Get("/readyz").status, 200);
  const std::string bad = (dir.path() / "bad.json").string();
  std::ofstream(bad) << R"({"thread": 4})";
  const std::string bin = A3P_DAEMON_PATH;
  auto exit_code = [](const std::string& cmd) {
    const int rc = std::system((cmd + " > /dev/null 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  EXPECT_EQ(exit_code(bin + " --config " + bad), 2);  // an unknown setting is refused
  EXPECT_EQ(exit_code(bin + " --listen nowhere"), 2);
  EXPECT_EQ(exit_code(bin + " --durability sometimes"), 2);
  EXPECT_EQ(exit_code(bin + " --help"), 0);
  EXPECT_EQ(exit_code("A3P_LISTEN=bad " + bin), 2);  // the environment is read, and checked
}

// SQLite's page cache is resident from the start (docs/ops.md, "Memory on SQLite"): --cache-mb
// is what a small machine lowers, and it is checked like every setting.
TEST_F(ApiTest, CacheMbSetsWhatSqlitesPageCacheHoldsResident) {
  const char* engine = std::getenv("A3P_TEST_ENGINE");
  if (engine != nullptr && std::string(engine) == "postgres") {
    GTEST_SKIP() << "PostgreSQL keeps its own cache";
  }
  Daemon usual(dir.Db("usual"), {"--no-request-log"});
  const std::string cfg = (dir.path() / "small.json").string();
  std::ofstream(cfg) << R"({"cache_mb": 8})";
  Daemon small(dir.Db("small"), {"--no-request-log", "--config", cfg});
  EXPECT_EQ(Api(small.port()).Get("/readyz").status, 200);
  EXPECT_EQ(Api(usual.port()).Get("/readyz").status, 200);
  // 64 + 16 MB against 8 + 16: the difference, less what either may have left untouched.
  const long usual_kb = ResidentKb(usual.pid()), small_kb = ResidentKb(small.pid());
  EXPECT_GT(usual_kb - small_kb, 40L << 10) << usual_kb << " vs " << small_kb << " KiB";
  const std::string bin = A3P_DAEMON_PATH;
  auto exit_code = [](const std::string& cmd) {
    const int rc = std::system((cmd + " > /dev/null 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  EXPECT_EQ(exit_code(bin + " --cache-mb 0"), 2);
  EXPECT_EQ(exit_code("A3P_CACHE_MB=100000 " + bin), 2);
  const std::string bad = (dir.path() / "bad.json").string();
  std::ofstream(bad) << R"({"cache_mb": 1.5})";
  EXPECT_EQ(exit_code(bin + " --config " + bad), 2);
}

TEST_F(ApiTest, SigtermStopsCleanly) {
  Daemon d(dir.Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "r", "t", 100, 1);
  EXPECT_EQ(d.Stop(), 0);
}

// Learning stops paying for an approach once the answer is clear: at r = 0.1 an approach that
// fails 10 % of the time is clearly worse than a steady one (their CVaR intervals far apart), so
// the exploration rule gives it urgency 0 and draws it by epsilon only, whatever its sample count.
TEST(ExploreApiTest, AnApproachClearlyWorseAtTheRiskAskedIsExploredByEpsilonOnly) {
  TempDir dir;
  Daemon d(dir.Db(), {"--no-request-log"});
  Api api(d.port());
  Rng rng(5);
  json batch = json::array();
  for (int i = 0; i < 400; ++i) {
    batch.push_back({{"state", "S"}, {"approach", "steady"}, {"duration", rng.Normal(30, 1)}});
    const double risky = rng.Uniform() < 0.1 ? rng.Normal(200, 5) : rng.Normal(25, 1);
    batch.push_back({{"state", "S"}, {"approach", "risky"}, {"duration", risky}});
  }
  ASSERT_EQ(api.Post("/v1/robots/r/tasks/t/outcomes", json{{"outcomes", batch}}.dump()).status,
            200);
  const std::string q = "/v1/robots/r/tasks/t/explore?state=S&greedy=risk&risk=0.1";
  const Response first = api.Get(q + "&u1=0.5&u2=0.5");
  ASSERT_EQ(first.status, 200) << first.body;
  EXPECT_EQ(first.json["settled"], (json{"risky"}));
  EXPECT_EQ(first.json["urgency"]["risky"], 0.0);
  const double u_steady = first.json["urgency"]["steady"].get<double>();
  EXPECT_NEAR(u_steady, 0.6, 0.01);  // 400 of the 1000 samples a mode wants
  // The rule's own probability of drawing `risky` now: epsilon's share of an exploration.
  const double eps = 0.1, p_explore = eps + (1 - eps) * u_steady;
  const double p_risky = p_explore * (eps / 2) / (eps + (1 - eps) * u_steady);
  const int n = 2000;
  int risky = 0;
  for (int i = 0; i < n; ++i) {
    const double u1 = rng.Uniform();
    const Response r =
        api.Get(q + "&u1=" + std::to_string(u1) + "&u2=" + std::to_string(rng.Uniform()));
    ASSERT_EQ(r.status, 200) << r.body;
    risky += r.json["approach"] == "risky";
    if (r.json["explored"].get<bool>()) {
      EXPECT_TRUE(r.json.contains("why")) << r.body;
    }
  }
  // Failure budget 1e-6 (z = 4.9): a right rule fails this by chance that rarely; without the
  // settling, risky would come in ~32 % of the draws.
  const double se = std::sqrt(p_risky * (1 - p_risky) / n);
  EXPECT_NEAR(risky / double(n), p_risky, testing::ZBound(1e-6, 1) * se);
  // The paper's profile keeps the paper's rule: nothing is settled.
  ASSERT_EQ(api.Put("/v1/robots/r/tasks/t", R"({"profile":"paper"})").status, 200);
  EXPECT_EQ(api.Get(q + "&u1=0.5&u2=0.5").json["settled"], json::array());
}

}  // namespace
}  // namespace a3p::testing
