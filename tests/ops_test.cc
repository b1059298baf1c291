// What an operator leans on (docs/ops.md, "Deploying"): settings from flags, the environment and
// a config file in that order, refused with the variable named; a database that cannot be
// opened said why and what to do; one daemon per database; `a3p backup` under write load gives
// a copy holding every outcome acknowledged before it, a prefix of the log, and `a3pd --restore`
// serves it with tables equal to a rebuild; backups are for admins only; `a3p health` follows
// the address a3pd wrote.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using Clock = std::chrono::steady_clock;
const std::string kDaemon = A3P_DAEMON_PATH;
const std::string kCli = A3P_CLI_PATH;

class OpsTest : public ::testing::Test {
 protected:
  TempDir dir;
  std::string Path(const std::string& name) const { return (dir.path() / name).string(); }
  std::string File(const std::string& name, const std::string& text) {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  // a3pd with `args`, stopped after `seconds` when it serves: its first line and its errors.
  Ran RunDaemon(const std::string& env, const std::string& args, double seconds = 0.5) {
    return Sh("cd " + dir.path().string() + " && " + env + " timeout -s TERM " +
                  std::to_string(seconds) + " " + kDaemon + " --no-request-log " + args,
              dir);
  }
};

// report_id -> log id, of every outcome in a database file.
std::map<std::string, std::int64_t> LoggedIds(const std::string& db) {
  std::map<std::string, std::int64_t> ids;
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, "SELECT report_id, id FROM outcomes", -1, &s, nullptr),
            SQLITE_OK);
  while (sqlite3_step(s) == SQLITE_ROW) {
    ids[reinterpret_cast<const char*>(sqlite3_column_text(s, 0))] = sqlite3_column_int64(s, 1);
  }
  sqlite3_finalize(s);
  sqlite3_close(h);
  return ids;
}

TEST_F(OpsTest, SettingsComeFromFlagsThenTheEnvironmentThenTheConfigFile) {
  const std::string config = File("a3pd.json", R"({"listen": "127.0.0.3:0", "threads": 2})");
  // Each source alone, then each over the next.
  Ran r = RunDaemon("", "--db a.db --config " + config);
  EXPECT_EQ(r.out.rfind("listening on 127.0.0.3:", 0), 0u) << r.out << r.err;
  r = RunDaemon("A3P_LISTEN=127.0.0.2:0 A3P_CONFIG=" + config, "--db a.db");
  EXPECT_EQ(r.out.rfind("listening on 127.0.0.2:", 0), 0u) << "environment over config file\n"
                                                           << r.out << r.err;
  r = RunDaemon("A3P_LISTEN=127.0.0.2:0", "--db a.db --config " + config + " --listen 127.0.0.4:0");
  EXPECT_EQ(r.out.rfind("listening on 127.0.0.4:", 0), 0u) << "flag over environment\n"
                                                           << r.out << r.err;
  r = RunDaemon("A3P_DB=" + Path("env.db"), "--listen 127.0.0.1:0");
  EXPECT_EQ(r.out.rfind("listening on", 0), 0u) << r.err;
  EXPECT_TRUE(std::filesystem::exists(Path("env.db")));

  // Refusals name the setting, and the variable that gave it.
  r = RunDaemon("A3P_THREADS=many", "--db a.db --listen 127.0.0.1:0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--threads: must be a number > 0, got 'many'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("came from the environment: A3P_THREADS=many"), std::string::npos) << r.err;
  r = RunDaemon("A3P_DURABILITY=sometimes", "--db a.db --listen 127.0.0.1:0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("A3P_DURABILITY=sometimes"), std::string::npos) << r.err;
  r = RunDaemon("", "--db a.db --config " + File("bad.json", R"({"threads": 0})"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/threads must be a positive integer"), std::string::npos) << r.err;
  r = RunDaemon("", "--db a.db --config " + File("typo.json", R"({"thread": 4})"));
  EXPECT_NE(r.err.find("/thread is not a known setting"), std::string::npos) << r.err;
  r = RunDaemon("A3P_TOKEN_FILE=reader", "--db a.db --listen 127.0.0.1:0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--token-file takes ROLE=FILE"), std::string::npos) << r.err;
  r = RunDaemon("A3P_TOKEN_FILE=boss=" + File("t", std::string(40, 'x')),
                "--db a.db --listen 127.0.0.1:0");
  EXPECT_NE(r.err.find("the role must be admin, reader or robot:ID"), std::string::npos) << r.err;
  r = RunDaemon("A3P_TLS_CERT=" + Path("none.pem") + " A3P_TLS_KEY=" + Path("none.pem"),
                "--db a.db --listen 127.0.0.1:0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--tls-cert " + Path("none.pem") + ": No such file"), std::string::npos)
      << r.err;

  // Every option is documented with its variable in docs/ops.md's one table.
  r = Sh(kDaemon + " --help", dir);
  std::ifstream ops(std::string(A3P_SOURCE_DIR) + "/docs/ops.md");
  const std::string doc((std::istreambuf_iterator<char>(ops)), std::istreambuf_iterator<char>());
  int options = 0;
  for (std::size_t at = 0; (at = r.out.find("(Env:", at)) != std::string::npos; ++options) {
    const std::size_t end = r.out.find(')', at);
    const std::string env = r.out.substr(at + 5, end - at - 5);
    EXPECT_NE(doc.find("`" + env + "`"), std::string::npos) << env << " is not in docs/ops.md";
    at = end;
  }
  EXPECT_GE(options, 28) << r.out;
}

// A start that fails for a flag's sake says why and leaves no new database file behind.
TEST_F(OpsTest, AStartThatFailsLeavesNoNewDatabaseAndSaysWhyItCannotListen) {
  Ran r = RunDaemon("", "--listen 127.0.0.1:0 --db " + Path("a.db") + " --admin-token-file " +
                            File("short.token", "tooshort\n"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("at least 32 characters"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(Path("a.db"))) << "a failed start made a database";
  Daemon taken(Path("first.db"));
  r = RunDaemon("", "--listen 127.0.0.1:" + std::to_string(taken.port()) + " --db " + Path("b.db"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("Address already in use"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("another a3pd, or another program, listens there"), std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(Path("b.db"))) << "a failed start made a database";
  EXPECT_FALSE(std::filesystem::exists(Path("b.db-wal")));
}

TEST_F(OpsTest, ADatabaseThatCannotBeOpenedIsExplained) {
  Ran r = RunDaemon("", "--listen 127.0.0.1:0 --db " + Path("missing/a3p.db"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the folder " + Path("missing") + " does not exist: create it"),
            std::string::npos)
      << r.err;

  r = RunDaemon("", "--listen 127.0.0.1:0 --db " + File("notes.db", "these are notes, not SQLite"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("is not an a3p database"), std::string::npos) << r.err;
  std::ifstream kept(Path("notes.db"));
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(kept), {}), "these are notes, not SQLite");

  // A folder a3pd's user cannot write: as root, run it as nobody (root writes anywhere).
  std::filesystem::create_directories(Path("locked"));
  std::filesystem::permissions(Path("locked"), std::filesystem::perms(0755));
  std::filesystem::permissions(dir.path(), std::filesystem::perms(0755));
  const std::string as_other =
      ::geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups " : "";
  if (::geteuid() != 0) std::filesystem::permissions(Path("locked"), std::filesystem::perms(0555));
  r = Sh(as_other + kDaemon + " --listen 127.0.0.1:0 --db " + Path("locked/a3p.db"), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("permission denied: a3pd (uid "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cannot create " + Path("locked/a3p.db") + " in " + Path("locked") +
                       " (owner uid "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("chown"), std::string::npos) << r.err;

  // A read-only and a full file system, in a mount namespace of their own (needs root).
  const std::string mnt = Path("mnt");
  std::filesystem::create_directories(mnt);
  auto in_mount = [&](const std::string& mount_options, const std::string& then) {
    return Sh("unshare -m sh -c 'mount -t tmpfs -o " + mount_options + " tmpfs " + mnt + " && " +
                  then + "'",
              dir);
  };
  if (in_mount("size=64k", "true").code != 0) {
    GTEST_SKIP() << "no mount namespace here (not root): the read-only and full cases are not run";
  }
  r = in_mount("ro,size=64k", kDaemon + " --listen 127.0.0.1:0 --db " + mnt + "/a3p.db");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(mnt + " is on a read-only file system"), std::string::npos) << r.err;
  r = in_mount("size=64k", "dd if=/dev/zero of=" + mnt + "/fill bs=4k 2>/dev/null; " + kDaemon +
                               " --listen 127.0.0.1:0 --db " + mnt + "/a3p.db");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the file system of " + mnt + " is full"), std::string::npos) << r.err;
}

TEST_F(OpsTest, OneDaemonPerDatabase) {
  // What a daemon killed while copying left behind goes at the next start.
  File("a3p.db.backup-1234", "half a copy");
  File("a3p.db.restoring", "half a restore");
  Daemon first(Path("a3p.db"));
  EXPECT_FALSE(std::filesystem::exists(Path("a3p.db.backup-1234")));
  EXPECT_FALSE(std::filesystem::exists(Path("a3p.db.restoring")));
  const Ran second = RunDaemon("", "--listen 127.0.0.1:0 --db " + Path("a3p.db"));
  EXPECT_EQ(second.code, 2);
  EXPECT_NE(second.err.find("is in use by another a3pd"), std::string::npos) << second.err;
  EXPECT_EQ(Api(first.port()).Get("/readyz").status, 200);
}

TEST_F(OpsTest, ABackupUnderWriteLoadRestoresEveryAcknowledgedOutcome) {
  Daemon live(Path("live.db"), {"--no-request-log", "--snapshot-every", "500"});
  // Writers: robot w<t>, batches of 10 outcomes with report ids, each batch's send and
  // acknowledgement times kept.
  constexpr int kWriters = 3, kMaxBatches = 600;
  struct Batch {
    std::vector<std::string> ids;
    Clock::time_point sent, acked;
  };
  std::vector<std::vector<Batch>> done(kWriters);
  std::atomic<bool> stop{false};
  std::atomic<int> batches{0};
  std::vector<std::thread> writers;
  for (int w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w] {
      Api api(live.port());
      for (int b = 0; b < kMaxBatches && !stop; ++b) {
        nlohmann::json list = nlohmann::json::array();
        Batch batch;
        for (int i = 0; i < 10; ++i) {
          const std::string id = "w" + std::to_string(w) + "-" + std::to_string(b * 10 + i);
          batch.ids.push_back(id);
          list.push_back({{"state", "S" + std::to_string(i % 3)},
                          {"approach", i % 2 == 0 ? "auto" : "tele"},
                          {"duration", 1.0 + 0.37 * ((b * 7 + i * 3) % 11)},
                          {"report_id", id}});
        }
        batch.sent = Clock::now();
        const Response r = api.Post("/v1/robots/w" + std::to_string(w) + "/tasks/t/outcomes",
                                    nlohmann::json{{"outcomes", list}}.dump());
        if (r.status != 200) continue;  // not acknowledged: may or may not be in
        batch.acked = Clock::now();
        done[w].push_back(std::move(batch));
        ++batches;
      }
    });
  }
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (batches < 150 && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const Clock::time_point before = Clock::now();
  const Ran backup = Sh(kCli + " --server " + live.url() + " backup --out " + Path("copy.db"), dir);
  const Clock::time_point after = Clock::now();
  const int during = batches;
  while (batches < during + 100 && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  stop = true;
  for (std::thread& t : writers) t.join();
  ASSERT_EQ(backup.code, 0) << backup.err;
  EXPECT_NE(backup.out.find("backed up "), std::string::npos) << backup.out;
  EXPECT_EQ(live.Stop(), 0);

  // Every outcome acknowledged before the backup began is in it; none sent after it ended is.
  const std::map<std::string, std::int64_t> copy = LoggedIds(Path("copy.db"));
  const std::map<std::string, std::int64_t> all = LoggedIds(Path("live.db"));
  int acked_before = 0, sent_after = 0;
  for (const auto& writer : done) {
    for (const Batch& b : writer) {
      for (const std::string& id : b.ids) {
        if (b.acked < before) {
          ++acked_before;
          EXPECT_TRUE(copy.count(id)) << id << " was acknowledged before the backup";
        }
        if (b.sent > after) {
          ++sent_after;
          EXPECT_FALSE(copy.count(id)) << id << " was sent after the backup";
        }
      }
    }
  }
  EXPECT_GE(acked_before, 1000);
  EXPECT_GE(sent_after, 500) << "the writers went on after the backup";
  // The copy is the log up to one commit: a prefix of the live log.
  std::int64_t last = 0;
  for (const auto& [id, log_id] : copy) last = std::max(last, log_id);
  std::size_t prefix = 0;
  for (const auto& [id, log_id] : all) {
    if (log_id > last) continue;
    ++prefix;
    EXPECT_EQ(copy.count(id) ? copy.at(id) : -1, log_id) << id;
  }
  EXPECT_EQ(prefix, copy.size());
  EXPECT_NE(backup.out.find("log ids up to " + std::to_string(last)), std::string::npos)
      << backup.out;

  // Restored, the tables are the log's: the same as a rebuild of them.
  Ran restore = Sh(kDaemon + " --restore " + Path("copy.db") + " --db " + Path("restored.db"), dir);
  ASSERT_EQ(restore.code, 0) << restore.err;
  EXPECT_NE(restore.out.find(std::to_string(copy.size()) + " steps of 3 tasks"), std::string::npos)
      << restore.out;
  auto tables = [&](const std::vector<std::string>& extra) {
    Daemon d(Path("restored.db"), extra);
    Api api(d.port());
    std::vector<nlohmann::json> out;
    std::int64_t outcomes = 0;
    for (int w = 0; w < kWriters; ++w) {
      Response r = api.Get("/v1/robots/w" + std::to_string(w) + "/tasks/t/table");
      EXPECT_EQ(r.status, 200) << r.body;
      outcomes += r.json.value("outcomes", 0);
      out.push_back(r.json);
    }
    EXPECT_EQ(outcomes, static_cast<std::int64_t>(copy.size()));
    EXPECT_EQ(d.Stop(), 0);
    return out;
  };
  const std::vector<nlohmann::json> restored = tables({});
  EXPECT_EQ(restored, tables({"--rebuild"}));

  // A restore never overwrites, and refuses what is not a backup.
  restore = Sh(kDaemon + " --restore " + Path("copy.db") + " --db " + Path("restored.db"), dir);
  EXPECT_EQ(restore.code, 2);
  EXPECT_NE(restore.err.find("a restore never overwrites a database"), std::string::npos)
      << restore.err;
  restore = Sh(
      kDaemon + " --restore " + File("junk", std::string(5000, 'j')) + " --db " + Path("other.db"),
      dir);
  EXPECT_EQ(restore.code, 2);
  EXPECT_NE(restore.err.find("is not an SQLite database"), std::string::npos) << restore.err;
  EXPECT_FALSE(std::filesystem::exists(Path("other.db")));
  // Nor does a backup.
  Daemon again(Path("restored.db"));
  const Ran twice = Sh(kCli + " --server " + again.url() + " backup --out " + Path("copy.db"), dir);
  EXPECT_EQ(twice.code, 6);
  EXPECT_NE(twice.err.find("will not write " + Path("copy.db") + ": it exists"), std::string::npos)
      << twice.err;
}

// A token file whose secret is stored already keeps the stored role: a3pd says so at start
// instead of leaving the operator to find a reader token that is in fact an admin's.
TEST_F(OpsTest, ASecretAdoptedAgainWithAnotherRoleIsWarnedOf) {
  const std::string secret = File("one.token", "a3p_" + std::string(40, 's') + "\n");
  {
    Daemon d(Path("a3p.db"), {"--admin-token-file", secret, "--no-request-log"});
    EXPECT_EQ(d.Stop(), 0);
  }
  Daemon d(Path("a3p.db"), {"--token-file", "reader=" + secret, "--no-request-log"});
  EXPECT_EQ(d.Stop(), 0);
  std::ifstream log(Path("a3p.db") + ".log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("is stored already as admin"), std::string::npos) << text;
  EXPECT_NE(text.find("not reader"), std::string::npos) << text;
}

TEST_F(OpsTest, BackupsAreForAdminsAndHealthFollowsTheWrittenAddress) {
  const std::string admin = File("admin.token", "a3p_" + std::string(40, 'a') + "\n");
  const std::string reader = File("reader.token", "a3p_" + std::string(40, 'r') + "\n");
  Daemon d(Path("a3p.db"), {"--admin-token-file", admin, "--token-file", "reader=" + reader,
                            "--address-file", Path("a3pd.url")});
  const std::string cli = kCli + " --server " + d.url() + " ";
  // Refused with the daemon's own problem (not "HTTP 403"), in text and with --json.
  Ran r = Sh(cli + "backup --out " + Path("b0.db"), dir);
  EXPECT_EQ(r.code, 4) << "no token: refused";
  EXPECT_NE(r.err.find("unauthenticated: this route needs a token"), std::string::npos) << r.err;
  r = Sh(cli + "--token a3p_" + std::string(40, 'r') + " backup --out " + Path("b1.db"), dir);
  EXPECT_EQ(r.code, 4) << "a reader: refused";
  EXPECT_NE(r.err.find("a reader token may not GET /v1/backup"), std::string::npos) << r.err;
  r = Sh(cli + "--json --token a3p_" + std::string(40, 'r') + " backup --out " + Path("b1.db"),
         dir);
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.out.find("\"status\":403"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("Failed"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(Path("b1.db")));
  EXPECT_FALSE(std::filesystem::exists(Path("b1.db.part")));
  r = Sh(cli + "--token a3p_" + std::string(40, 'a') + " backup --out " + Path("b2.db"), dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("backed up 0 steps"), std::string::npos) << r.out;

  // The probe reads the address a3pd wrote; with no daemon there it fails.
  std::ifstream url_file(Path("a3pd.url"));
  std::string url;
  std::getline(url_file, url);
  EXPECT_EQ(url, d.url());
  r = Sh("A3P_ADDRESS_FILE=" + Path("a3pd.url") + " " + kCli + " health", dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "ready: " + d.url() + "\n");
  // Every command finds the daemon there when --server is not given (docker exec a3pd a3p ...).
  r = Sh("A3P_ADDRESS_FILE=" + Path("a3pd.url") + " A3P_TOKEN=a3p_" + std::string(40, 'r') + " " +
             kCli + " summary",
         dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("0 robots, 0 tasks"), std::string::npos) << r.out;
  EXPECT_EQ(d.Stop(), 0);
  EXPECT_FALSE(std::filesystem::exists(Path("a3pd.url"))) << "removed at a clean stop";
  r = Sh("A3P_LISTEN=127.0.0.1:" + std::to_string(d.port()) + " " + kCli + " health --timeout 1",
         dir);
  EXPECT_EQ(r.code, 3) << r.out << r.err;

  // --wait keeps asking: for its whole budget when nothing answers, until ready when a3pd comes.
  const auto asked = std::chrono::steady_clock::now();
  r = Sh(kCli + " --server " + d.url() + " health --timeout 1 --wait 1", dir);
  EXPECT_EQ(r.code, 3) << r.out << r.err;
  EXPECT_GE(std::chrono::steady_clock::now() - asked, std::chrono::seconds(1));
  Ran waited;
  std::thread waiter(
      [&] { waited = Sh(kCli + " --server " + d.url() + " health --wait 60", dir); });
  d.Restart();
  waiter.join();
  EXPECT_EQ(waited.code, 0) << waited.err;
  EXPECT_EQ(waited.out, "ready: " + d.url() + "\n");
}

}  // namespace
}  // namespace a3p::testing
