#include <gtest/gtest.h>
#include <sqlite3.h>

#include <unistd.h>

#include <filesystem>
#include <map>

#include "storage/faulty_store.h"
#include "storage/migrations.h"
#include "storage/store.h"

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

LogRow Row(std::int64_t task, double d, std::optional<std::string> rid = std::nullopt) {
  LogRow r;
  r.task_id = task;
  r.state = "NAV";
  r.approach = "auto";
  r.duration = d;
  r.report_id = rid;
  if (rid) r.report_hash = HashReportId(*rid);
  r.received_ms = 1;
  return r;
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

TEST_F(SqliteStoreTest, CommittedRowsAreScannedInLogOrder) {
  auto store = std::move(*OpenSqliteStore(path_));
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
TEST_F(SqliteStoreTest, RowsAppendedTogetherGetTheirOwnIdsInOrder) {
  auto store = std::move(*OpenSqliteStore(path_));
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
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].id, first.id + 1 + static_cast<std::int64_t>(i));
    EXPECT_EQ(by_id[rows[i].id], rows[i].duration) << i;
  }
}

TEST_F(SqliteStoreTest, RolledBackRowsAreNotStored) {
  auto store = std::move(*OpenSqliteStore(path_));
  const TaskRecord t = *store->EnsureTask("r1", "t", "robust", 5);
  ASSERT_TRUE(store->Begin().ok());
  LogRow r = Row(t.id, 3.0);
  ASSERT_TRUE(store->InsertOutcome(&r).ok());
  store->Rollback();
  EXPECT_EQ(*store->CountOutcomes(t.id), 0);
}

TEST_F(SqliteStoreTest, FaultyStoreFailsCommitAndStoresNothing) {
  FaultyStore store(std::move(*OpenSqliteStore(path_)));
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

TEST_F(SqliteStoreTest, SnapshotsAndReportHashesRoundTrip) {
  auto store = std::move(*OpenSqliteStore(path_));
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

TEST_F(SqliteStoreTest, DeleteTaskDropsItsLog) {
  auto store = std::move(*OpenSqliteStore(path_));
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
TEST_F(SqliteStoreTest, PutSnapshotIsAtomicWhenItsSecondStatementFails) {
  FaultyStore store(std::move(*OpenSqliteStore(path_)));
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

TEST_F(SqliteStoreTest, DeleteTaskAndClearDerivedAreAtomicWhenAStatementFails) {
  FaultyStore store(std::move(*OpenSqliteStore(path_)));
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

TEST(HashReportIdTest, IsStableAndSpreads) {
  EXPECT_EQ(HashReportId("a"), HashReportId("a"));
  EXPECT_NE(HashReportId("a"), HashReportId("b"));
  // Pinned: the hashes are stored in snapshots, so they must never change.
  EXPECT_EQ(HashReportId("report-1"), 0xaf930cfb2e55578bULL);
}

}  // namespace
}  // namespace a3p::storage
