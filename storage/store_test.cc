#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <functional>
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

std::vector<ReportEntry> Keys(std::initializer_list<std::uint64_t> values) {
  std::vector<ReportEntry> out;
  for (std::uint64_t v : values) {
    out.push_back({{v, ~v}, static_cast<std::uint32_t>(v * 7), static_cast<std::uint32_t>(v)});
  }
  return out;
}

std::vector<ReportEntry> StoredKeys(Store& store, std::int64_t task) {
  std::vector<ReportEntry> all;
  EXPECT_TRUE(store
                  .ScanReportKeys(task,
                                  [&](std::span<const ReportEntry> c) {
                                    all.insert(all.end(), c.begin(), c.end());
                                  })
                  .ok());
  return all;
}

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

// A database an a3pd of schema version 3 wrote (64-bit report hashes, a snapshot holding them)
// opens with every outcome kept, each row's key made from its report id, and the derived data
// that held the old hashes gone, so the daemon rebuilds the tasks from their logs.
TEST_F(SqliteStoreTest, MigratesVersion3LogsTo128BitKeysLosingNoOutcome) {
  {
    sqlite3* db;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    for (std::size_t v = 0; v < 3; ++v) {
      ASSERT_EQ(sqlite3_exec(db, std::string(Migrations()[v]).c_str(), nullptr, nullptr, nullptr),
                SQLITE_OK);
    }
    std::string sql =
        "PRAGMA user_version=3; INSERT INTO robots(name) VALUES('r1');"
        "INSERT INTO tasks(robot_id, name, profile, created_ms) VALUES(1, 't', 'robust', 5);"
        "INSERT INTO snapshots VALUES(1, 400, x'00');"
        "INSERT INTO report_hashes(task_id, hashes) VALUES(1, x'0102030405060708');";
    for (int i = 1; i <= 500; ++i) {
      const std::string rid = i % 5 == 0 ? "NULL" : "'id-" + std::to_string(i) + "'";
      sql +=
          "INSERT INTO outcomes(task_id, state, approach, duration, is_end, report_id, "
          "report_hash, received_ms) VALUES(1, 'NAV', 'auto', " +
          std::to_string(i) + ", 0, " + rid + ", " + (i % 5 == 0 ? "NULL" : "42") + ", 7);";
    }
    ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  auto store = OpenSqliteStore(path_);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  int rows = 0, keyed = 0;
  ASSERT_TRUE((*store)
                  ->ScanOutcomes(1, 0,
                                 [&](const LogRow& r) {
                                   ++rows;
                                   EXPECT_EQ(r.duration, rows);
                                   if (r.report_id) {
                                     ++keyed;
                                     EXPECT_EQ(*r.report_id, "id-" + std::to_string(rows));
                                     EXPECT_EQ(r.report_key, KeyOfReportId(*r.report_id));
                                   }
                                   return true;
                                 })
                  .ok());
  EXPECT_EQ(rows, 500);
  EXPECT_EQ(keyed, 400);
  EXPECT_FALSE((*store)->GetSnapshot(1)->has_value());
  EXPECT_TRUE(StoredKeys(**store, 1).empty());
}

// The log keeps report ids unique itself where the engine can afford the index (PostgreSQL): a
// row whose id the task's log holds is left out (id 0), also when a statement repeats one; the
// other rows are appended in order. SQLite appends them all (the memory is the guard there).
TEST_P(StoreTest, AnEngineThatKeepsReportIdsUniqueLeavesRepeatsOut) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  const TaskRecord other = *store->EnsureTask("r2", "t", "robust", 5);
  ASSERT_TRUE(store->Begin().ok());
  LogRow first = Row(t.id, 1.0, "a");
  ASSERT_TRUE(store->InsertOutcome(&first).ok());
  ASSERT_TRUE(store->Commit().ok());
  const bool unique = GetParam() == Engine::kPostgres;
  // 40 rows (one statement of 32, then single ones), with "a" again at 3 and "b" twice.
  std::vector<LogRow> rows;
  for (int i = 0; i < 40; ++i) {
    std::optional<std::string> rid;
    if (i == 3) rid = "a";
    if (i == 5 || i == 9 || i == 35 || i == 36) rid = "b" + std::to_string(i / 30);
    if (i % 4 == 1 && !rid) rid = "k" + std::to_string(i);
    rows.push_back(Row(t.id, 10.0 + i, rid));
  }
  // Another task's "a" is its own: right after the left-out "a" in the same statement (the ids
  // returned are told apart by task), and once more alone at the end.
  LogRow elsewhere = Row(other.id, 99.0, "a"), elsewhere_too = Row(other.id, 98.0, "k1");
  std::vector<LogRow*> ptrs;
  for (LogRow& r : rows) ptrs.push_back(&r);
  ptrs.insert(ptrs.begin() + 4, &elsewhere);
  ptrs.push_back(&elsewhere_too);
  ASSERT_TRUE(store->Begin().ok());
  ASSERT_TRUE(store->InsertOutcomes(ptrs).ok());
  ASSERT_TRUE(store->Commit().ok());
  std::vector<double> want{1.0};
  std::int64_t last = first.id;
  for (int i = 0; i < 40; ++i) {
    const bool repeat = i == 3 || i == 9 || i == 36;
    SCOPED_TRACE(i);
    if (unique && repeat) {
      EXPECT_EQ(rows[static_cast<std::size_t>(i)].id, 0);
      continue;
    }
    EXPECT_GT(rows[static_cast<std::size_t>(i)].id, last);
    last = rows[static_cast<std::size_t>(i)].id;
    want.push_back(10.0 + i);
  }
  EXPECT_GT(elsewhere.id, rows[2].id);
  EXPECT_GT(elsewhere_too.id, 0);
  std::vector<double> got;
  ASSERT_TRUE(store
                  ->ScanOutcomes(t.id, 0,
                                 [&](const LogRow& r) {
                                   got.push_back(r.duration);
                                   return true;
                                 })
                  .ok());
  EXPECT_EQ(got, want);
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
                                     EXPECT_EQ(r.report_key, KeyOfReportId(*r.report_id));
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

// Log compaction drops a task's prefix up to its last row received before the cutoff, no other
// task's rows, and nothing when the transaction rolls back.
TEST_P(StoreTest, DropLogPrefixDropsTheOldPrefixOfOneTaskOnly) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  const TaskRecord u = *store->EnsureTask("r2", "t", "robust", 5);
  ASSERT_TRUE(store->Begin().ok());
  std::vector<LogRow> rows;
  for (int i = 0; i < 60; ++i) {
    rows.push_back(Row(i % 3 ? t.id : u.id, 1.0 + i));
    rows.back().received_ms = i < 40 ? 1000 + i : 5000 + i;  // 40 old rows, then 20 young
  }
  rows[10].received_ms = 9000;  // a clock that stepped back: inside the old prefix, dropped too
  std::vector<LogRow*> ptrs;
  for (LogRow& r : rows) ptrs.push_back(&r);
  ASSERT_TRUE(store->InsertOutcomes(ptrs).ok());
  ASSERT_TRUE(store->Commit().ok());
  const auto ids_of = [&](std::int64_t task) {
    std::vector<std::int64_t> ids;
    EXPECT_TRUE(store
                    ->ScanOutcomes(task, 0,
                                   [&](const LogRow& r) {
                                     ids.push_back(r.id);
                                     return true;
                                   })
                    .ok());
    return ids;
  };
  const std::int64_t last_old = rows[38].id;  // t's last row received before 5000 (39 is u's)
  // Rolled back: nothing goes.
  ASSERT_TRUE(store->Begin().ok());
  EXPECT_EQ(*store->DropLogPrefix(t.id, 0, rows[59].id, 5000), last_old);
  store->Rollback();
  EXPECT_EQ(ids_of(t.id).size(), 40u);
  // Up to a snapshot's position inside the old rows, then past them.
  ASSERT_TRUE(store->Begin().ok());
  EXPECT_EQ(*store->DropLogPrefix(t.id, 0, rows[20].id, 5000), rows[20].id);
  ASSERT_TRUE(store->Commit().ok());
  EXPECT_EQ(ids_of(t.id).front(), rows[22].id);
  ASSERT_TRUE(store->Begin().ok());
  EXPECT_EQ(*store->DropLogPrefix(t.id, rows[20].id, rows[59].id, 5000), last_old);
  EXPECT_EQ(*store->DropLogPrefix(t.id, last_old, rows[59].id, 5000), last_old);  // none left
  ASSERT_TRUE(store->Commit().ok());
  std::vector<std::int64_t> young;
  for (int i = 40; i < 60; ++i) {
    if (i % 3) young.push_back(rows[static_cast<std::size_t>(i)].id);
  }
  EXPECT_EQ(ids_of(t.id), young);
  EXPECT_EQ(ids_of(u.id).size(), 20u);  // the other task's rows stay
  EXPECT_EQ(*store->CountOutcomes(t.id), static_cast<std::int64_t>(young.size()));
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

TEST_P(StoreTest, SnapshotsAndReportKeysRoundTrip) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store->PutSnapshot({t.id, 10, std::string("abc\0def", 7)}, Keys({1, 2, ~0ULL})).ok());
  ASSERT_TRUE(store->PutSnapshot({t.id, 20, "xyz"}, Keys({42})).ok());
  const auto snap = *store->GetSnapshot(t.id);
  ASSERT_TRUE(snap.has_value());
  EXPECT_EQ(snap->upto, 20);
  EXPECT_EQ(snap->data, "xyz");
  EXPECT_EQ(StoredKeys(*store, t.id), Keys({1, 2, ~0ULL, 42}));
  // Replacing them: what a window left, compacted.
  ASSERT_TRUE(store->PutSnapshot({t.id, 30, "uvw"}, Keys({2, 42}), /*replace_keys=*/true).ok());
  EXPECT_EQ(StoredKeys(*store, t.id), Keys({2, 42}));
  ASSERT_TRUE(store->ClearDerived(t.id).ok());
  EXPECT_TRUE(StoredKeys(*store, t.id).empty());
  EXPECT_FALSE(store->GetSnapshot(t.id)->has_value());
}

// A large import's keys (hundreds of thousands) go in rows of 65,536 on SQLite (one on
// PostgreSQL); read back, they are the same entries in the same order, none lost at a row's edge;
// replaced, every one of those rows goes.
TEST_P(StoreTest, ManyReportKeysRoundTripWholeAndAreReplacedWhole) {
  auto store = Open();
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  std::vector<ReportEntry> keys;
  for (std::uint64_t v = 1; v <= 150'001; ++v) {
    keys.push_back({{v, ~v}, static_cast<std::uint32_t>(v * 7), static_cast<std::uint32_t>(v)});
  }
  ASSERT_TRUE(store->PutSnapshot({t.id, 10, "s"}, keys).ok());
  int rows = 0;
  ASSERT_TRUE(store->ScanReportKeys(t.id, [&](std::span<const ReportEntry>) { ++rows; }).ok());
  EXPECT_EQ(rows, GetParam() == Engine::kSqlite ? 3 : 1);
  EXPECT_EQ(StoredKeys(*store, t.id), keys);
  ASSERT_TRUE(store->PutSnapshot({t.id, 20, "s2"}, Keys({9}), /*replace_keys=*/true).ok());
  EXPECT_EQ(StoredKeys(*store, t.id), Keys({9}));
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

// A failure between the two statements of PutSnapshot leaves the previous snapshot and its
// hashes exactly as they were, outside a transaction and inside one (where the transaction's
// other writes stay).
TEST_P(StoreTest, PutSnapshotIsAtomicWhenItsSecondStatementFails) {
  FaultyStore store(Open());
  const TaskRecord t = *store.EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store.PutSnapshot({t.id, 10, "first"}, Keys({1, 2})).ok());
  store.Fail(FaultyStore::Op::kAppendReportKeys, 1);
  EXPECT_EQ(store.PutSnapshot({t.id, 20, "second"}, Keys({3})).code(), StatusCode::kUnavailable);
  EXPECT_EQ((*store.GetSnapshot(t.id))->upto, 10);
  EXPECT_EQ((*store.GetSnapshot(t.id))->data, "first");
  EXPECT_EQ(StoredKeys(store, t.id), (Keys({1, 2})));

  ASSERT_TRUE(store.Begin().ok());
  LogRow r = Row(t.id, 3.0);
  ASSERT_TRUE(store.InsertOutcome(&r).ok());
  store.Fail(FaultyStore::Op::kAppendReportKeys, 1);
  EXPECT_FALSE(store.PutSnapshot({t.id, 30, "third"}, Keys({4})).ok());
  ASSERT_TRUE(store.Commit().ok());
  EXPECT_EQ(*store.CountOutcomes(t.id), 1);
  EXPECT_EQ((*store.GetSnapshot(t.id))->data, "first");
  EXPECT_EQ(StoredKeys(store, t.id), (Keys({1, 2})));

  // With the fault gone, the same call stores both.
  ASSERT_TRUE(store.PutSnapshot({t.id, 20, "second"}, Keys({3})).ok());
  EXPECT_EQ(StoredKeys(store, t.id), (Keys({1, 2, 3})));
}

TEST_P(StoreTest, DeleteTaskAndClearDerivedAreAtomicWhenAStatementFails) {
  FaultyStore store(Open());
  const TaskRecord t = *store.EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store.Begin().ok());
  LogRow r = Row(t.id, 3.0, "rid");
  ASSERT_TRUE(store.InsertOutcome(&r).ok());
  ASSERT_TRUE(store.Commit().ok());
  ASSERT_TRUE(store.PutSnapshot({t.id, r.id, "snap"}, Keys({7})).ok());
  auto intact = [&] {
    EXPECT_EQ(*store.CountOutcomes(t.id), 1);
    EXPECT_EQ(store.Tasks()->size(), 1u);
    EXPECT_TRUE(store.GetSnapshot(t.id)->has_value());
    EXPECT_EQ(StoredKeys(store, t.id), (Keys({7})));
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
    EXPECT_EQ(back[i].report_key, rows[i].report_key);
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

TEST(ReportKeyTest, IsFnv1a128AndPinned) {
  // The FNV specification's test vector for "a", and one pinned: keys are stored with snapshots,
  // so they must never change.
  EXPECT_EQ(KeyOfReportId("a"), (ReportKey{0xd228cb696f1a8cafULL, 0x78912b704e4a8964ULL}));
  EXPECT_EQ(KeyOfReportId("report-1"), (ReportKey{0x1e8c5c8453659bb2ULL, 0x547c487ea1c06e09ULL}));
  EXPECT_NE(KeyOfReportId("ab"), KeyOfReportId("ba"));
}

TEST(ReportKeyTest, FingerprintTellsOutcomesApartButNotTheirTimeOrEnd) {
  LogRow a = Row(1, 2.5, "r");
  LogRow b = a;
  b.at = "2026-01-01T00:00:00Z";
  b.received_ms = 99'000;
  b.end = true;  // marked by an import once it sees the episode's next row
  EXPECT_EQ(OutcomeFingerprint(a), OutcomeFingerprint(b));
  for (auto change : std::vector<std::function<void(LogRow&)>>{
           [](LogRow& r) { r.duration = 2.5000000001; }, [](LogRow& r) { r.state = "NAV2"; },
           [](LogRow& r) { r.approach = std::nullopt; }, [](LogRow& r) { r.approach = "teleop"; },
           [](LogRow& r) { r.episode = "e1"; }, [](LogRow& r) { r.next_state = "DOOR"; }}) {
    LogRow c = a;
    change(c);
    EXPECT_NE(OutcomeFingerprint(a), OutcomeFingerprint(c));
  }
  // Fields end where they end: moving a byte from one to the next is another outcome.
  LogRow d = a, e = a;
  d.state = "NA";
  d.approach = "Vauto";
  EXPECT_NE(OutcomeFingerprint(d), OutcomeFingerprint(e));
}

TEST(ReportKeyTest, EntriesRoundTripAndDamageIsRefused) {
  const std::vector<ReportEntry> in = Keys({0, 1, ~0ULL});
  std::vector<ReportEntry> out;
  const std::string bytes = EncodeReportEntries(in);
  EXPECT_EQ(bytes.size(), 3u * 24);
  ASSERT_TRUE(DecodeReportEntries(bytes, &out));
  EXPECT_EQ(out, in);
  EXPECT_FALSE(DecodeReportEntries(bytes.substr(1), &out));
}

}  // namespace
}  // namespace a3p::storage
