// POST /v1/import: streamed CSV and NDJSON, strict (all or nothing) and skip (good rows in, bad
// rows listed by line).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>
#include <tuple>

#include "a3p/random.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using nlohmann::json;

TEST(ImportTest, CsvImportLearnsTheRowsAndDedupesReportIds) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  std::string csv = "robot,task,state,approach,duration,report_id\n";
  for (int i = 0; i < 3000; ++i) {
    csv += "r1,pick,PICK,auto," +
           std::to_string(i % 100 == 0 ? 95.0 + i % 7 : 12.0 + 0.01 * (i % 50)) + ",row-" +
           std::to_string(i) + "\n";
  }
  const Response r = api.Post("/v1/import", csv, "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json["rows"], 3000);
  EXPECT_EQ(r.json["accepted"], 3000);
  EXPECT_EQ(r.json["tasks"], 1);
  const auto table = api.Get("/v1/robots/r1/tasks/pick/table").json;
  EXPECT_EQ(table["outcomes"], 3000);
  EXPECT_EQ(table["entries"], 2);  // the usual pick and the 1 % reset
  const Response again = api.Post("/v1/import", csv, "text/csv");
  EXPECT_EQ(again.json["accepted"], 0);
  EXPECT_EQ(again.json["duplicates"], 3000);
}

// A large import is appended several rows to a statement and applied on a second thread: its
// tables equal those of the same rows imported in small pieces (applied inline), and a limit
// crossed near its end refuses the whole of it, as in a small one.
TEST(ImportTest, ALargeImportLearnsWhatSmallOnesDoAndIsRefusedWhole) {
  std::string header = "robot,task,state,approach,duration,report_id,episode,seq\n";
  std::vector<std::string> rows;
  a3p::Rng rng(11);
  for (int e = 0; e < 4000; ++e) {  // 12,000 rows: two tasks' episodes, interleaved by task
    const std::string robot = e % 2 ? "r1" : "r2";
    for (int k = 0; k < 3; ++k) {
      const double d = (k == 0   ? 20.0
                        : k == 1 ? 60.0
                                 : 30.0) +
                       rng.Uniform() * 4.0 + (rng.Uniform() < 0.03 ? 90.0 : 0.0);
      const std::string id = "ep" + std::to_string(e) + "-" + std::to_string(k);
      rows.push_back(robot + ",corridor," +
                     (k == 0   ? "START"
                      : k == 1 ? "NAV"
                               : "TASK") +
                     "," + (k == 1 ? "auto" : "tuck") + "," + std::to_string(d) + "," + id + ",ep" +
                     std::to_string(e) + "," + std::to_string(k) + "\n");
    }
  }
  TempDir dir;
  Daemon whole(dir.Db("whole"), {"--no-request-log"});
  Daemon pieces(dir.Db("pieces"), {"--no-request-log"});
  Api a(whole.port()), b(pieces.port());
  std::string all = header;
  for (const std::string& r : rows) all += r;
  for (int again = 0; again < 2; ++again) {  // a queue resent whole: duplicates, counted once
    for (int i = 0; i < 300; ++i) {
      all += "r1,plain,S,a," + std::to_string(5 + i % 7) + ",p-" + std::to_string(i) + ",,\n";
    }
  }
  const Response big = a.Post("/v1/import", all, "text/csv");
  ASSERT_EQ(big.status, 200) << big.body;
  EXPECT_EQ(big.json["accepted"], 12300);
  EXPECT_EQ(big.json["duplicates"], 300);
  EXPECT_EQ(a.Get("/v1/robots/r1/tasks/plain/table").json["outcomes"], 300);
  for (std::size_t from = 0; from < rows.size(); from += 999) {  // 999 rows: whole episodes
    std::string piece = header;
    for (std::size_t i = from; i < std::min(rows.size(), from + 999); ++i) piece += rows[i];
    ASSERT_EQ(b.Post("/v1/import", piece, "text/csv").status, 200);
  }
  for (const char* robot : {"r1", "r2"}) {
    const std::string path = std::string("/v1/robots/") + robot + "/tasks/corridor/table";
    const json x = a.Get(path).json, y = b.Get(path).json;
    EXPECT_EQ(x["outcomes"], 6000);
    ASSERT_TRUE(x["states"].is_array() && x["states"].size() == 3) << x.dump();
    EXPECT_EQ(x["states"], y["states"]) << robot;
  }
  // The same log after a restart (snapshot and tail) gives the same table.
  const json before = a.Get("/v1/robots/r1/tasks/corridor/table").json;
  ASSERT_EQ(whole.Stop(), 0);
  Daemon again(dir.Db("whole"), {"--no-request-log"});
  EXPECT_EQ(Api(again.port()).Get("/v1/robots/r1/tasks/corridor/table").json["states"],
            before["states"]);

  Daemon limited(dir.Db("limited"), {"--max-states-per-task", "3", "--no-request-log"});
  Api c(limited.port());
  std::string late = all;
  late += "r1,corridor,EXTRA,auto,5,late-1,,\n";  // a fourth state, after 12,000 good rows
  const Response refused = c.Post("/v1/import", late, "text/csv");
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_NE(refused.body.find("states"), std::string::npos) << refused.body;
  EXPECT_EQ(c.Get("/v1/robots/r1/tasks/corridor/table").status, 404);
  EXPECT_EQ(c.Post("/v1/import", all, "text/csv").json["accepted"], 12300);
}

// Excel writes "CSV UTF-8" with a byte order mark; Windows loggers end lines with CRLF.
TEST(ImportTest, AByteOrderMarkAndCrlfLinesAreRead) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  const Response csv =
      api.Post("/v1/import", "\xEF\xBB\xBFrobot,task,state,approach,duration\r\nr,t,S,a,1.5\r\n",
               "text/csv");
  ASSERT_EQ(csv.status, 200) << csv.body;
  EXPECT_EQ(csv.json["accepted"], 1);
  const Response nd = api.Post("/v1/import",
                               "\xEF\xBB\xBF{\"robot\":\"r\",\"task\":\"t\",\"state\":\"S\","
                               "\"approach\":\"a\",\"duration\":2}\r\n",
                               "application/x-ndjson");
  ASSERT_EQ(nd.status, 200) << nd.body;
  EXPECT_EQ(nd.json["accepted"], 1);
  // Only at the very start: a mark inside the file is data, and refused as such.
  const Response inside = api.Post(
      "/v1/import", "robot,task,state,approach,duration\n\xEF\xBB\xBFr,t,S,a,1.5\n", "text/csv");
  EXPECT_EQ(inside.status, 400) << inside.body;
}

TEST(ImportTest, SkipModeTakesGoodRowsListsBadOnesByLineAndLeavesTheirEpisodesOut) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  const std::string csv =
      "robot,task,state,approach,duration,episode,seq,at\n"
      "r1,nav,NAV,auto,60,e1,1,2026-12-01T10:00:00Z\n"
      "r1,nav,DOOR,,5,e1,2,2026-12-01T10:01:00Z\n"
      "r1,nav,TASK,auto,30,e1,3,2026-12-01T10:02:00Z\n"
      "r1,nav,NAV,auto,-1,e2,1,\n"
      "r1,nav,TASK,auto,31,e2,2,\n"
      "r1 ,nav,NAV,auto,60,,,\n"
      "\"r1\",\"nav\",\"NAV\",\"auto\",\"61\",\"e3\",\"1\",\"2026-12-01T11:00:00.5+02:00\"\n";
  const Response r = api.Post("/v1/import?mode=skip", csv, "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json["rows"], 7);
  EXPECT_EQ(r.json["accepted"], 4);  // e1's three steps and e3's
  EXPECT_EQ(r.json["rejected_count"], 2);
  ASSERT_EQ(r.json["rejected"].size(), 2u);
  EXPECT_EQ(r.json["rejected"][0]["line"], 5);
  EXPECT_EQ(r.json["rejected"][0]["field"], "duration");
  EXPECT_NE(r.json["rejected"][0]["reason"].get<std::string>().find("found '-1'"),
            std::string::npos)
      << "the message quotes what it found";
  EXPECT_EQ(r.json["rejected"][1]["line"], 7);
  EXPECT_EQ(r.json["rejected"][1]["field"], "robot");
  // e2 had a bad row: left out whole, its good TASK row too (else its TASK would be learned as
  // the first step of an episode that began at NAV).
  EXPECT_EQ(r.json["episodes_refused"], 1);
  EXPECT_EQ(r.json["episode_rows_refused"], 1);
  const auto table = api.Get("/v1/robots/r1/tasks/nav/table").json;
  // e1: NAV (60 + 5 plain) -> TASK (30, end); e3: NAV 61 (end).
  EXPECT_EQ(table["outcomes"], 3);
  EXPECT_EQ(table["states"][0]["state"], "NAV");
  EXPECT_EQ(table["states"][0]["approaches"][0]["n"], 2);
}

// A first week's log: two robots, episodes of APPROACH -> GRASP -> PLACE, and bad rows of every
// kind. Whatever is left out, the tables learn no transition the log does not have, and an
// import of the same file again (it has no report ids) changes nothing.
TEST(ImportTest, ASkipImportOfABadLogLearnsNoTransitionTheLogDoesNotHave) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  Rng rng(26);
  std::string csv = "Robot_ID,task,state,approach,duration_s,episode,at\r\n";
  std::set<std::tuple<std::string, std::string, std::string>> truth;  // robot, from, to
  const char* states[] = {"APPROACH", "GRASP", "PLACE"};
  int bad = 0;
  for (int e = 0; e < 400; ++e) {
    const std::string robot = e % 2 ? "r1" : "r2";
    const std::string episode = "ep" + std::to_string(e);
    for (int k = 0; k < 3; ++k) {
      const std::string approach = rng.Uniform() < 0.5 ? "auto" : "tele";
      std::string duration = std::to_string(10 + 5 * k + rng.Uniform() * 3);
      std::string line_approach = approach;
      if (rng.Uniform() < 0.03) {  // the kinds of bad rows a real log has
        switch (bad++ % 4) {
          case 0:
            duration = "n/a";
            break;
          case 1:
            duration = "-3";
            break;
          case 2:
            line_approach = "";  // a missing value in a learning state
            break;
          case 3:
            duration = "1e9";
            break;
        }
      }
      csv += robot + ",pick," + states[k] + "," + line_approach + "," + duration + "," + episode +
             ",2026-12-0" + std::to_string(1 + e % 7) + " 09:00:0" + std::to_string(k) + "\r\n";
    }
    truth.insert({robot, "APPROACH", "GRASP"});
    truth.insert({robot, "GRASP", "PLACE"});
    truth.insert({robot, "PLACE", "$end"});
  }
  ASSERT_GT(bad, 20) << "too few bad rows to test anything";
  const std::string path = "/v1/import?mode=skip&source=first-week.csv";
  const Response r = api.Post(path, csv, "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json["rejected_count"], bad) << r.body.substr(0, 400);
  EXPECT_GE(r.json["episodes_refused"].get<int>(), bad - 3);
  for (const char* robot : {"r1", "r2"}) {
    const auto table = api.Get(std::string("/v1/robots/") + robot + "/tasks/pick/table").json;
    std::set<std::pair<std::string, std::string>> learned;
    for (const auto& st : table["states"]) {
      for (const auto& pair : st["approaches"]) {
        for (const auto& [next, p] : pair["next_states"].items()) {
          learned.insert({st["state"].get<std::string>(), next});
        }
      }
    }
    for (const auto& [from, to] : learned) {
      EXPECT_TRUE(truth.contains({robot, from, to}))
          << robot << " learned " << from << " -> " << to << ", which no robot did";
    }
    EXPECT_EQ(learned.size(), 3u) << robot;
  }
  // Again, as after fixing nothing: every row is known already.
  const long stored = api.Get("/v1/summary").json["outcomes"].get<long>();
  const Response again = api.Post(path, csv, "text/csv");
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.json["accepted"], 0) << again.body.substr(0, 300);
  EXPECT_EQ(again.json["duplicates"], r.json["accepted"]);
  EXPECT_EQ(api.Get("/v1/summary").json["outcomes"].get<long>(), stored);
}

TEST(ImportTest, EpisodesMustBeContiguousAndInSeqOrder) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  // A1 B1 A2 B2: interleaved, refused with the line the episode ended at.
  const std::string interleaved =
      "robot,task,state,approach,duration,episode\n"
      "r1,t,S,a,1,A\nr1,t,S,a,1,B\nr1,t,U,a,1,A\nr1,t,U,a,1,B\n";
  Response r = api.Post("/v1/import", interleaved, "text/csv");
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("episode A ended at line 2"), std::string::npos) << r.body;
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/t/table").status, 404) << "nothing stored";
  // seq out of order within an episode.
  r = api.Post("/v1/import",
               "robot,task,state,approach,duration,episode,seq\n"
               "r1,t,S,a,1,A,2\nr1,t,U,a,1,A,1\n",
               "text/csv");
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("/line/3/seq"), std::string::npos) << r.body;
  // next_state and end columns describe a log without episodes.
  r = api.Post("/v1/import",
               "robot,task,state,approach,duration,next_state,end\n"
               "r1,t,S,a,1,U,\nr1,t,U,a,2,,true\n",
               "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  const auto table = api.Get("/v1/robots/r1/tasks/t/table").json;
  EXPECT_EQ(table["states"][0]["approaches"][0]["next_states"], (json{{"U", 1.0}}));
  EXPECT_EQ(table["states"][1]["approaches"][0]["next_states"], (json{{"$end", 1.0}}));
}

TEST(ImportTest, HeadersAreFoundByNameAliasOrMappingAndQuotedWhenWrong) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  // Any order, any case, the usual other names, extra columns ignored and named.
  Response r =
      api.Post("/v1/import", " Duration_S ,Robot_ID,task,operator,state,approach\n3,r1,t,bob,S,a\n",
               "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json["ignored_columns"], (json{"operator"}));
  // The header's own names, mapped.
  r = api.Post("/v1/import?columns=robot%3Dwho%2Cduration%3Dhow_long",
               "who,task,state,approach,how_long\nr1,t,S,a,4\n", "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(api.Get("/v1/robots/r1/tasks/t/table").json["outcomes"], 2);
  // A needed column missing: the answer says what it found and how to map it.
  r = api.Post("/v1/import", "bot,task,state,approach,duration\nr1,t,S,a,4\n", "text/csv");
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("no robot column (found: bot, task, state, approach, duration)"),
            std::string::npos)
      << r.body;
  EXPECT_NE(r.body.find("--columns robot=COLUMN"), std::string::npos) << r.body;
  // A learning state's empty approach is a missing value.
  r = api.Post("/v1/import?mode=skip",
               "robot,task,state,approach,duration,episode\nr1,t,S,a,4,e1\nr1,t,S,,5,e2\n",
               "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  ASSERT_EQ(r.json["rejected_count"], 1) << r.body;
  EXPECT_EQ(r.json["rejected"][0]["field"], "approach");
  EXPECT_NE(r.json["rejected"][0]["reason"].get<std::string>().find("S is a learning state"),
            std::string::npos);
}

TEST(ImportTest, NdjsonImportAndStrictModeStoresNothingOnABadLine) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  const std::string good =
      R"({"robot":"r2","task":"t","state":"S","approach":"a","duration":3.5,"next_state":"U"})"
      "\n"
      R"({"robot":"r2","task":"t","state":"U","approach":"b","duration":1.25,"end":true})"
      "\n";
  const Response ok = api.Post("/v1/import", good, "application/x-ndjson");
  ASSERT_EQ(ok.status, 200) << ok.body;
  EXPECT_EQ(ok.json["accepted"], 2);
  const std::string before = api.Get("/v1/robots/r2/tasks/t/table").body;
  const Response bad = api.Post("/v1/import",
                                good + R"({"robot":"r2","task":"t","state":"S","duration":-2})"
                                       "\n",
                                "application/x-ndjson");
  EXPECT_EQ(bad.status, 400);
  bool named = false;
  for (const auto& e : bad.json["errors"]) named |= e["pointer"] == "/line/3/duration";
  EXPECT_TRUE(named) << bad.body;
  EXPECT_EQ(api.Get("/v1/robots/r2/tasks/t/table").body, before);
  EXPECT_EQ(api.Get("/v1/robots/r3/tasks/t/table").status, 404);
}

}  // namespace
}  // namespace a3p::testing
