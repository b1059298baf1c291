// The service's tests on each storage engine: SQLite in a temporary folder, and a schema of the
// test process's throw-away PostgreSQL (tests/pg_server.h); without one, skipped on a
// developer's machine and a failure in CI (CI=true). The clock is the test's.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "server/service/service.h"
#include "tests/pg_server.h"

namespace a3p::server {

enum class Engine { kSqlite, kPostgres };

inline std::string EngineName(const ::testing::TestParamInfo<Engine>& i) {
  return i.param == Engine::kSqlite ? "sqlite" : "postgres";
}

class EngineTest : public ::testing::TestWithParam<Engine> {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("a3p_service_" + std::to_string(::getpid()) + "_" +
            std::to_string(static_cast<int>(GetParam())));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    if (GetParam() == Engine::kSqlite) {
      db_ = (dir_ / "a3p.db").string();
      return;
    }
    std::string why;
    test::PgServer* pg = test::SharedPgServer(&why);
    if (pg == nullptr && std::getenv("CI") != nullptr) FAIL() << "CI needs PostgreSQL: " << why;
    if (pg == nullptr) GTEST_SKIP() << "no PostgreSQL here: " << why;
    db_ = pg->NewSchema();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A service on the test's database, with `o` and the test's clock.
  std::unique_ptr<Service> Open(ServiceOptions o) {
    o.clock = [this] { return now_ms_; };
    auto store = storage::OpenStore(db_);
    EXPECT_TRUE(store.ok()) << store.status().ToString();
    if (!store.ok()) return nullptr;
    auto s = Service::Open(std::move(store).value(), o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(s).value() : nullptr;
  }

  std::filesystem::path dir_;
  std::string db_;
  std::int64_t now_ms_ = 1'700'000'000'000;
};

}  // namespace a3p::server
