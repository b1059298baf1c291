// Every acknowledged outcome survives kill -9, no report id is counted twice, and a table read
// after a restart equals the one before it and a rebuild from the log, bit for bit.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "a3p/random.h"
#include "tests/corridor_feed.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using nlohmann::json;

std::string Table(int port, const std::string& robot = "r1", const std::string& task = "corridor") {
  Api api(port);
  const Response r = api.Get("/v1/robots/" + robot + "/tasks/" + task + "/table");
  EXPECT_EQ(r.status, 200);
  return r.body;
}

TEST(DurabilityTest, KillNineUnderConcurrentLoadLosesNoAcknowledgedOutcome) {
  TempDir dir;
  const std::string db = dir.Db();
  Daemon d(db, {"--snapshot-every", "2000", "--no-request-log"});
  std::atomic<int> port{d.port()};
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::set<std::string> acked, sent;
  std::map<std::string, double> duration_of;  // each id's outcome: a resend repeats it
  std::atomic<long> posts{0};
  std::condition_variable posted;  // with mu: each acknowledged post

  auto client = [&](int id) {
    Rng rng(static_cast<std::uint64_t>(id));
    int seq = 0;
    int cur_port = port.load();
    auto api = std::make_unique<Api>(cur_port);
    while (!stop.load()) {
      // A batch of 1-5 outcomes, resent with the same ids until acknowledged.
      const int k = 1 + static_cast<int>(rng.Below(5));
      json batch = json::array();
      std::vector<std::string> ids;
      std::vector<double> durations;
      for (int i = 0; i < k; ++i) {
        ids.push_back("c" + std::to_string(id) + "-" + std::to_string(seq++));
        durations.push_back(rng.Uniform(55.0, 65.0));
        batch.push_back({{"state", "NAV"},
                         {"approach", "auto"},
                         {"duration", durations.back()},
                         {"report_id", ids.back()},
                         {"end", true}});
      }
      {
        std::lock_guard<std::mutex> l(mu);
        sent.insert(ids.begin(), ids.end());
        for (int i = 0; i < k; ++i)
          duration_of[ids[static_cast<std::size_t>(i)]] = durations[static_cast<std::size_t>(i)];
      }
      const std::string body = json{{"outcomes", batch}}.dump();
      for (int attempt = 0; !stop.load(); ++attempt) {
        if (port.load() != cur_port) {
          cur_port = port.load();
          api = std::make_unique<Api>(cur_port);
        }
        auto r = api->raw().Post("/v1/robots/r1/tasks/corridor/outcomes", body, "application/json");
        if (r && r->status == 200) {
          const json j = json::parse(r->body);
          EXPECT_EQ(j["accepted"].get<int>() + j["duplicates"].get<int>(), k);
          std::lock_guard<std::mutex> l(mu);
          acked.insert(ids.begin(), ids.end());
          ++posts;
          posted.notify_all();
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    }
  };
  std::vector<std::thread> clients;
  for (int i = 0; i < 8; ++i) clients.emplace_back(client, i);
  // Each kill comes after a random number of acknowledged posts (so every round is under load),
  // and the last restart is followed by some more.
  Rng rng(99);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  // Bounded: a daemon that stopped answering fails the test below instead of hanging it.
  auto after_posts = [&](long n) {
    const long target = posts.load() + n;
    std::unique_lock<std::mutex> l(mu);
    posted.wait_until(l, give_up, [&] { return posts.load() >= target; });
  };
  for (int round = 0; round < 5; ++round) {
    after_posts(20 + static_cast<long>(rng.Below(100)));
    d.Kill9();
    d.Start();
    port = d.port();
  }
  after_posts(50);
  stop = true;
  for (auto& t : clients) t.join();
  ASSERT_GT(posts.load(), 100) << "the load was too light to test anything";

  d.Kill9();
  d.Start();
  Api api(d.port());
  const long stored = api.Get("/v1/robots/r1/tasks/corridor/table").json["outcomes"].get<long>();
  EXPECT_GE(stored, static_cast<long>(acked.size()));
  EXPECT_LE(stored, static_cast<long>(sent.size()));
  // Resending every acknowledged id changes nothing: all are duplicates.
  std::vector<std::string> ids(acked.begin(), acked.end());
  long dup = 0, acc = 0;
  for (std::size_t i = 0; i < ids.size(); i += 1000) {
    json batch = json::array();
    for (std::size_t k = i; k < std::min(ids.size(), i + 1000); ++k) {
      batch.push_back({{"state", "NAV"},
                       {"approach", "auto"},
                       {"duration", duration_of[ids[k]]},
                       {"report_id", ids[k]},
                       {"end", true}});
    }
    const Response r =
        api.Post("/v1/robots/r1/tasks/corridor/outcomes", json{{"outcomes", batch}}.dump());
    ASSERT_EQ(r.status, 200);
    dup += r.json["duplicates"].get<long>();
    acc += r.json["accepted"].get<long>();
  }
  EXPECT_EQ(acc, 0);
  EXPECT_EQ(dup, static_cast<long>(acked.size()));
  // The ids sent but never acknowledged: each is either stored (a duplicate now) or not (new now);
  // either way the table ends with exactly one outcome per id ever sent.
  std::vector<std::string> rest;
  std::set_difference(sent.begin(), sent.end(), acked.begin(), acked.end(),
                      std::back_inserter(rest));
  long rest_dup = 0;
  json batch = json::array();
  for (const std::string& id : rest) {
    batch.push_back({{"state", "NAV"},
                     {"approach", "auto"},
                     {"duration", duration_of[id]},
                     {"report_id", id},
                     {"end", true}});
  }
  if (!batch.empty()) {
    const Response r =
        api.Post("/v1/robots/r1/tasks/corridor/outcomes", json{{"outcomes", batch}}.dump());
    ASSERT_EQ(r.status, 200);
    rest_dup = r.json["duplicates"].get<long>();
  }
  EXPECT_EQ(stored, static_cast<long>(acked.size()) + rest_dup);
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/corridor/table").json["outcomes"].get<long>(),
            static_cast<long>(sent.size()));
}

TEST(DurabilityTest, TableAfterRestartEqualsTableBeforeAndARebuild) {
  TempDir dir;
  const std::string db = dir.Db();
  Daemon d(db, {"--snapshot-every", "700"});
  {
    Api api(d.port());
    FeedUniformEpisodes(api, "r1", "corridor", 3000, 11, 250);
    FeedUniformEpisodes(api, "r2", "corridor", 500, 12, 100);
  }
  const std::string before = Table(d.port());
  const std::string before2 = Table(d.port(), "r2");
  EXPECT_EQ(d.Stop(), 0);
  d.Start();
  EXPECT_EQ(Table(d.port()), before);
  EXPECT_EQ(Table(d.port(), "r2"), before2);
  {
    Api api(d.port());
    FeedUniformEpisodes(api, "r1", "corridor", 400, 13, 50);
  }
  const std::string killed_at = Table(d.port());
  d.Kill9();  // no clean snapshot: the restart replays the log tail
  d.Start();
  EXPECT_EQ(Table(d.port()), killed_at);
  EXPECT_EQ(d.Stop(), 0);
  Daemon rebuilt(db, {"--rebuild"});
  EXPECT_EQ(Table(rebuilt.port()), killed_at);
  EXPECT_EQ(Table(rebuilt.port(), "r2"), before2);
}

}  // namespace
}  // namespace a3p::testing
