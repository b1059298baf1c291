// Bad input never crashes the daemon and never changes stored data: every malformed request
// gets a 4xx problem+json naming the field and the reason, and the tables stay as they were.
#include <gtest/gtest.h>

#include "a3p/errors.h"
#include "tests/corridor_feed.h"
#include "tests/daemon.h"

namespace a3p::testing {
namespace {

struct Bad {
  const char* name;
  std::string method;
  std::string path;
  std::string body;
  std::string type;
  int status;           // expected
  std::string pointer;  // expected in errors[], or empty
};

const std::string kOut = "/v1/robots/r1/tasks/corridor/outcomes";
const std::string kTask = "/v1/robots/r1/tasks/corridor";

std::string Ok(const std::string& extra = "") {
  return R"({"state":"START","approach":"tuck","duration":20)" + extra + "}";
}

std::vector<Bad> Cases() {
  std::string big(17 << 20, ' ');
  big.front() = '[';
  big.back() = ']';
  std::string deep;
  for (int i = 0; i < 200; ++i) deep += "[";
  for (int i = 0; i < 200; ++i) deep += "]";
  std::string many = R"({"outcomes":[)";
  for (int i = 0; i < 10001; ++i) many += (i ? "," : "") + Ok();
  many += "]}";
  const std::string j = "application/json";
  return {
      {"not JSON", "POST", kOut, "{", j, 400, ""},
      {"empty body", "POST", kOut, "", j, 400, ""},
      {"array body", "POST", kOut, "[]", j, 400, ""},
      {"string body", "POST", kOut, "\"x\"", j, 400, ""},
      {"missing state", "POST", kOut, R"({"approach":"tuck","duration":20})", j, 400, "/state"},
      {"missing duration", "POST", kOut, R"({"state":"START","approach":"tuck"})", j, 400,
       "/duration"},
      {"duration as string", "POST", kOut, R"({"state":"START","approach":"tuck","duration":"20"})",
       j, 400, "/duration"},
      {"negative duration", "POST", kOut, R"({"state":"START","approach":"tuck","duration":-3})", j,
       400, "/duration"},
      {"zero duration", "POST", kOut, R"({"state":"START","approach":"tuck","duration":0})", j, 400,
       "/duration"},
      {"huge duration", "POST", kOut, R"({"state":"START","approach":"tuck","duration":1e8})", j,
       400, "/duration"},
      {"overflowing duration", "POST", kOut,
       R"({"state":"START","approach":"tuck","duration":1e400})", j, 400, ""},
      {"NaN literal", "POST", kOut, R"({"state":"START","approach":"tuck","duration":NaN})", j, 400,
       ""},
      {"Infinity literal", "POST", kOut,
       R"({"state":"START","approach":"tuck","duration":Infinity})", j, 400, ""},
      {"duration null", "POST", kOut, R"({"state":"START","approach":"tuck","duration":null})", j,
       400, "/duration"},
      {"state with space", "POST", kOut, R"({"state":"bad id","approach":"tuck","duration":20})", j,
       400, "/state"},
      {"state too long", "POST", kOut,
       R"({"state":")" + std::string(65, 'a') + R"(","approach":"tuck","duration":20})", j, 400,
       "/state"},
      {"empty state", "POST", kOut, R"({"state":"","approach":"tuck","duration":20})", j, 400,
       "/state"},
      {"state as number", "POST", kOut, R"({"state":5,"approach":"tuck","duration":20})", j, 400,
       "/state"},
      {"approach starting with dash", "POST", kOut,
       R"({"state":"START","approach":"-x","duration":20})", j, 400, "/approach"},
      {"report id with space", "POST", kOut, Ok(R"(,"report_id":"a b")"), j, 400, "/report_id"},
      {"report id too long", "POST", kOut, Ok(R"(,"report_id":")" + std::string(129, 'x') + "\""),
       j, 400, "/report_id"},
      {"report id as number", "POST", kOut, Ok(R"(,"report_id":17)"), j, 400, "/report_id"},
      {"bad episode id", "POST", kOut, Ok(R"(,"episode":"e/1")"), j, 400, "/episode"},
      {"bad next state", "POST", kOut, Ok(R"(,"next_state":"NAV PACKED")"), j, 400, "/next_state"},
      {"end as string", "POST", kOut, Ok(R"(,"end":"yes")"), j, 400, "/end"},
      {"end with next state", "POST", kOut, Ok(R"(,"end":true,"next_state":"NAV_PACKED")"), j, 400,
       "/next_state"},
      {"at not a timestamp", "POST", kOut, Ok(R"(,"at":"yesterday")"), j, 400, "/at"},
      {"at on February 30", "POST", kOut, Ok(R"(,"at":"2026-02-30T10:00:00Z")"), j, 400, "/at"},
      {"unknown field", "POST", kOut, R"({"state":"START","approach":"tuck","duraton":20})", j, 400,
       "/duraton"},
      {"plain outcome without episode", "POST", kOut, R"({"state":"DOOR","duration":4})", j, 400,
       "/approach"},
      {"outcomes not an array", "POST", kOut, R"({"outcomes":{}})", j, 400, "/outcomes"},
      {"empty batch", "POST", kOut, R"({"outcomes":[]})", j, 400, "/outcomes"},
      {"extra member beside outcomes", "POST", kOut, R"({"outcomes":[)" + Ok() + R"(],"x":1})", j,
       400, "/x"},
      {"mixed good and bad batch", "POST", kOut,
       R"({"outcomes":[)" + Ok() + "," + R"({"state":"START","approach":"tuck","duration":-1})" +
           "," + Ok() + "]}",
       j, 400, "/outcomes/1/duration"},
      {"batch too long", "POST", kOut, many, j, 413, ""},
      {"body too large", "POST", kOut, big, j, 413, ""},
      {"deeply nested", "POST", kOut, deep, j, 400, ""},
      {"text/plain body", "POST", kOut, Ok(), "text/plain", 415, ""},
      {"form body", "POST", kOut, Ok(), "application/x-www-form-urlencoded", 415, ""},
      {"bad robot id in path", "POST", "/v1/robots/bad%20id/tasks/corridor/outcomes", Ok(), j, 400,
       "/path/robot"},
      {"bad task id in path", "POST", "/v1/robots/r1/tasks/" + std::string(65, 't') + "/outcomes",
       Ok(), j, 400, "/path/task"},
      {"decision without risk", "GET", kTask + "/decision?state=START", "", "", 400, "/query/risk"},
      {"decision risk above 1", "GET", kTask + "/decision?state=START&risk=1.5", "", "", 400,
       "/query/risk"},
      {"decision risk not a number", "GET", kTask + "/decision?state=START&risk=abc", "", "", 400,
       "/query/risk"},
      {"decision risk NaN", "GET", kTask + "/decision?state=START&risk=nan", "", "", 400,
       "/query/risk"},
      {"decision unknown parameter", "GET", kTask + "/decision?state=START&risk=0&risc=1", "", "",
       400, "/query/risc"},
      {"decision repeated parameter", "GET", kTask + "/decision?state=START&risk=0&risk=1", "", "",
       400, "/query/risk"},
      {"decision bad state id", "GET", kTask + "/decision?state=a%20b&risk=0", "", "", 400,
       "/query/state"},
      {"decision unknown state", "GET", kTask + "/decision?state=NOWHERE&risk=0", "", "", 404, ""},
      {"policy negative deadline", "GET", kTask + "/policy?risk=0&deadline=-1", "", "", 400,
       "/query/deadline"},
      {"risk curve of one step", "GET", kTask + "/risk-curve?steps=1", "", "", 400, "/query/steps"},
      {"risk curve fractional steps", "GET", kTask + "/risk-curve?steps=2.5", "", "", 400,
       "/query/steps"},
      {"table of unknown task", "GET", "/v1/robots/r1/tasks/nothing/table", "", "", 404, ""},
      {"episode without steps", "POST", kTask + "/episodes", R"({"episode":"e1"})", j, 400,
       "/steps"},
      {"episode opening with a plain step", "POST", kTask + "/episodes",
       R"({"episode":"e1","steps":[{"state":"DOOR","duration":3}]})", j, 400, "/steps/0/approach"},
      {"episode step with end", "POST", kTask + "/episodes",
       R"({"episode":"e1","steps":[{"state":"S","approach":"a","duration":3,"end":true}]})", j, 400,
       "/steps/0/end"},
      {"definition with bad profile", "PUT", kTask, R"({"profile":"fast"})", j, 400, "/profile"},
      {"definition start not in states", "PUT", kTask, R"({"start":"X","states":[{"state":"A"}]})",
       j, 400, "/start"},
      {"definition repeated state", "PUT", kTask, R"({"states":[{"state":"A"},{"state":"A"}]})", j,
       400, "/states/1/state"},
      {"definition repeated approach", "PUT", kTask,
       R"({"states":[{"state":"A","approaches":["x","x"]}]})", j, 400, "/states/0/approaches/1"},
      {"import with a bad header", "POST", "/v1/import", "robot,task,duration\nr1,corridor,3\n",
       "text/csv", 400, "/line/1"},
      {"import strict with a bad row", "POST", "/v1/import",
       "robot,task,state,approach,duration\nr1,corridor,START,tuck,20\nr1,corridor,START,tuck,"
       "abc\n",
       "text/csv", 400, "/line/3/duration"},
      {"import CSV with too few fields", "POST", "/v1/import",
       "robot,task,state,approach,duration\nr1,corridor,START\n", "text/csv", 400, "/line/2"},
      {"import CSV unterminated quote", "POST", "/v1/import",
       "robot,task,state,approach,duration\n\"r1,corridor,START,tuck,20\n", "text/csv", 400,
       "/line/2"},
      {"import broken NDJSON line", "POST", "/v1/import",
       R"({"robot":"r1","task":"corridor","state":"START","approach":"tuck","duration":20})"
       "\n{nope\n",
       "application/x-ndjson", 400, "/line/2"},
      {"import NDJSON without robot", "POST", "/v1/import",
       R"({"task":"corridor","state":"START","approach":"tuck","duration":20})"
       "\n",
       "application/x-ndjson", 400, "/line/1/robot"},
      {"import wrong content type", "POST", "/v1/import", "robot,task,state,approach,duration\n",
       "application/json", 415, ""},
      {"import unknown mode", "POST", "/v1/import?mode=maybe",
       "robot,task,state,approach,duration\n", "text/csv", 400, "/query/mode"},
      {"method not allowed", "DELETE", kTask + "/table", "", "", 405, ""},
      {"outcomes with an unknown parameter", "POST", kOut + "?dry_run=1", Ok(), j, 400,
       "/query/dry_run"},
      {"unknown route", "GET", "/v2/everything", "", "", 404, ""},
      // Edge values (docs/api.md, "Limits"): below the 1 microsecond floor, repeated keys, seq out
      // of range.
      {"denormal duration", "POST", kOut,
       R"({"state":"START","approach":"tuck","duration":1e-320})", j, 400, "/duration"},
      {"nanosecond duration", "POST", kOut,
       R"({"state":"START","approach":"tuck","duration":1e-9})", j, 400, "/duration"},
      {"repeated key", "POST", kOut,
       R"({"state":"START","approach":"tuck","duration":-5,"duration":2})", j, 400, "/duration"},
      {"repeated key in a batch", "POST", kOut,
       R"({"outcomes":[)" + Ok() +
           R"(,{"state":"START","state":"X","approach":"tuck","duration":2}]})",
       j, 400, "/outcomes/1/state"},
      {"repeated key in a definition", "PUT", kTask, R"({"profile":"robust","profile":"fast"})", j,
       400, "/profile"},
      {"import CSV seq 1e300", "POST", "/v1/import",
       "robot,task,state,approach,duration,seq\nr1,corridor,START,tuck,20,1e300\n", "text/csv", 400,
       "/line/2/seq"},
      {"import CSV negative seq", "POST", "/v1/import",
       "robot,task,state,approach,duration,seq\nr1,corridor,START,tuck,20,-1\n", "text/csv", 400,
       "/line/2/seq"},
      {"import NDJSON seq 1e300", "POST", "/v1/import",
       R"({"robot":"r1","task":"corridor","state":"START","approach":"tuck","duration":20,"seq":1e300})"
       "\n",
       "application/x-ndjson", 400, "/line/1/seq"},
      {"import NDJSON repeated key", "POST", "/v1/import",
       R"({"robot":"r1","task":"corridor","state":"START","approach":"tuck","duration":-5,"duration":2})"
       "\n",
       "application/x-ndjson", 400, "/line/1/duration"},
  };
}

TEST(BadInputTest, EveryMalformedRequestGetsProblemJsonAndChangesNothing) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "r1", "corridor", 500, 2);
  const std::string table_before = api.Get(kTask + "/table").body;
  const std::string summary_before = api.Get("/v1/summary").body;
  const std::vector<Bad> cases = Cases();
  ASSERT_GE(cases.size(), 40u);
  for (const Bad& c : cases) {
    SCOPED_TRACE(c.name);
    Response r;
    if (c.method == "GET") {
      r = api.Get(c.path);
    } else if (c.method == "POST") {
      r = api.Post(c.path, c.body, c.type);
    } else if (c.method == "PUT") {
      r = api.Put(c.path, c.body, c.type);
    } else {
      r = api.Delete(c.path);
    }
    EXPECT_EQ(r.status, c.status) << r.body.substr(0, 400);
    EXPECT_EQ(r.type, "application/problem+json");
    ASSERT_TRUE(r.json.is_object()) << r.body.substr(0, 200);
    EXPECT_EQ(r.json["status"], r.status);
    EXPECT_TRUE(r.json["title"].is_string());
    EXPECT_FALSE(r.json["detail"].get<std::string>().empty());
    EXPECT_TRUE(r.json["type"].is_string());
    if (!c.pointer.empty()) {
      bool named = false;
      for (const auto& e : r.json["errors"])
        named |= e["pointer"] == c.pointer && !e["message"].get<std::string>().empty();
      EXPECT_TRUE(named) << "no error names " << c.pointer << ": " << r.body.substr(0, 400);
    }
    ASSERT_EQ(api.Get("/healthz").status, 200) << "the daemon went down";
  }
  EXPECT_EQ(api.Get(kTask + "/table").body, table_before);
  EXPECT_EQ(api.Get("/v1/summary").body, summary_before);
}

// The status, title and code of every refusal are a row of the one error table
// (include/a3p/errors.h); 405 names the allowed methods; 204 has no body and no body type.
TEST(BadInputTest, RefusalsFollowTheErrorTable) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  FeedUniformEpisodes(api, "r1", "corridor", 20, 2);
  auto expect_row = [](const Response& r, const HttpError& row) {
    EXPECT_EQ(r.status, row.http);
    EXPECT_EQ(r.json["status"], row.http);
    EXPECT_EQ(r.json["title"], std::string(row.title));
    EXPECT_EQ(r.json["code"], std::string(StatusCodeName(row.code)));
  };
  expect_row(api.Delete(kTask + "/table"), http_errors::kMethodNotAllowed);
  expect_row(api.Get("/v2/everything"), http_errors::kNotFound);
  expect_row(api.Post(kOut, Ok(), "text/plain"), http_errors::kUnsupportedMediaType);
  expect_row(api.Post(kOut, std::string(17 << 20, ' '), "application/json"),
             http_errors::kPayloadTooLarge);
  expect_row(api.Get(kTask + "/decision?state=START"), http_errors::kBadRequest);
  expect_row(api.Get("/v1/robots/r1/tasks/empty/policy?risk=0"), http_errors::kNotFound);

  const httplib::Result not_allowed = api.raw().Delete((kTask + "/table").c_str());
  ASSERT_TRUE(not_allowed);
  EXPECT_EQ(not_allowed->get_header_value("Allow"), "GET");
  const httplib::Result task_not_allowed = api.raw().Post(kTask.c_str(), "{}", "application/json");
  ASSERT_TRUE(task_not_allowed);
  EXPECT_EQ(task_not_allowed->status, 405);
  EXPECT_EQ(task_not_allowed->get_header_value("Allow"), "PUT, GET, DELETE");

  const httplib::Result deleted = api.raw().Delete(kTask.c_str());
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 204);
  EXPECT_TRUE(deleted->body.empty());
  EXPECT_FALSE(deleted->has_header("Content-Type"));
}

// A refusal quotes what it refused: the caller need not guess which value was wrong.
TEST(BadInputTest, ARefusalQuotesTheValueItRefused) {
  TempDir dir;
  Daemon d(dir.Db(), {"--no-request-log"});
  Api api(d.port());
  Response r =
      api.Post("/v1/robots/r/tasks/t/outcomes", R"({"state":"S","approach":"a","duration":-5})");
  ASSERT_EQ(r.status, 400);
  EXPECT_NE(r.json["errors"][0]["message"].get<std::string>().find("(found -5)"), std::string::npos)
      << r.body;
  api.Post("/v1/robots/r/tasks/t/outcomes", R"({"state":"S","approach":"a","duration":5})");
  r = api.Get("/v1/robots/r/tasks/t/decision?state=S&risk=2");
  ASSERT_EQ(r.status, 400);
  EXPECT_NE(r.json["detail"].get<std::string>().find("(found '2')"), std::string::npos) << r.body;
}

}  // namespace
}  // namespace a3p::testing
