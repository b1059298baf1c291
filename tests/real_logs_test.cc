// docs/learning.md's "On real logs" over HTTP: the robust profile's answers on realistic logs,
// their intervals, the definition's `resolution` and `drift`, drift events in the ingest answer,
// the history, the table and /metrics, and that they survive a restart. Every answer is
// schema-checked.
#include <gtest/gtest.h>

#include <cmath>
#include "a3p/random.h"

#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using nlohmann::json;

class RealLogsApiTest : public ::testing::Test {
 protected:
  TempDir dir;
};

// Posts durations of one pair in batches of up to 500.
void PostDurations(Api& api, const std::string& task, const std::string& approach,
                   const std::vector<double>& xs, json* events = nullptr) {
  for (std::size_t i = 0; i < xs.size(); i += 500) {
    json batch = json::array();
    for (std::size_t k = i; k < std::min(xs.size(), i + 500); ++k) {
      batch.push_back({{"state", "S"}, {"approach", approach}, {"duration", xs[k]}});
    }
    const Response r =
        api.Post("/v1/robots/r/tasks/" + task + "/outcomes", json{{"outcomes", batch}}.dump());
    ASSERT_EQ(r.status, 200) << r.body;
    if (events != nullptr) {
      for (const json& e : r.json["events"]) events->push_back(e);
    }
  }
}

std::vector<double> Gaussian(Rng& rng, int n, double m, double s) {
  std::vector<double> xs;
  while (static_cast<int>(xs.size()) < n) {
    const double x = rng.Normal(m, s);
    if (x > 0) xs.push_back(x);
  }
  return xs;
}

TEST_F(RealLogsApiTest, AFailureSeenOnceCountsAndSaysHowSureItIs) {
  Daemon d(dir.Db());
  Api api(d.port());
  Rng rng(5);
  std::vector<double> xs = Gaussian(rng, 29, 30, 2);
  xs.push_back(90);
  PostDurations(api, "t", "a", xs);
  const Response r = api.Get("/v1/robots/r/tasks/t/decision?state=S&risk=0.05");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_NEAR(r.json["outlier_probability"].get<double>(), 1.0 / 30, 1e-9);
  const json& iv = r.json["intervals"];
  EXPECT_EQ(iv["level"], 0.95);
  EXPECT_LT(iv["outlier_probability"][0].get<double>(), 0.01);
  EXPECT_GT(iv["outlier_probability"][1].get<double>(), 0.12);
  EXPECT_LE(iv["cvar"][0].get<double>(), r.json["cvar"].get<double>());
  EXPECT_GE(iv["cvar"][1].get<double>(), r.json["cvar"].get<double>());
  EXPECT_GT(r.json["cvar"].get<double>(), 60);  // the worst 5 % holds the failure
  const json table = api.Get("/v1/robots/r/tasks/t/table").json;
  const json& modes = table["states"][0]["approaches"][0]["modes"];
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_TRUE(modes[1]["outlier"].get<bool>());
  EXPECT_TRUE(modes[1]["tentative"].get<bool>());
  EXPECT_NEAR(modes[1]["probability"].get<double>(), 1.0 / 30, 1e-12);
  const Response policy = api.Get("/v1/robots/r/tasks/t/policy?risk=0.2");
  EXPECT_TRUE(policy.json.contains("intervals")) << policy.body;
  const Response curve = api.Get("/v1/robots/r/tasks/t/risk-curve?steps=3");
  EXPECT_TRUE(curve.json["points"][0].contains("intervals")) << curve.body;
}

TEST_F(RealLogsApiTest, TheDefinitionSetsResolutionAndDriftAndRefusesBadValues) {
  Daemon d(dir.Db());
  Api api(d.port());
  const Response bad = api.Put("/v1/robots/r/tasks/t", R"({"drift":"sometimes"})");
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("/drift"), std::string::npos) << bad.body;
  const Response bad_r = api.Put("/v1/robots/r/tasks/t", R"({"resolution":-1})");
  EXPECT_EQ(bad_r.status, 400);
  EXPECT_NE(bad_r.body.find("/resolution"), std::string::npos) << bad_r.body;
  ASSERT_EQ(api.Put("/v1/robots/r/tasks/t", R"({"resolution":1,"drift":"detect"})").status, 200);
  PostDurations(api, "t", "a", {30, 30, 31, 30, 29, 30});
  const json task = api.Get("/v1/robots/r/tasks/t").json;
  EXPECT_EQ(task["definition"]["resolution"], 1.0) << task.dump();
  EXPECT_EQ(task["definition"]["drift"], "detect");
  const json table = api.Get("/v1/robots/r/tasks/t/table").json;
  const json& pair = table["states"][0]["approaches"][0];
  EXPECT_EQ(pair["resolution"], 1.0);
  for (const json& m : pair["modes"]) EXPECT_GT(m["sd"].get<double>(), 0.0);
}

TEST_F(RealLogsApiTest, DriftIsReportedFollowedCountedAndKeptOverARestart) {
  const std::string db = dir.Db();
  Rng rng(9);
  {
    Daemon d(db);
    Api api(d.port());
    PostDurations(api, "t", "a", Gaussian(rng, 2000, 30, 2));
    PostDurations(api, "t", "b", Gaussian(rng, 2000, 35, 1));
    json events = json::array();
    const std::vector<double> after = Gaussian(rng, 200, 40, 2);
    int moved_at = -1;
    for (std::size_t i = 0; i < after.size(); i += 10) {
      PostDurations(api, "t", "a",
                    {after.begin() + static_cast<std::ptrdiff_t>(i),
                     after.begin() + static_cast<std::ptrdiff_t>(i + 10)},
                    &events);
      const Response r = api.Get("/v1/robots/r/tasks/t/decision?state=S&risk=1");
      if (r.json["approach"] == "b" && moved_at < 0) moved_at = static_cast<int>(i + 10);
      if (r.json["approach"] != "b") moved_at = -1;
    }
    EXPECT_GT(moved_at, 0);
    EXPECT_LE(moved_at, 200);
    bool found = false;
    for (const json& e : events) {
      if (e["kind"] != "drift") continue;
      found = true;
      EXPECT_EQ(e["approach"], "a");
      EXPECT_EQ(e["drift"]["direction"], "slower");
      EXPECT_NEAR(e["drift"]["before"]["mean"].get<double>(), 30, 0.5);
    }
    EXPECT_TRUE(found) << events.dump();
    const Response metrics = api.Get("/metrics");
    EXPECT_NE(metrics.body.find("a3p_drift_events_total 1"), std::string::npos) << metrics.body;
  }
  Daemon d(db);
  Api api(d.port());
  const json table = api.Get("/v1/robots/r/tasks/t/table").json;
  const json& a = table["states"][0]["approaches"][0];
  ASSERT_EQ(a["approach"], "a");
  ASSERT_TRUE(a.contains("last_change")) << a.dump();
  EXPECT_EQ(a["last_change"]["direction"], "slower");
  const json history = api.Get("/v1/robots/r/tasks/t/history").json;
  bool kept = false;
  for (const json& e : history["events"]) kept |= e["kind"] == "drift" && e.contains("drift");
  EXPECT_TRUE(kept) << history.dump();
  EXPECT_EQ(api.Get("/v1/robots/r/tasks/t/decision?state=S&risk=1").json["approach"], "b");
}

}  // namespace
}  // namespace a3p::testing
