// POST /v1/import: streamed CSV and NDJSON, strict (all or nothing) and skip (good rows in, bad
// rows listed by line).
#include <gtest/gtest.h>

#include "tests/daemon.h"

namespace a3p::testing {
namespace {

TEST(ImportTest, CsvImportLearnsTheRowsAndDedupesReportIds) {
  TempDir dir;
  Daemon d((dir.path() / "a3p.db").string());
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

// Excel writes "CSV UTF-8" with a byte order mark; Windows loggers end lines with CRLF.
TEST(ImportTest, AByteOrderMarkAndCrlfLinesAreRead) {
  TempDir dir;
  Daemon d((dir.path() / "a3p.db").string());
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

TEST(ImportTest, SkipModeTakesGoodRowsAndListsBadOnesByLine) {
  TempDir dir;
  Daemon d((dir.path() / "a3p.db").string());
  Api api(d.port());
  const std::string csv =
      "robot,task,state,approach,duration,episode,seq,at\n"
      "r1,nav,NAV,auto,60,e1,1,2026-12-01T10:00:00Z\n"
      "r1,nav,DOOR,,5,e1,2,2026-12-01T10:01:00Z\n"
      "r1,nav,NAV,auto,-1,e2,1,\n"
      "r1,nav,TASK,auto,30,e1,3,2026-12-01T10:02:00Z\n"
      "r1 ,nav,NAV,auto,60,,,\n"
      "\"r1\",\"nav\",\"NAV\",\"auto\",\"61\",\"e3\",\"1\",\"2026-12-01T11:00:00.5+02:00\"\n";
  const Response r = api.Post("/v1/import?mode=skip", csv, "text/csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json["rows"], 6);
  EXPECT_EQ(r.json["accepted"], 4);
  EXPECT_EQ(r.json["rejected_count"], 2);
  ASSERT_EQ(r.json["rejected"].size(), 2u);
  EXPECT_EQ(r.json["rejected"][0]["line"], 4);
  EXPECT_EQ(r.json["rejected"][0]["field"], "duration");
  EXPECT_EQ(r.json["rejected"][1]["line"], 6);
  EXPECT_EQ(r.json["rejected"][1]["field"], "robot");
  const auto table = api.Get("/v1/robots/r1/tasks/nav/table").json;
  // e1: NAV (60 + 5 plain) -> TASK (30, end of import); e3: NAV 61.
  EXPECT_EQ(table["outcomes"], 3);
  EXPECT_EQ(table["states"][0]["state"], "NAV");
  EXPECT_EQ(table["states"][0]["approaches"][0]["n"], 2);
}

TEST(ImportTest, NdjsonImportAndStrictModeStoresNothingOnABadLine) {
  TempDir dir;
  Daemon d((dir.path() / "a3p.db").string());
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
