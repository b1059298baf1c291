// The a3p CLI as people and scripts lean on it: usage errors that say what was typed, help per
// command, --version everywhere, every import error listed, exit codes that tell a refused
// request from an unreachable daemon from an unreadable file from a partial import, the formats
// found from the file, stdin, and the commands of the whole API; --json errors as problem+json
// on stdout.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/daemon.h"

namespace a3p::testing {
namespace {

const std::string kCli = A3P_CLI_PATH;

class CliTest : public ::testing::Test {
 protected:
  TempDir dir;
  std::string File(const std::string& name, const std::string& text) {
    const std::string path = (dir.path() / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
};

TEST_F(CliTest, UsageErrorsHelpAndVersion) {
  Ran r = Sh(kCli + " frobnicate", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("needs"), std::string::npos) << r.err;
  r = Sh(kCli + " token frob", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command 'frob' (commands: create, list, revoke"), std::string::npos)
      << r.err;
  r = Sh(kCli + " table --robot r --task t extra", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("extra"), std::string::npos) << r.err;
  r = Sh(kCli + " decision --robot r --task t --state S --risk=2", dir);
  EXPECT_EQ(r.code, 2) << "--flag=value is read, and its range checked";
  EXPECT_NE(r.err.find("risk"), std::string::npos) << r.err;

  // Help per command: the command's own options, not the global usage.
  r = Sh(kCli + " import --help", dir);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--format"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("risk-curve"), std::string::npos) << r.out;
  r = Sh(kCli + " --help", dir);
  EXPECT_NE(r.out.find("7 import done, rows left out"), std::string::npos) << r.out;
  r = Sh(std::string(A3P_CORRIDOR_PATH) + " --help", dir);
  EXPECT_NE(r.out.find("--reproduce"), std::string::npos);

  for (const std::string& program :
       {kCli, std::string(A3P_CORRIDOR_PATH), std::string(A3P_DAEMON_PATH)}) {
    r = Sh(program + " --version", dir);
    EXPECT_EQ(r.code, 0) << program;
    EXPECT_NE(r.out.find(" 0."), std::string::npos) << program << ": " << r.out << r.err;
  }
}

TEST_F(CliTest, AnUnreachableDaemonIsNamedAndItsExitCodeIsItsOwn) {
  const std::string cli = kCli + " --server http://127.0.0.1:1";
  Ran r = Sh(cli + " robots", dir);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("http://127.0.0.1:1"), std::string::npos) << r.err;
  r = Sh(cli + " --json summary", dir);
  EXPECT_EQ(r.code, 3);
  const nlohmann::json p = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(p.is_object()) << "--json: the problem on stdout: " << r.out;
  EXPECT_EQ(p["code"], "unavailable");
  // A missing local file is not a refused request.
  r = Sh(cli + " import " + (dir.path() / "missing.csv").string(), dir);
  EXPECT_EQ(r.code, 6) << r.err;
  EXPECT_NE(r.err.find("missing.csv: no such file"), std::string::npos) << r.err;
  r = Sh(cli + " import " + dir.path().string(), dir);
  EXPECT_EQ(r.code, 6) << r.err;
  EXPECT_NE(r.err.find("is a directory"), std::string::npos) << r.err;
}

TEST_F(CliTest, ImportsListEveryErrorFindTheirFormatAndReadStdin) {
  Daemon d(dir.Db());
  const std::string cli = kCli + " --server " + d.url();
  std::string bad = "robot,task,state,approach,duration\n";
  for (int i = 0; i < 6; ++i) bad += "r,t,S,a,-" + std::to_string(i + 1) + "\n";
  bad += "r,t,S,a,2\n";
  const std::string bad_csv = File("bad.csv", bad);
  // Strict: refused, and each of the six bad lines said.
  Ran r = Sh(cli + " import " + bad_csv, dir);
  EXPECT_EQ(r.code, 4);
  for (int line = 2; line <= 7; ++line) {
    EXPECT_NE(r.err.find("/line/" + std::to_string(line) + "/duration"), std::string::npos)
        << line << "\n"
        << r.err;
  }
  r = Sh(cli + " --json import " + bad_csv, dir);
  EXPECT_EQ(r.code, 4);
  EXPECT_EQ(nlohmann::json::parse(r.out)["errors"].size(), 6u) << r.out;
  // Skip: the good row in, the six listed, and an exit code that says rows were left out.
  r = Sh(cli + " import --mode skip " + bad_csv, dir);
  EXPECT_EQ(r.code, 7) << r.out << r.err;
  EXPECT_NE(r.out.find("7 rows read: 1 step stored, 0 already known, 6 rejected"),
            std::string::npos)
      << r.out;
  for (int line = 2; line <= 7; ++line) {
    EXPECT_NE(r.out.find("line " + std::to_string(line) + " duration"), std::string::npos) << r.out;
  }

  // Excel's CSV (a byte order mark, CRLF), NDJSON named .json, NDJSON without an extension,
  // stdin, and --format over the extension.
  const std::string row = R"({"robot":"r","task":"u","state":"S","approach":"a","duration":)";
  const std::string cases[][2] = {
      {File("excel.csv", "\xEF\xBB\xBFrobot,task,state,approach,duration\r\nr,u,S,a,1\r\n"), ""},
      {File("log.json", row + "2}\n"), ""},
      {File("log", row + "3}\n"), ""},
      {"- < " + File("stdin.ndjson", row + "4}\n"), ""},
      {File("rows.txt", "robot,task,state,approach,duration\nr,u,S,a,5\n"), " --format csv"},
  };
  for (const auto& [file, flags] : cases) {
    r = Sh(cli + " import" + flags + " " + file, dir);
    EXPECT_EQ(r.code, 0) << file << ": " << r.out << r.err;
    EXPECT_NE(r.out.find("1 step stored"), std::string::npos) << file << ": " << r.out;
  }
  r = Sh(cli + " --json table --robot r --task u", dir);
  EXPECT_EQ(nlohmann::json::parse(r.out)["outcomes"], 5);
}

TEST_F(CliTest, EveryPartOfTheApiHasACommand) {
  Daemon d(dir.Db());
  const std::string cli = kCli + " --server " + d.url();
  const std::string task = " --robot pr2 --task pick";
  const std::string definition = File(
      "pick.json",
      R"({"profile":"paper","start":"PICK","states":[{"state":"PICK","approaches":["auto","tele"],"terminal":true}]})");
  Ran r = Sh(cli + " task put" + task + " --file " + definition, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("stored pr2/pick (paper)"), std::string::npos) << r.out;
  r = Sh(cli + " report" + task + " --state PICK --approach auto --duration 12.5 --report-id p-1",
         dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("1 accepted, 0 duplicates"), std::string::npos) << r.out;
  r = Sh(cli + " report" + task + " --state PICK --approach auto --duration 12.5 --report-id p-1",
         dir);
  EXPECT_NE(r.out.find("0 accepted, 1 duplicates"), std::string::npos) << r.out;
  // One duration: no interval, said with the reason; at r = 0 the figures are the model's.
  r = Sh(cli + " decision" + task + " --state PICK --risk 0", dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("[no interval: PICK: 1 duration, no spread seen yet]"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("[extrapolated: the model's tail beyond the longest seen, 12.50 s]"),
            std::string::npos)
      << r.out;
  r = Sh(cli + " explore" + task + " --state PICK", dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.starts_with("in PICK: auto (greedy ") ||
              r.out.starts_with("in PICK: tele (greedy "))
      << r.out;
  // The exploration rule draws at random: the untried approach comes up within a few tries.
  bool untried = false;
  for (int i = 0; i < 50 && !untried; ++i) {
    r = Sh(cli + " decision" + task + " --state PICK --risk 1 --explore", dir);
    ASSERT_EQ(r.code, 0) << r.err;
    untried = r.out.find("tele (explored), untried: no figures yet") != std::string::npos;
  }
  EXPECT_TRUE(untried) << r.out;
  r = Sh(cli + " task get" + task, dir);
  EXPECT_NE(r.out.find("\"start\": \"PICK\""), std::string::npos) << r.out;
  r = Sh(cli + " history" + task, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("pr2/pick: 1 outcomes"), std::string::npos) << r.out;
  r = Sh(cli + " robots", dir);
  EXPECT_NE(r.out.find("pr2"), std::string::npos) << r.out;
  // Listings follow their pages: two tasks, one per page, both printed.
  ASSERT_EQ(
      Sh(cli + " report --robot pr2 --task place --state P --approach a --duration 3", dir).code,
      0);
  r = Sh(cli + " summary --limit 1", dir);
  EXPECT_NE(r.out.find("1 robots, 2 tasks, 2 outcomes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pick"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("place"), std::string::npos) << r.out;
  r = Sh(cli + " task delete" + task, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  // Refusals: exit 4; with --json the daemon's problem on stdout, nothing on stderr.
  r = Sh(cli + " --json task get" + task, dir);
  EXPECT_EQ(r.code, 4);
  EXPECT_EQ(nlohmann::json::parse(r.out, nullptr, false).value("status", 0), 404) << r.out;
  EXPECT_EQ(r.err, "");
  r = Sh(cli + " report" + task + " --state PICK --approach auto --duration 1e-9", dir);
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("/outcomes/0/duration"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace a3p::testing
