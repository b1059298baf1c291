// Tokens and roles (docs/ops.md, "Securing a3pd"): a robot token reaches its own robot's tasks
// only, a reader only reads, a revoked token is refused at once, no secret is ever logged or
// listed; a3pd refuses to serve beyond loopback with no token; TLS with a certificate made here by
// openssl.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tests/daemon.h"

namespace a3p::testing {
namespace {

using nlohmann::json;

const std::string kAdmin = "test-admin-token-0123456789abcdefghijklmnop";

class AuthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream(dir_.path() / "admin.token") << kAdmin << "\n";
    d_ = std::make_unique<Daemon>(
        db_,
        std::vector<std::string>{"--admin-token-file", (dir_.path() / "admin.token").string()});
  }
  // A client that sends `token` (none when empty).
  Api As(const std::string& token) {
    Api api(d_->port());
    if (!token.empty()) api.raw().set_bearer_token_auth(token);
    return api;
  }
  std::string Make(const std::string& role) {
    Api admin = As(kAdmin);
    const Response r = admin.Post("/v1/tokens", json{{"role", role}, {"name", "t"}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    secrets_.push_back(r.json.value("token", ""));
    return secrets_.back();
  }
  std::string Log() const {
    std::ifstream in(d_->log_path());
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  TempDir dir_;
  std::string db_ = dir_.Db();
  std::unique_ptr<Daemon> d_;
  std::vector<std::string> secrets_;
};

const std::string kOutcome = R"({"state":"S","approach":"a","duration":3})";

TEST_F(AuthTest, EachRoleReachesWhatItMayAndNoMore) {
  const std::string r1 = Make("robot:r1"), r2 = Make("robot:r2"), reader = Make("reader");
  {
    Api none = As("");
    const Response r = none.Post("/v1/robots/r1/tasks/t/outcomes", kOutcome);
    EXPECT_EQ(r.status, 401);
    EXPECT_EQ(r.type, "application/problem+json");
    EXPECT_EQ(none.raw().Get("/v1/robots/r1/tasks/t/table")->get_header_value("WWW-Authenticate"),
              "Bearer realm=\"a3p\"");
    EXPECT_EQ(none.Get("/healthz").status, 200) << "probes need no token";
    EXPECT_EQ(As("a3p_not-a-token").Get("/v1/summary").status, 401);
  }
  Api robot1 = As(r1);
  EXPECT_EQ(robot1.Post("/v1/robots/r1/tasks/t/outcomes", kOutcome).status, 200);
  EXPECT_EQ(robot1.Get("/v1/robots/r1/tasks/t/table").status, 200);
  EXPECT_EQ(robot1.Get("/v1/robots/r1/tasks").status, 200);
  EXPECT_EQ(As(r2).Post("/v1/robots/r2/tasks/t/outcomes", kOutcome).status, 200);
  // Another robot's tasks, fleet views and tokens are out of a robot token's reach.
  EXPECT_EQ(robot1.Post("/v1/robots/r2/tasks/t/outcomes", kOutcome).status, 403);
  EXPECT_EQ(robot1.Get("/v1/robots/r2/tasks/t/table").status, 403);
  EXPECT_EQ(robot1.Delete("/v1/robots/r2/tasks/t").status, 403);
  EXPECT_EQ(robot1.Put("/v1/robots/r2/tasks/t", "{}").status, 403);
  EXPECT_EQ(robot1.Get("/v1/summary").status, 403);
  EXPECT_EQ(robot1.Get("/v1/tokens").status, 403);
  // Imports: rows of its own robot only; a row of another refuses the whole import.
  const std::string head = "robot,task,state,approach,duration\n";
  EXPECT_EQ(robot1.Post("/v1/import", head + "r1,t,S,a,4\n", "text/csv").status, 200);
  const Response mixed = robot1.Post("/v1/import", head + "r1,t,S,a,5\nr2,t,S,a,5\n", "text/csv");
  EXPECT_EQ(mixed.status, 403) << mixed.body;
  // The reader reads everything and writes nothing.
  Api rd = As(reader);
  EXPECT_EQ(rd.Get("/v1/robots/r2/tasks/t/table").status, 200);
  EXPECT_EQ(rd.Get("/v1/summary").status, 200);
  EXPECT_EQ(rd.Get("/metrics").status, 200);
  EXPECT_EQ(rd.Post("/v1/robots/r1/tasks/t/outcomes", kOutcome).status, 403);
  EXPECT_EQ(rd.Post("/v1/import", head + "r1,t,S,a,5\n", "text/csv").status, 403);
  EXPECT_EQ(rd.Delete("/v1/robots/r1/tasks/t").status, 403);
  EXPECT_EQ(rd.Post("/v1/tokens", R"({"role":"admin"})").status, 403);
  // r1 holds its two outcomes only: the refused import stored nothing.
  const Response table = As(kAdmin).Get("/v1/robots/r1/tasks/t/table");
  EXPECT_EQ(table.json["outcomes"], 2) << table.body;
}

TEST_F(AuthTest, ARevokedTokenIsRefusedAtOnceAndNoSecretIsEverShown) {
  const std::string r1 = Make("robot:r1");
  Api robot1 = As(r1);
  EXPECT_EQ(robot1.Post("/v1/robots/r1/tasks/t/outcomes", kOutcome).status, 200);
  Api admin = As(kAdmin);
  const Response list = admin.Get("/v1/tokens");
  ASSERT_EQ(list.status, 200);
  std::string id;
  for (const auto& t : list.json["tokens"]) {
    EXPECT_FALSE(t.contains("token")) << "a listing shows a secret";
    if (t["role"] == "robot:r1") id = t["id"];
  }
  ASSERT_FALSE(id.empty()) << list.body;
  EXPECT_EQ(admin.Delete("/v1/tokens/" + id).status, 204);
  EXPECT_EQ(robot1.Post("/v1/robots/r1/tasks/t/outcomes", kOutcome).status, 401);
  EXPECT_EQ(admin.Delete("/v1/tokens/ffffffffffff").status, 404);
  // Kept over a restart: still revoked, the admin token still good.
  d_->Stop();
  d_->Start();
  EXPECT_EQ(As(r1).Get("/v1/robots/r1/tasks/t/table").status, 401);
  EXPECT_EQ(As(kAdmin).Get("/v1/robots/r1/tasks/t/table").status, 200);
  d_->Stop();
  const std::string log = Log();
  EXPECT_FALSE(log.empty());
  for (const std::string& s : secrets_) EXPECT_EQ(log.find(s), std::string::npos) << "logged";
  EXPECT_EQ(log.find(kAdmin), std::string::npos) << "the admin token was logged";
}

TEST(AuthStartTest, NoTokenBeyondLoopbackRefusesToStart) {
  TempDir dir;
  const std::string cmd = std::string(A3P_DAEMON_PATH) + " --listen 0.0.0.0:0 --db " +
                          (dir.path() / "a3p.db").string() + " > " + (dir.path() / "out").string() +
                          " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_NE(rc, 0);
  std::ifstream in(dir.path() / "out");
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_NE(s.str().find("--insecure-no-auth"), std::string::npos) << s.str();
  EXPECT_EQ(s.str().find("listening"), std::string::npos) << s.str();
}

TEST(TlsTest, ServesHttpsWithACertificateTheClientVerifies) {
  TempDir dir;
  const std::string cert = (dir.path() / "cert.pem").string(),
                    key = (dir.path() / "key.pem").string();
  const std::string make =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=127.0.0.1 "
      "-addext subjectAltName=IP:127.0.0.1 -keyout " +
      key + " -out " + cert + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(make.c_str()), 0) << "openssl could not make a certificate";
  Daemon d(dir.Db(), {"--tls-cert", cert, "--tls-key", key});
  httplib::SSLClient verified("127.0.0.1", d.port());
  verified.set_ca_cert_path(cert.c_str());
  verified.enable_server_certificate_verification(true);
  auto ok = verified.Post("/v1/robots/r1/tasks/t/outcomes", kOutcome, "application/json");
  ASSERT_TRUE(ok) << httplib::to_string(ok.error());
  EXPECT_EQ(ok->status, 200) << ok->body;
  EXPECT_EQ(verified.Get("/healthz")->status, 200);
  // A client that trusts other CAs refuses the daemon; plain HTTP gets no answer.
  httplib::SSLClient strict("127.0.0.1", d.port());
  strict.set_ca_cert_path("/nonexistent-ca.pem");
  strict.enable_server_certificate_verification(true);
  EXPECT_FALSE(strict.Get("/healthz"));
  httplib::Client plain("127.0.0.1", d.port());
  plain.set_read_timeout(3, 0);
  auto p = plain.Get("/healthz");
  EXPECT_TRUE(!p || p->status != 200);
}

// An open loopback daemon takes no token until one exists; the first must be an admin's, or it
// would lock out every admin route (token list, summary, backup) until a restart.
TEST(AuthFirstTokenTest, TheFirstTokenOfAnOpenDaemonMustBeAnAdminsAndNamesMayHaveSpaces) {
  TempDir dir;
  Daemon d(dir.Db());
  Api api(d.port());
  Response r =
      api.Post("/v1/tokens", json{{"role", "robot:pr2"}, {"name", "pr2 in the lab"}}.dump());
  ASSERT_EQ(r.status, 409) << r.body;
  EXPECT_NE(r.body.find("a3p token create --role admin"), std::string::npos) << r.body;
  EXPECT_EQ(api.Get("/v1/summary").status, 200) << "still open: nothing was made";
  r = api.Post("/v1/tokens", json{{"role", "admin"}, {"name", "ops desk"}}.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string admin = r.json["token"];
  api.raw().set_bearer_token_auth(admin);
  r = api.Post("/v1/tokens", json{{"role", "robot:pr2"}, {"name", "pr2 in the lab"}}.dump());
  EXPECT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.json["name"], "pr2 in the lab");
}

}  // namespace
}  // namespace a3p::testing
