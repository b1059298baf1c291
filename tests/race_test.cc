// Writes racing each other never leave the memory different from the log: DELETE, PUT (with a
// profile change, which rebuilds) and imports hammered while clients post, then the live tables
// are compared with a restart and a rebuild from the log; each test counts the races it made, and
// fails when there were too few to test anything. And an import whose client is slow delays no
// other write (an import stages its rows without the store lock: docs/architecture.md).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "tests/daemon.h"
#include "tests/raw_conn.h"

namespace a3p::testing {
namespace {

using Clock = std::chrono::steady_clock;

std::string Body(int port, const std::string& path) {
  Api api(port);
  const Response r = api.Get(path);
  return std::to_string(r.status) + " " + r.body;
}

std::string Outcome(int client, int i) {
  return R"({"state":"S","approach":")" + std::string(i % 2 ? "a" : "b") + R"(","duration":)" +
         std::to_string(10 + (i % 7)) + R"(,"report_id":"c)" + std::to_string(client) + "-" +
         std::to_string(i) + R"("})";
}

TEST(RaceTest, DeletePutAndImportRacingPostsLeaveTablesEqualToARebuild) {
  TempDir dir;
  const std::string db = dir.Db();
  Daemon d(db);
  const std::string task = "/v1/robots/r1/tasks/t";
  std::atomic<int> posters_left{8};
  // The evidence that the writes raced: DELETEs that removed the task while posts went on, posts
  // during which such a DELETE was answered, and PUTs and imports among the posts.
  std::atomic<int> deleted{0}, posts_across_a_delete{0}, puts{0}, imports{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < 8; ++c) {
    threads.emplace_back([&, c] {
      Api api(d.port());
      for (int i = 0; i < 150; ++i) {
        const int before = deleted.load();
        const Response r = api.Post(task + "/outcomes", Outcome(c, i));
        EXPECT_EQ(r.status, 200) << r.body;
        if (deleted.load() != before) ++posts_across_a_delete;
      }
      --posters_left;
    });
  }
  const auto give_up = Clock::now() + std::chrono::seconds(60);
  auto racing = [&] { return posters_left > 0 && Clock::now() < give_up; };
  threads.emplace_back([&] {
    Api api(d.port());
    while (racing()) {
      const Response r = api.Delete(task);
      EXPECT_TRUE(r.status == 204 || r.status == 404) << r.body;
      if (r.status == 204 && posters_left > 0) ++deleted;
      std::this_thread::sleep_for(std::chrono::milliseconds(15));
    }
  });
  threads.emplace_back([&] {
    Api api(d.port());
    for (int k = 0; racing(); ++k) {
      const Response r =
          api.Put(task, k % 2 ? R"({"profile":"paper"})" : R"({"profile":"robust"})");
      EXPECT_EQ(r.status, 200) << r.body;
      if (posters_left > 0) ++puts;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
  });
  threads.emplace_back([&] {
    Api api(d.port());
    for (int k = 0; racing(); ++k) {
      std::string csv = "robot,task,state,approach,duration,report_id\n";
      for (int i = 0; i < 20; ++i)
        csv += "r1,t,S,a," + std::to_string(11 + i % 3) + ",imp" + std::to_string(k) + "-" +
               std::to_string(i) + "\n";
      const Response r = api.Post("/v1/import", csv, "text/csv");
      EXPECT_EQ(r.status, 200) << r.body;
      if (posters_left > 0) ++imports;
    }
  });
  for (std::thread& t : threads) t.join();
  std::printf("raced: %d deletes, %d posts across one, %d puts, %d imports\n", deleted.load(),
              posts_across_a_delete.load(), puts.load(), imports.load());
  // A few of each is what makes this a test of the races, not of a quiet daemon; on this load
  // (1,200 posts) there are tens of each.
  ASSERT_GE(deleted.load(), 3) << "too few DELETEs hit the task while posts went on";
  ASSERT_GE(posts_across_a_delete.load(), 3) << "too few posts raced a DELETE";
  ASSERT_GE(puts.load(), 3) << "too few PUTs raced the posts";
  ASSERT_GE(imports.load(), 3) << "too few imports raced the posts";
  // One last post so that the task exists whatever the last DELETE did.
  Api(d.port()).Post(task + "/outcomes", Outcome(99, 0));
  const std::string live = Body(d.port(), task + "/table");
  ASSERT_EQ(live.substr(0, 3), "200") << live;
  EXPECT_EQ(d.Stop(), 0);
  d.Start();
  EXPECT_EQ(Body(d.port(), task + "/table"), live) << "a restart differs from the live table";
  EXPECT_EQ(d.Stop(), 0);
  Daemon rebuilt(db, {"--rebuild"});
  EXPECT_EQ(Body(rebuilt.port(), task + "/table"), live) << "a rebuild differs from the live table";
}

TEST(RaceTest, ASlowImportDelaysNoOtherWrite) {
  TempDir dir;
  Daemon d(dir.Db());
  RawConn import(d.port());
  ASSERT_TRUE(import.ok());
  ASSERT_TRUE(
      import.Send("POST /v1/import HTTP/1.1\r\nHost: x\r\nContent-Type: text/csv\r\n"
                  "Transfer-Encoding: chunked\r\n\r\n"));
  auto chunk = [](const std::string& s) {
    char size[16];
    std::snprintf(size, sizeof size, "%zx\r\n", s.size());
    return size + s + "\r\n";
  };
  ASSERT_TRUE(import.Send(chunk("robot,task,state,approach,duration\n")));
  Api api(d.port());
  double worst = 0.0;
  for (int i = 0; i < 5; ++i) {  // the import sends one row a second for 5 s
    ASSERT_TRUE(import.Send(chunk("r1,slow,S,a," + std::to_string(10 + i) + "\n")));
    const auto t0 = Clock::now();
    const Response r = api.Post("/v1/robots/r2/tasks/other/outcomes",
                                R"({"state":"S","approach":"a","duration":3})");
    worst = std::max(worst, std::chrono::duration<double>(Clock::now() - t0).count());
    EXPECT_EQ(r.status, 200) << r.body;
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  // Bounded far above a group commit (milliseconds) and far below the import's 5 s life.
  EXPECT_LT(worst, 1.0) << "a post waited for the slow import";
  ASSERT_TRUE(import.Send("0\r\n\r\n"));
  const std::string answer = import.ReadAll(std::chrono::seconds(10));
  EXPECT_EQ(RawConn::Status(answer), 200) << answer;
  EXPECT_NE(answer.find("\"accepted\":5"), std::string::npos) << answer;
}

TEST(RaceTest, AnImportCutShortStoresNothing) {
  TempDir dir;
  Daemon d(dir.Db());
  {
    RawConn c(d.port());
    const std::string csv = "robot,task,state,approach,duration\nr1,cut,S,a,10\n";
    ASSERT_TRUE(
        c.Send("POST /v1/import HTTP/1.1\r\nHost: x\r\nContent-Type: text/csv\r\n"
               "Content-Length: " +
               std::to_string(csv.size() + 50) + "\r\n\r\n" + csv));
    c.FinishSending();
    const std::string answer = c.ReadAll(std::chrono::seconds(10));
    EXPECT_NE(RawConn::Status(answer), 200) << answer;
  }
  Api api(d.port());
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/cut/table").status, 404) << "a cut import was stored";
}

}  // namespace
}  // namespace a3p::testing
