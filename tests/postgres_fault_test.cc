// a3pd on PostgreSQL while the database server dies under load and comes back (docs/ops.md,
// "Storage engines"): what was acknowledged is in the log exactly once.
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "tests/daemon.h"
#include "tests/pg_server.h"

namespace a3p::testing {
namespace {

// One query's single number, on a connection of the test's own.
long long Number(const std::string& db, const char* sql) {
  PGconn* c = PQconnectdb(db.c_str());
  PGresult* r = PQexec(c, sql);
  const long long n = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1
                          ? std::atoll(PQgetvalue(r, 0, 0))
                          : -1;
  PQclear(r);
  PQfinish(c);
  return n;
}

// Two robots post outcomes with report ids, resending each until it is answered 200 (a 503
// while the server is away says "again"); the PostgreSQL server is killed (-9) and started again
// under that load. Then every id is in the log once, the table counts each once, and a
// restart that rebuilds the table from the log agrees.
TEST(PostgresFaultTest, TheDatabaseDyingUnderLoadLosesAndDoublesNothing) {
  std::string why;
  test::PgServer* pg = test::SharedPgServer(&why);
  if (pg == nullptr && std::getenv("CI") != nullptr) {
    FAIL() << why;
  }
  if (pg == nullptr) {
    GTEST_SKIP() << why;
  }
  const std::string db = pg->NewSchema();
  Daemon d(db, {"--no-request-log"});
  std::mutex mu;
  std::set<std::string> acked;
  int refused = 0, failed = 0;
  auto robot = [&](int k) {
    Api api(d.port());
    const std::string path = "/v1/robots/r" + std::to_string(k) + "/tasks/t/outcomes";
    for (int i = 0; i < 300; ++i) {
      const std::string id = "r" + std::to_string(k) + "-" + std::to_string(i);
      const std::string body = R"({"state":"A","approach":"x","duration":)" +
                               std::to_string(1.0 + i % 7) + R"(,"report_id":")" + id + "\"}";
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      for (int attempt = 0;; ++attempt) {
        // A refused post is sent again after a pause, as a robot honouring Retry-After would.
        if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        const Response r = api.Post(path, body);
        std::lock_guard<std::mutex> l(mu);
        if (r.status == 200) {
          acked.insert(id);
          break;
        }
        if ((r.status != 503 && r.status != 0) || std::chrono::steady_clock::now() > give_up) {
          ++failed;
          break;
        }
        ++refused;
      }
    }
  };
  std::thread a(robot, 1), b(robot, 2);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {  // until the load is under way
    {
      std::lock_guard<std::mutex> l(mu);
      if (acked.size() >= 100 || std::chrono::steady_clock::now() > give_up) break;
    }
    std::this_thread::yield();
  }
  ASSERT_TRUE(pg->Crash());
  ASSERT_TRUE(pg->Restart());
  a.join();
  b.join();
  EXPECT_EQ(failed, 0);
  ASSERT_EQ(acked.size(), 600u);
  std::printf("refused while the server was away: %d posts\n", refused);
  EXPECT_EQ(Number(db, "SELECT count(*) FROM outcomes"), 600);
  EXPECT_EQ(Number(db, "SELECT count(DISTINCT report_id) FROM outcomes"), 600);
  Api api(d.port());
  for (const char* r : {"r1", "r2"}) {
    EXPECT_EQ(api.Get(std::string("/v1/robots/") + r + "/tasks/t/table").json["outcomes"], 300);
  }
  // The server came back on a new session, and /metrics counts it.
  EXPECT_GE(MetricValue(api.Get("/metrics").body, "a3p_database_reconnects_total"), 1);
  const std::string before = api.Get("/v1/robots/r1/tasks/t/table").body;
  d.Stop();
  Daemon rebuilt(db, {"--no-request-log", "--rebuild"});
  EXPECT_EQ(Api(rebuilt.port()).Get("/v1/robots/r1/tasks/t/table").body, before);
}

}  // namespace
}  // namespace a3p::testing
