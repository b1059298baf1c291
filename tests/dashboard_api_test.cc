// What dashboards read, end to end: the history (sampled, bounded, paged, kept across restarts
// and rebuilds), the fleet view, the live change stream, CORS, validators and compression, and
// the page's own files.
#include <gtest/gtest.h>
#include <zlib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "tests/corridor_feed.h"
#include "tests/daemon.h"
#include "tests/event_stream.h"

namespace a3p::testing {
namespace {

using nlohmann::json;
constexpr const char* kHistory = "/v1/robots/r1/tasks/corridor/history";

class DashboardApiTest : public ::testing::Test {
 protected:
  TempDir dir;
  std::string Db() { return dir.Db(); }
};

// Sampled every `stride` outcomes, at most 128 points, evenly spaced; the last point is the
// table as it was then (modes, Q) and its policies are the API's at that moment.
// The history once its points' policies are searched (off the write path, in the background:
// the daemon's a3p_history_policies_pending counts down to 0).
Response SettledHistory(Api& api, const std::string& path) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (MetricValue(api.Get("/metrics").body, "a3p_history_policies_pending") != 0 &&
         std::chrono::steady_clock::now() < give_up) {
  }
  return api.Get(path);
}

TEST_F(DashboardApiTest, HistoryIsBoundedEvenlySampledAndTrue) {
  Daemon d(Db());
  Api api(d.port());
  const int sent = FeedUniformEpisodes(api, "r1", "corridor", 1000, 3, 300);  // ~3000 outcomes
  const Response h = SettledHistory(api, kHistory);
  ASSERT_EQ(h.status, 200) << h.body;
  const json& points = h.json["points"];
  const std::int64_t stride = h.json["stride"];
  EXPECT_GE(points.size(), 64u);
  EXPECT_LE(points.size(), 128u);
  EXPECT_EQ(stride & (stride - 1), 0) << "a power of two";
  for (std::size_t i = 1; i < points.size(); ++i) {
    const std::int64_t gap =
        points[i]["outcomes"].get<std::int64_t>() - points[i - 1]["outcomes"].get<std::int64_t>();
    EXPECT_GE(gap, 1);
    EXPECT_LE(gap, stride + 2) << "evenly spaced (an episode's last post may add two at once)";
  }
  // The last point against the table now: feed exactly up to the next point, then compare.
  const json table = api.Get("/v1/robots/r1/tasks/corridor/table").json;
  EXPECT_EQ(table["outcomes"], sent);
  const json& last = points.back();
  EXPECT_LE(last["outcomes"].get<std::int64_t>(), sent);
  EXPECT_GT(last["outcomes"].get<std::int64_t>(), sent - stride - 2);
  // Policies at r = 0, 0.5, 1 where the entries changed and at every 8th point of the grid.
  std::size_t with = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const json& p = points[i];
    if (p["policies"].empty()) continue;
    ++with;
    ASSERT_EQ(p["policies"].size(), 3u);
    EXPECT_EQ(p["policies"][0]["risk"], 0.0);
    EXPECT_EQ(p["policies"][2]["risk"], 1.0);
  }
  EXPECT_GE(with, points.size() / 8) << with << " of " << points.size();
  // Each pair's newest durations: at most 256.
  for (const json& r : h.json["recent"]) EXPECT_LE(r["durations"].size(), 256u);
  EXPECT_EQ(h.json["recent"].size(), 10u);
}

TEST_F(DashboardApiTest, HistoryPointsAreTheTableAndPolicyOfTheirMoment) {
  Daemon d(Db());
  Api api(d.port());
  const std::string out = "/v1/robots/r1/tasks/corridor/outcomes";
  // 64 outcomes, one per request: with stride 1 the last point is the state after the last one.
  for (int i = 0; i < 64; ++i) {
    const json o = {{"state", "A"},
                    {"approach", i % 2 ? "x" : "y"},
                    {"duration", i % 2 ? 10.0 + i * 0.01 : 20.0 + i * 0.01}};
    ASSERT_EQ(api.Post(out, o.dump()).status, 200);
  }
  const json h = SettledHistory(api, kHistory).json;
  const json table = api.Get("/v1/robots/r1/tasks/corridor/table").json;
  const json& last = h["points"].back();
  ASSERT_EQ(last["outcomes"], 64);
  EXPECT_EQ(last["entries"], table["entries"]);
  for (const json& pair : last["pairs"]) {
    for (const json& s : table["states"]) {
      for (const json& a : s["approaches"]) {
        if (s["state"] != pair["state"] || a["approach"] != pair["approach"]) continue;
        EXPECT_EQ(pair["n"], a["n"]);
        EXPECT_NEAR(pair["q"].get<double>(), a["q"].get<double>(), 1e-5 * a["q"].get<double>());
        ASSERT_EQ(pair["modes"].size(), a["modes"].size());  // no tentative mode here
        EXPECT_NEAR(pair["modes"][0]["mean"].get<double>(), a["modes"][0]["mean"].get<double>(),
                    1e-5);
      }
    }
  }
  for (const json& p : last["policies"]) {
    const json api_p = api.Get("/v1/robots/r1/tasks/corridor/policy?risk=" +
                               std::to_string(p["risk"].get<double>()))
                           .json;
    EXPECT_EQ(p["policy"], api_p["policy"]);
    EXPECT_NEAR(p["expected_time"].get<double>(), api_p["expected_time"].get<double>(), 1e-4);
  }
  // The newest durations per pair, oldest first: the last posted of x is 10.63.
  for (const json& r : h["recent"]) {
    if (r["approach"] == "x") {
      EXPECT_NEAR(r["durations"].back().get<double>(), 10.63, 1e-5);
    }
  }
}

TEST_F(DashboardApiTest, HistoryPagesWithLimitCursorAndSince) {
  Daemon d(Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "r1", "corridor", 100, 5, 50);
  const json all = SettledHistory(api, kHistory).json;
  std::vector<json> paged;
  std::string cursor;
  for (int pages = 0; pages < 100; ++pages) {
    const Response r =
        api.Get(std::string(kHistory) + "?limit=7" + (cursor.empty() ? "" : "&cursor=" + cursor));
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_LE(r.json["points"].size(), 7u);
    for (const json& p : r.json["points"]) paged.push_back(p);
    if (!r.json.contains("next_cursor")) break;
    cursor = r.json["next_cursor"];
  }
  EXPECT_EQ(json(paged), all["points"]);
  const Response later = api.Get(std::string(kHistory) + "?since=2999-01-01T00:00:00Z");
  EXPECT_EQ(later.json["points"].size(), 0u);
  EXPECT_EQ(later.json["events"].size(), 0u);
  const Response bad = api.Get(std::string(kHistory) + "?since=yesterday&cursor=x&limit=0");
  ASSERT_EQ(bad.status, 400);
  EXPECT_EQ(bad.json["errors"].size(), 3u) << bad.body;
}

// The history is a function of the log: a clean restart (snapshot), kill -9 (snapshot plus the
// log's tail) and --rebuild (the whole log) give the same points.
TEST_F(DashboardApiTest, HistorySurvivesRestartsAndRebuilds) {
  std::string before;
  {
    Daemon d(Db(), {"--snapshot-every", "500"});
    Api api(d.port());
    FeedUniformEpisodes(api, "r1", "corridor", 400, 9, 120);
    before = SettledHistory(api, kHistory).body;
    d.Kill9();
    d.Start();
    Api after(d.port());
    EXPECT_EQ(SettledHistory(after, kHistory).body, before);
    EXPECT_EQ(d.Stop(), 0);
  }
  Daemon rebuilt(Db(), {"--rebuild"});
  Api from_log(rebuilt.port());
  const json a = json::parse(before), b = SettledHistory(from_log, kHistory).json;
  EXPECT_EQ(a["recent"], b["recent"]);
  ASSERT_EQ(a["points"].size(), b["points"].size());
  // Policies too: a search has no time budget (the size bounds decide), so the same points
  // have the same policies.
  std::size_t both = 0;
  for (std::size_t i = 0; i < a["points"].size(); ++i) {
    EXPECT_EQ(a["points"][i], b["points"][i]) << "point " << i;
    both += a["points"][i]["policies"].empty() ? 0 : 1;
  }
  EXPECT_GT(both, 0u);
}

TEST_F(DashboardApiTest, FleetViewHasEveryRobotsPolicyInOneRequest) {
  Daemon d(Db());
  Api api(d.port());
  for (const char* r : {"a", "b", "c"}) FeedUniformEpisodes(api, r, "corridor", 300, 11, 300);
  const Response f = api.Get("/v1/tasks/corridor/fleet?risk=0");
  ASSERT_EQ(f.status, 200) << f.body;
  ASSERT_EQ(f.json["robots"].size(), 3u);
  EXPECT_EQ(f.json["complete"], true);
  for (const json& row : f.json["robots"]) {
    const std::string robot = row["robot"];
    const json p = api.Get("/v1/robots/" + robot + "/tasks/corridor/policy?risk=0").json;
    EXPECT_EQ(row["policy"], p["policy"]) << robot;
    EXPECT_EQ(row["approach"], p["policy"]["START"]) << robot;
    EXPECT_EQ(row["figures"]["expected_time"], p["expected_time"]) << robot;
    EXPECT_EQ(row["entries"],
              api.Get("/v1/robots/" + robot + "/tasks/corridor/table").json["entries"]);
  }
  const Response page = api.Get("/v1/tasks/corridor/fleet?limit=2");
  ASSERT_EQ(page.json["robots"].size(), 2u);
  ASSERT_EQ(page.json["next_cursor"], "b");
  EXPECT_EQ(api.Get("/v1/tasks/corridor/fleet?cursor=b").json["robots"][0]["robot"], "c");
  EXPECT_EQ(api.Get("/v1/tasks/nothing/fleet").status, 404);
  EXPECT_EQ(api.Get("/v1/tasks/corridor/fleet?risk=2").status, 400);
}

// A stream, opened again while the daemon answers 503 (it frees a closed stream's slot within
// a fraction of a second), for at most 3 s: what a client honouring Retry-After does.
std::unique_ptr<Stream> Open(int port, httplib::Headers headers = {},
                             const std::string& query = "") {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  for (;;) {
    auto s = std::make_unique<Stream>(port, headers, query);
    if (s->Status() != 503 || std::chrono::steady_clock::now() > end) return s;
  }
}

// Whether the stream has an `event` frame whose data contains `what`.
bool HasFrame(const std::string& text, const std::string& event, const std::string& what) {
  const std::string head = "event: " + event + "\ndata: ";
  for (std::size_t at = text.find(head); at != std::string::npos; at = text.find(head, at + 1)) {
    if (text.substr(at, text.find('\n', at + head.size()) - at).find(what) != std::string::npos)
      return true;
  }
  return false;
}

std::string LastId(const std::string& text) {
  const std::size_t at = text.rfind("id: ");
  return at == std::string::npos ? "" : text.substr(at + 4, text.find('\n', at) - at - 4);
}

TEST_F(DashboardApiTest, EventsStreamTellsOfOutcomesAndResumes) {
  Daemon d(Db(), {"--max-event-streams", "2"});
  Api api(d.port());
  const std::string out = "/v1/robots/r1/tasks/t/outcomes";
  std::string id;
  {
    Stream s(d.port());
    ASSERT_EQ(s.Status(), 200);
    ASSERT_TRUE(s.WaitFor("retry: 2000"));
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(api.Post(out, R"({"state":"A","approach":"x","duration":1.5})").status, 200);
    ASSERT_TRUE(s.WaitFor("\"outcomes\":1")) << s.text();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
    EXPECT_NE(s.text().find("event: outcomes\ndata: {\"robot\":\"r1\",\"task\":\"t\""),
              std::string::npos)
        << s.text();
    id = LastId(s.text());
    // The cap: two streams at most.
    Stream second(d.port());
    EXPECT_EQ(second.Status(), 200);
    Stream third(d.port());
    EXPECT_EQ(third.Status(), 503);
  }
  // Two more while nobody listens; a reconnect with the last id gets them, nothing twice.
  ASSERT_EQ(api.Post(out, R"({"state":"A","approach":"x","duration":1.6})").status, 200);
  ASSERT_EQ(api.Post(out, R"({"state":"A","approach":"x","duration":1.7})").status, 200);
  {
    auto resumed = Open(d.port(), {{"Last-Event-ID", id}});
    ASSERT_TRUE(resumed->WaitFor("\"outcomes\":3")) << resumed->text();
    EXPECT_TRUE(HasFrame(resumed->text(), "outcomes", "\"outcomes\":2,"));
    EXPECT_FALSE(HasFrame(resumed->text(), "outcomes", "\"outcomes\":1,"));
    EXPECT_EQ(resumed->text().find("event: reset"), std::string::npos);
  }
  {
    auto stale = Open(d.port(), {{"Last-Event-ID", "1.5"}});  // another run's id
    EXPECT_TRUE(stale->WaitFor("event: reset"));
  }
  {
    auto filtered_stream = Open(d.port(), {}, "?robot=r2");
    Stream& filtered = *filtered_stream;
    ASSERT_EQ(filtered.Status(), 200);
    ASSERT_EQ(
        api.Post("/v1/robots/r1/tasks/t/outcomes", R"({"state":"A","approach":"x","duration":1.8})")
            .status,
        200);
    ASSERT_EQ(
        api.Post("/v1/robots/r2/tasks/t/outcomes", R"({"state":"A","approach":"x","duration":1.8})")
            .status,
        200);
    ASSERT_TRUE(filtered.WaitFor("\"robot\":\"r2\""));
    EXPECT_EQ(filtered.text().find("\"robot\":\"r1\""), std::string::npos);
  }
  // A daemon told to stop ends its open streams and exits at once.
  auto open = Open(d.port());
  ASSERT_EQ(open->Status(), 200);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(d.Stop(), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(4));
}

std::string Header(const httplib::Result& r, const char* name) {
  return r && r->has_header(name) ? r->get_header_value(name) : "";
}

// The history's policies are searched after the outcomes are answered; the stream says when
// they are in (a view showing the history redraws then, and the answer cache warms again).
TEST_F(DashboardApiTest, EventsStreamTellsWhenTheHistorysPoliciesAreIn) {
  Daemon d(Db());
  Api api(d.port());
  Stream s(d.port(), {}, "?robot=r1");
  ASSERT_EQ(s.Status(), 200);
  ASSERT_TRUE(s.WaitFor("retry: 2000"));
  const std::string out = "/v1/robots/r1/tasks/corridor/outcomes";
  for (int i = 0; i < 64; ++i) {
    const json o = {{"state", "A"}, {"approach", i % 2 ? "x" : "y"}, {"duration", 10.0 + i}};
    ASSERT_EQ(api.Post(out, o.dump()).status, 200);
  }
  const json h = SettledHistory(api, kHistory).json;
  ASSERT_EQ(h["policies_pending"], 0) << h.dump();
  // A search after all 64 says so, with the task's counters (at most 10 s).
  EXPECT_TRUE(s.WaitUntil(
      [](const std::string& t) {
        return HasFrame(t, "history", R"("robot":"r1","task":"corridor")") &&
               HasFrame(t, "history", R"("outcomes":64,)");
      },
      10))
      << s.text();
}

TEST_F(DashboardApiTest, CorsValidatorsAndCompression) {
  Daemon d(Db(), {"--cors-origin", "http://dash.example:8080"});
  Api api(d.port());
  FeedUniformEpisodes(api, "r1", "corridor", 200, 2, 600);
  httplib::Client c("127.0.0.1", d.port());
  // Preflight from the configured origin; another origin gets no CORS headers.
  auto pre = c.Options("/v1/summary", {{"Origin", "http://dash.example:8080"},
                                       {"Access-Control-Request-Method", "GET"},
                                       {"Access-Control-Request-Headers", "authorization"}});
  ASSERT_TRUE(pre);
  EXPECT_EQ(pre->status, 204);
  EXPECT_EQ(Header(pre, "Access-Control-Allow-Origin"), "http://dash.example:8080");
  EXPECT_NE(Header(pre, "Access-Control-Allow-Headers").find("Authorization"), std::string::npos);
  EXPECT_NE(Header(pre, "Allow").find("GET"), std::string::npos);
  auto other = c.Get("/v1/summary", {{"Origin", "http://evil.example"}});
  EXPECT_EQ(Header(other, "Access-Control-Allow-Origin"), "");
  EXPECT_EQ(c.Options("/v1/nothing", {})->status, 404);
  // A cache-buster is no parameter; validators make a second read cheap.
  auto first = c.Get("/v1/summary?_=123", {{"Origin", "http://dash.example:8080"}});
  ASSERT_EQ(first->status, 200) << first->body;
  EXPECT_EQ(Header(first, "Access-Control-Allow-Origin"), "http://dash.example:8080");
  EXPECT_EQ(Header(first, "Cache-Control"), "private, no-cache");
  const std::string etag = Header(first, "ETag");
  ASSERT_FALSE(etag.empty());
  auto again = c.Get("/v1/summary", {{"If-None-Match", etag}});
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
  ASSERT_EQ(api.Post("/v1/robots/r1/tasks/corridor/outcomes",
                     R"({"state":"TASK","approach":"auto","duration":30})")
                .status,
            200);
  auto changed = c.Get("/v1/summary", {{"If-None-Match", etag}});
  EXPECT_EQ(changed->status, 200) << "a new outcome changes the answer";
  EXPECT_EQ(Header(c.Get("/v1/robots/r1/tasks/corridor/explore?state=START"), "Cache-Control"),
            "no-store");
  // gzip when asked (fast, a3pd's own); never brotli.
  SettledHistory(api, kHistory);  // no policy lands between the reads below
  const std::string plain = c.Get("/v1/robots/r1/tasks/corridor/history")->body;
  httplib::Client raw("127.0.0.1", d.port());
  raw.set_decompress(false);
  auto gz = raw.Get("/v1/robots/r1/tasks/corridor/history", {{"Accept-Encoding", "gzip, br"}});
  ASSERT_EQ(Header(gz, "Content-Encoding"), "gzip");
  EXPECT_LT(gz->body.size(), plain.size() / 3);
  std::string inflated(plain.size() + 16, '\0');
  z_stream z{};
  ASSERT_EQ(inflateInit2(&z, 15 + 16), Z_OK);
  z.next_in = reinterpret_cast<Bytef*>(gz->body.data());
  z.avail_in = static_cast<uInt>(gz->body.size());
  z.next_out = reinterpret_cast<Bytef*>(inflated.data());
  z.avail_out = static_cast<uInt>(inflated.size());
  EXPECT_EQ(inflate(&z, Z_FINISH), Z_STREAM_END);
  inflated.resize(z.total_out);
  inflateEnd(&z);
  EXPECT_EQ(inflated, plain);
  auto br = raw.Get("/v1/robots/r1/tasks/corridor/history", {{"Accept-Encoding", "br"}});
  EXPECT_EQ(Header(br, "Content-Encoding"), "");
  EXPECT_EQ(br->body, plain);
}

TEST_F(DashboardApiTest, ThePageIsServedWithItsSecurityHeaders) {
  Daemon d(Db());
  httplib::Client c("127.0.0.1", d.port());
  auto page = c.Get("/");
  ASSERT_TRUE(page);
  ASSERT_EQ(page->status, 200);
  EXPECT_EQ(Header(page, "Content-Type").rfind("text/html", 0), 0u);
  EXPECT_NE(Header(page, "Content-Security-Policy").find("frame-ancestors 'none'"),
            std::string::npos);
  EXPECT_NE(page->body.find("/ui/app.js"), std::string::npos);
  auto js = c.Get("/ui/app.js");
  ASSERT_EQ(js->status, 200);
  EXPECT_GT(js->body.size(), 10000u);
  EXPECT_EQ(c.Get("/ui/app.js", {{"If-None-Match", Header(js, "ETag")}})->status, 304);
  auto missing = c.Get("/ui/nothing.js");
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(Header(missing, "Content-Type"), "application/problem+json");
  EXPECT_EQ(c.Head("/")->status, 200);
}

}  // namespace
}  // namespace a3p::testing
