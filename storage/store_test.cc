#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>

#include "storage/faulty_store.h"
#include "storage/migrations.h"
#include "storage/store.h"
#include "storage/test_rows.h"
#include "storage/token_store.h"
#include "tests/pg_server.h"

namespace a3p::storage {
namespace {

class SqliteStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("a3p_store_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "a3p.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::string path_;
};

// The contract, on each engine: a SQLite file in a temporary folder, or a new schema of the
// process's throw-away PostgreSQL (tests/pg_server.h).
enum class Engine { kSqlite, kPostgres };

// A database of `engine` for one test, or "" with the reason in *why_not.
std::string TestDatabase(Engine engine, const std::filesystem::path& dir, std::string* why_not) {
  if (engine == Engine::kSqlite) return (dir / "a3p.db").string();
  test::PgServer* pg = test::SharedPgServer(why_not);
  return pg == nullptr ? "" : pg->NewSchema();
}

class StoreTest : public ::testing::TestWithParam<Engine> {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() / ("a3p_store_" + std::to_string(::getpid()) + "_" +
                                                  std::to_string(static_cast<int>(GetParam())));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    std::string why_not;
    db_ = TestDatabase(GetParam(), dir_, &why_not);
    // No PostgreSQL: skipped on a developer's machine without it, a failure in CI (CI=true).
    if (db_.empty() && std::getenv("CI") != nullptr) FAIL() << "CI needs PostgreSQL: " << why_not;
    if (db_.empty()) GTEST_SKIP() << "no PostgreSQL here: " << why_not;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::unique_ptr<Store> Open() {
    auto s = OpenStore(db_);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(s).value() : nullptr;
  }
  std::filesystem::path dir_;
  std::string db_;
};

INSTANTIATE_TEST_SUITE_P(Engines, StoreTest, ::testing::Values(Engine::kSqlite, Engine::kPostgres),
                         [](const ::testing::TestParamInfo<Engine>& i) {
                           return i.param == Engine::kSqlite ? "sqlite" : "postgres";
                         });

TEST_F(SqliteStoreTest, OpenCreatesSchemaAndSetsUserVersion) {
  { ASSERT_TRUE(OpenSqliteStore(path_).ok()); }
  sqlite3* db;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* s;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(s, 0), static_cast<int>(Migrations().size()));
  sqlite3_finalize(s);
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  sqlite3_close(db);
  EXPECT_TRUE(OpenSqliteStore(path_).ok());  // reopening migrates nothing
}

TEST_F(SqliteStoreTest, RefusesDatabaseFromNewerVersion) {
  { ASSERT_TRUE(OpenSqliteStore(path_).ok()); }
  sqlite3* db;
  sqlite3_open(path_.c_str(), &db);
  sqlite3_exec(db, "PRAGMA user_version=99", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  const auto s = OpenSqliteStore(path_);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
}

TEST_P(StoreTest, CommittedRowsAreScannedInLogOrder) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "corridor", "robust", 5);
  EXPECT_EQ(store->EnsureTask("r1", "corridor", "paper", 6)->id, t.id);  // exists: unchanged
  ASSERT_TRUE(store->Begin().ok());
  for (int i = 0; i < 100; ++i) {
    LogRow r = Row(t.id, 1.0 + i,
                   i % 2 ? std::optional<std::string>("id-" + std::to_string(i)) : std::nullopt);
    ASSERT_TRUE(store->InsertOutcome(&r).ok());
  }
  ASSERT_TRUE(store->Commit().ok());
  std::vector<double> seen;
  ASSERT_TRUE(store
                  ->ScanOutcomes(t.id, 0,
                                 [&](const LogRow& r) {
                                   seen.push_back(r.duration);
                                   if (r.report_id) {
                                     EXPECT_EQ(r.report_hash, HashReportId(*r.report_id));
                                   }
                                   return true;
                                 })
                  .ok());
  ASSERT_EQ(seen.size(), 100u);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(seen[static_cast<std::size_t>(i)], 1.0 + i);
  EXPECT_EQ(*store->CountOutcomes(t.id), 100);
}

// Rows appended several to a statement get the ids a scan reads back, in their order.
TEST_P(StoreTest, RowsAppendedTogetherGetTheirOwnIdsInOrder) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "corridor", "robust", 5);
  const TaskRecord u = *store->EnsureTask("r2", "corridor", "robust", 5);
  ASSERT_TRUE(store->Begin().ok());
  LogRow first = Row(u.id, 0.5);
  ASSERT_TRUE(store->InsertOutcome(&first).ok());
  std::vector<LogRow> rows;
  for (int i = 0; i < 70; ++i) {  // two statements' worth and a rest, of two tasks
    rows.push_back(
        Row(i % 5 ? t.id : u.id, 1.0 + i,
            i % 3 ? std::optional<std::string>("id-" + std::to_string(i)) : std::nullopt));
  }
  std::vector<LogRow*> ptrs;
  for (LogRow& r : rows) ptrs.push_back(&r);
  ASSERT_TRUE(store->InsertOutcomes(ptrs).ok());
  ASSERT_TRUE(store->Commit().ok());
  std::map<std::int64_t, double> by_id;  // what the log holds
  for (const TaskRecord& task : {t, u}) {
    ASSERT_TRUE(store
                    ->ScanOutcomes(task.id, 0,
                                   [&](const LogRow& r) {
                                     by_id[r.id] = r.duration;
                                     return true;
                                   })
                    .ok());
  }
  ASSERT_EQ(by_id.size(), 71u);
  std::int64_t before = first.id;  // ascending in their order (SQLite: consecutive too)
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_GT(rows[i].id, before) << i;
    before = rows[i].id;
    EXPECT_EQ(by_id[rows[i].id], rows[i].duration) << i;
  }
}

TEST_P(StoreTest, RolledBackRowsAreNotStored) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store->Begin().ok());
  LogRow r = Row(t.id, 3.0);
  ASSERT_TRUE(store->InsertOutcome(&r).ok());
  store->Rollback();
  EXPECT_EQ(*store->CountOutcomes(t.id), 0);
}

TEST_P(StoreTest, FaultyStoreFailsCommitAndStoresNothing) {
  FaultyStore store(Open());
  const TaskRecord t = *store.EnsureTask("r1", "t", "robust", 5);
  store.FailCommits(1);
  ASSERT_TRUE(store.Begin().ok());
  LogRow r = Row(t.id, 3.0);
  ASSERT_TRUE(store.InsertOutcome(&r).ok());
  EXPECT_EQ(store.Commit().code(), StatusCode::kUnavailable);
  EXPECT_EQ(*store.CountOutcomes(t.id), 0);
  ASSERT_TRUE(store.Begin().ok());
  ASSERT_TRUE(store.InsertOutcome(&r).ok());
  EXPECT_TRUE(store.Commit().ok());
  EXPECT_EQ(*store.CountOutcomes(t.id), 1);
}

TEST_P(StoreTest, SnapshotsAndReportHashesRoundTrip) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  const std::vector<std::uint64_t> a{1, 2, 0xffffffffffffffffULL}, b{42};
  ASSERT_TRUE(store->PutSnapshot({t.id, 10, std::string("abc\0def", 7)}, a).ok());
  ASSERT_TRUE(store->PutSnapshot({t.id, 20, "xyz"}, b).ok());
  const auto snap = *store->GetSnapshot(t.id);
  ASSERT_TRUE(snap.has_value());
  EXPECT_EQ(snap->upto, 20);
  EXPECT_EQ(snap->data, "xyz");
  std::vector<std::uint64_t> all;
  ASSERT_TRUE(store
                  ->ScanReportHashes(t.id,
                                     [&](std::span<const std::uint64_t> c) {
                                       all.insert(all.end(), c.begin(), c.end());
                                     })
                  .ok());
  EXPECT_EQ(all, (std::vector<std::uint64_t>{1, 2, 0xffffffffffffffffULL, 42}));
  ASSERT_TRUE(store->ClearDerived(t.id).ok());
  EXPECT_FALSE(store->GetSnapshot(t.id)->has_value());
}

TEST_P(StoreTest, DeleteTaskDropsItsLog) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store->Begin().ok());
  LogRow r = Row(t.id, 3.0);
  ASSERT_TRUE(store->InsertOutcome(&r).ok());
  ASSERT_TRUE(store->Commit().ok());
  ASSERT_TRUE(store->DeleteTask(t.id).ok());
  EXPECT_EQ(*store->CountOutcomes(t.id), 0);
  EXPECT_TRUE(store->Tasks()->empty());
}

std::vector<std::uint64_t> Hashes(Store& store, std::int64_t task) {
  std::vector<std::uint64_t> all;
  EXPECT_TRUE(store
                  .ScanReportHashes(task,
                                    [&](std::span<const std::uint64_t> c) {
                                      all.insert(all.end(), c.begin(), c.end());
                                    })
                  .ok());
  return all;
}

// A failure between the two statements of PutSnapshot leaves the previous snapshot and its
// hashes exactly as they were, outside a transaction and inside one (where the transaction's
// other writes stay).
TEST_P(StoreTest, PutSnapshotIsAtomicWhenItsSecondStatementFails) {
  FaultyStore store(Open());
  const TaskRecord t = *store.EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store.PutSnapshot({t.id, 10, "first"}, std::vector<std::uint64_t>{1, 2}).ok());
  store.Fail(FaultyStore::Op::kAppendReportHashes, 1);
  EXPECT_EQ(store.PutSnapshot({t.id, 20, "second"}, std::vector<std::uint64_t>{3}).code(),
            StatusCode::kUnavailable);
  EXPECT_EQ((*store.GetSnapshot(t.id))->upto, 10);
  EXPECT_EQ((*store.GetSnapshot(t.id))->data, "first");
  EXPECT_EQ(Hashes(store, t.id), (std::vector<std::uint64_t>{1, 2}));

  ASSERT_TRUE(store.Begin().ok());
  LogRow r = Row(t.id, 3.0);
  ASSERT_TRUE(store.InsertOutcome(&r).ok());
  store.Fail(FaultyStore::Op::kAppendReportHashes, 1);
  EXPECT_FALSE(store.PutSnapshot({t.id, 30, "third"}, std::vector<std::uint64_t>{4}).ok());
  ASSERT_TRUE(store.Commit().ok());
  EXPECT_EQ(*store.CountOutcomes(t.id), 1);
  EXPECT_EQ((*store.GetSnapshot(t.id))->data, "first");
  EXPECT_EQ(Hashes(store, t.id), (std::vector<std::uint64_t>{1, 2}));

  // With the fault gone, the same call stores both.
  ASSERT_TRUE(store.PutSnapshot({t.id, 20, "second"}, std::vector<std::uint64_t>{3}).ok());
  EXPECT_EQ(Hashes(store, t.id), (std::vector<std::uint64_t>{1, 2, 3}));
}

TEST_P(StoreTest, DeleteTaskAndClearDerivedAreAtomicWhenAStatementFails) {
  FaultyStore store(Open());
  const TaskRecord t = *store.EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store.Begin().ok());
  LogRow r = Row(t.id, 3.0, "rid");
  ASSERT_TRUE(store.InsertOutcome(&r).ok());
  ASSERT_TRUE(store.Commit().ok());
  ASSERT_TRUE(store.PutSnapshot({t.id, r.id, "snap"}, std::vector<std::uint64_t>{7}).ok());
  auto intact = [&] {
    EXPECT_EQ(*store.CountOutcomes(t.id), 1);
    EXPECT_EQ(store.Tasks()->size(), 1u);
    EXPECT_TRUE(store.GetSnapshot(t.id)->has_value());
    EXPECT_EQ(Hashes(store, t.id), (std::vector<std::uint64_t>{7}));
  };
  // DeleteTask is five statements, ClearDerived three: fail each one in turn, after the ones
  // before it succeeded.
  for (int after = 0; after < 5; ++after) {
    SCOPED_TRACE("DeleteTask, statement " + std::to_string(after + 1));
    store.Fail(FaultyStore::Op::kDeleteRows, 1, after);
    EXPECT_FALSE(store.DeleteTask(t.id).ok());
    intact();
  }
  for (int after = 0; after < 3; ++after) {
    SCOPED_TRACE("ClearDerived, statement " + std::to_string(after + 1));
    store.Fail(FaultyStore::Op::kDeleteRows, 1, after);
    EXPECT_FALSE(store.ClearDerived(t.id).ok());
    intact();
  }
  ASSERT_TRUE(store.DeleteTask(t.id).ok());
  EXPECT_TRUE(store.Tasks()->empty());
}

TEST_P(StoreTest, CommittedRowsAndTasksSurviveReopening) {
  std::int64_t task = 0;
  {
    auto store = Open();
    const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
    task = t.id;
    ASSERT_TRUE(store->SetTaskDefinition(t.id, "paper", std::string(R"({"states":[]})")).ok());
    ASSERT_TRUE(store->Begin().ok());
    LogRow r = Row(t.id, 2.5, "rid-1");
    ASSERT_TRUE(store->InsertOutcome(&r).ok());
    ASSERT_TRUE(store->Commit().ok());
  }
  auto store = Open();
  const auto tasks = *store->Tasks();
  ASSERT_EQ(tasks.size(), 1u);
  EXPECT_EQ(tasks[0].id, task);
  EXPECT_EQ(tasks[0].profile, "paper");
  EXPECT_EQ(tasks[0].definition, std::optional<std::string>(R"({"states":[]})"));
  EXPECT_EQ(*store->CountOutcomes(task), 1);
}

// What is stored is read back bit for bit: doubles at their extremes, text beyond ASCII,
// absent fields absent, blobs with NUL bytes.
TEST_P(StoreTest, ValuesRoundTripExactly) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("robot-ü", "Tür ☃", "robust", -7);
  EXPECT_EQ(store->EnsureTask("robot-ü", "Tür ☃", "robust", 1)->created_ms, -7);
  const std::vector<double> ds{0.1 + 0.2, 1e-300, 1.7976931348623157e308, 4.9e-324, 123456.789};
  ASSERT_TRUE(store->Begin().ok());
  std::vector<LogRow> rows;
  for (double d : ds) rows.push_back(Row(t.id, d, "id-" + std::to_string(rows.size())));
  rows[1].approach.reset();
  rows[2].episode = "ep-1";
  rows[2].next_state = "DOOR";
  rows[2].end = true;
  rows[3].at = "2026-12-20T10:00:00.5Z";
  rows[4].received_ms = 1796000000123;
  rows[4].state = "ÉTAT \"quoted\" 'single'";
  for (LogRow& r : rows) ASSERT_TRUE(store->InsertOutcome(&r).ok());
  ASSERT_TRUE(store->Commit().ok());
  std::vector<LogRow> back;
  ASSERT_TRUE(store
                  ->ScanOutcomes(t.id, 0,
                                 [&](const LogRow& r) {
                                   back.push_back(r);
                                   return true;
                                 })
                  .ok());
  ASSERT_EQ(back.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(back[i].id, rows[i].id);
    EXPECT_EQ(back[i].duration, rows[i].duration);
    EXPECT_EQ(back[i].state, rows[i].state);
    EXPECT_EQ(back[i].approach, rows[i].approach);
    EXPECT_EQ(back[i].episode, rows[i].episode);
    EXPECT_EQ(back[i].next_state, rows[i].next_state);
    EXPECT_EQ(back[i].end, rows[i].end);
    EXPECT_EQ(back[i].report_id, rows[i].report_id);
    EXPECT_EQ(back[i].report_hash, rows[i].report_hash);
    EXPECT_EQ(back[i].at, rows[i].at);
    EXPECT_EQ(back[i].received_ms, rows[i].received_ms);
  }
  // A scan from the middle, and one stopped early.
  int n = 0;
  ASSERT_TRUE(store->ScanOutcomes(t.id, rows[1].id, [&](const LogRow&) { return ++n < 2; }).ok());
  EXPECT_EQ(n, 2);
  const std::string detail("a\0b\xff", 4);
  const EventRecord e{t.id, rows[0].id, 99, "mode", "NAV", "auto", 0.25, 3, detail};
  ASSERT_TRUE(store->InsertEvents(std::vector<EventRecord>{e, e}).ok());
  const auto events = *store->Events(t.id, 10);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].detail, detail);
  EXPECT_EQ(events[1].mean, 0.25);
  EXPECT_EQ(store->Events(t.id, 1)->size(), 1u);
  ASSERT_TRUE(store->DeleteEventsAfter(t.id, -1).ok());
  EXPECT_TRUE(store->Events(t.id, 10)->empty());
}

TEST_P(StoreTest, TokensAreStoredListedAndRevokedOnce) {
  ASSERT_NE(Open(), nullptr);  // migrates
  auto tokens = TokenStore::Open(db_);
  ASSERT_TRUE(tokens.ok()) << tokens.status().ToString();
  TokenStore& ts = **tokens;
  ASSERT_TRUE(ts.Insert({"abc", "h1", "admin", "first", 10, std::nullopt}).ok());
  ASSERT_TRUE(ts.Insert({"def", "h2", "robot:r1", "second", 20, std::nullopt}).ok());
  EXPECT_EQ(ts.Insert({"abc", "h3", "reader", "same id", 30, std::nullopt}).code(),
            StatusCode::kAlreadyExists);
  EXPECT_EQ(ts.Insert({"ghi", "h2", "reader", "same hash", 30, std::nullopt}).code(),
            StatusCode::kAlreadyExists);
  ASSERT_TRUE(ts.Revoke("abc", 100).ok());
  ASSERT_TRUE(ts.Revoke("abc", 200).ok());
  EXPECT_EQ(ts.Revoke("nope", 100).code(), StatusCode::kNotFound);
  const auto all = *ts.All();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, "abc");
  EXPECT_EQ(all[0].revoked_ms, std::optional<std::int64_t>(100));
  EXPECT_EQ(all[1].role, "robot:r1");
  EXPECT_FALSE(all[1].revoked_ms.has_value());
}

TEST(DatabaseKindTest, ConnectionStringsArePostgresAndPathsSqlite) {
  EXPECT_TRUE(IsPostgres("postgresql://u@h/db"));
  EXPECT_TRUE(IsPostgres("postgres://h"));
  EXPECT_TRUE(IsPostgres("host=h1,h2 dbname=a3p target_session_attrs=read-write"));
  EXPECT_FALSE(IsPostgres("/var/lib/a3p/a3p.db"));
  EXPECT_FALSE(IsPostgres("a3p.db"));
  EXPECT_FALSE(IsPostgres("/data/a=b/a3p.db"));
  EXPECT_FALSE(IsPostgres("./x=y.db"));
  EXPECT_TRUE(IsPostgres("dbname = a3p"));
  EXPECT_EQ(DescribeDatabase("a3p.db"), "a3p.db");
}

TEST(HashReportIdTest, IsStableAndSpreads) {
  EXPECT_EQ(HashReportId("a"), HashReportId("a"));
  EXPECT_NE(HashReportId("a"), HashReportId("b"));
  // Pinned: the hashes are stored in snapshots, so they must never change.
  EXPECT_EQ(HashReportId("report-1"), 0xaf930cfb2e55578bULL);
}

}  // namespace
}  // namespace a3p::storage
