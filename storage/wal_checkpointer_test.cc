// WAL checkpoints off the writer (storage/wal_checkpointer.h): the database file takes the
// committed pages without the writer copying them, and a reopen sees every row.
#include "storage/wal_checkpointer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>
#include <vector>

#include "storage/store.h"
#include "storage/test_rows.h"

namespace a3p::storage {
namespace {

namespace fs = std::filesystem;

class WalCheckpointerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("a3p_wal_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "a3p.db").string();
  }

  // The file opened bare, in WAL mode with one table, and a checkpointer on it.
  std::unique_ptr<WalCheckpointer> OpenBare() {
    EXPECT_EQ(sqlite3_open(path_.c_str(), &db_), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(db_, "PRAGMA journal_mode=WAL; CREATE TABLE t(x BLOB)", nullptr, nullptr,
                           nullptr),
              SQLITE_OK);
    auto c = WalCheckpointer::Start(db_);
    EXPECT_TRUE(c.ok()) << c.status().message();
    return c.ok() ? std::move(c).value() : nullptr;
  }
  void TearDown() override {
    if (db_ != nullptr) sqlite3_close(db_);
    fs::remove_all(dir_);
  }

  // Commits `n` rows of a new task in transactions of `per` rows; the task's id.
  static std::int64_t Write(Store& s, int n, int per) {
    auto t = s.EnsureTask("r1", "t", "robust", 1);
    EXPECT_TRUE(t.ok()) << t.status().message();
    std::vector<LogRow> rows;
    for (int i = 0; i < n; ++i) rows.push_back(Row(t->id, 1.0 + i % 7, "id-" + std::to_string(i)));
    for (int i = 0; i < n; i += per) {
      EXPECT_TRUE(s.Begin().ok());
      std::vector<LogRow*> some;
      for (int k = i; k < std::min(n, i + per); ++k) some.push_back(&rows[k]);
      EXPECT_TRUE(s.InsertOutcomes(some).ok());
      EXPECT_TRUE(s.Commit().ok());
    }
    return t->id;
  }

  fs::path dir_;
  std::string path_;
  sqlite3* db_ = nullptr;  // OpenBare's; closed after its checkpointer
};

// Waits at most `seconds` for `done`.
template <class F>
bool Within(double seconds, F done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::yield();
  }
  return true;
}

TEST_F(WalCheckpointerTest, APastDueLogIsCopiedIntoTheFileWhileTheStoreStaysOpen) {
  auto store = OpenStore(path_, {});
  ASSERT_TRUE(store.ok()) << store.status().message();
  const auto before = fs::file_size(path_);
  // 120,000 rows (some 6 MB): past 1,000 pages of log, in one large transaction, then small ones.
  const std::int64_t task = Write(**store, 100'000, 100'000);
  Write(**store, 20'000, 100);
  // The database file grows as the checkpoints copy the log into it, with the store open (its
  // close would checkpoint anyway).
  EXPECT_TRUE(Within(10, [&] { return fs::file_size(path_) > before + (2u << 20); }))
      << "no checkpoint: the file stayed at " << fs::file_size(path_) << " bytes";
  store->reset();
  auto again = OpenStore(path_, {});
  ASSERT_TRUE(again.ok());
  std::int64_t n = 0;
  ASSERT_TRUE((*again)->ScanOutcomes(task, 0, [&](const LogRow&) { return ++n, true; }).ok());
  EXPECT_EQ(n, 120'000);
}

// With a checkpointer, SQLite's own checkpoints are off (its hook replaced): the file can only
// grow by the thread's work, below the bound at which the writer would checkpoint itself.
TEST_F(WalCheckpointerTest, TheThreadAloneCopiesTheLogBelowTheBound) {
  auto c = OpenBare();
  ASSERT_NE(c, nullptr);
  const auto before = fs::file_size(path_);
  // 4,000 pages of log (16 MB), in 40 commits: past kDuePages, far below kMaxPages.
  for (int i = 0; i < 40; ++i) {
    ASSERT_EQ(sqlite3_exec(db_,
                           "BEGIN; WITH RECURSIVE n(k) AS (SELECT 1 UNION ALL SELECT k + 1 FROM n "
                           "WHERE k < 100) INSERT INTO t SELECT randomblob(4000) FROM n; COMMIT",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
  }
  EXPECT_TRUE(Within(10, [&] { return fs::file_size(path_) > before + (8u << 20); }))
      << "the thread copied nothing: the file stayed at " << fs::file_size(path_) << " bytes";
  c.reset();  // the writer's own checkpoints again
}

// Under a stream of small commits the log never starts over, so it stays past kDuePages: a
// checkpoint is due per kDuePages pages written since the last one, not per commit (each one
// syncs both files: a hundred a second stalled the writer's own writes).
TEST_F(WalCheckpointerTest, SmallCommitsCheckpointOncePerDuePagesNotOncePerCommit) {
  auto c = OpenBare();
  ASSERT_NE(c, nullptr);
  // 6,000 commits of one small row: 1-3 pages each, at most 18,000 pages, so at most 18 due.
  constexpr int kCommits = 6000;
  for (int i = 0; i < kCommits; ++i) {
    ASSERT_EQ(
        sqlite3_exec(db_, "INSERT INTO t VALUES (randomblob(100))", nullptr, nullptr, nullptr),
        SQLITE_OK);
  }
  EXPECT_TRUE(Within(10, [&] { return c->checkpoints() >= 1; })) << "no checkpoint ran";
  EXPECT_LE(c->checkpoints(), 3 * kCommits / WalCheckpointer::kDuePages + 4);
  c.reset();
}

TEST_F(WalCheckpointerTest, ADatabaseInMemoryKeepsSqlitesOwn) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(":memory:", &db), SQLITE_OK);
  EXPECT_FALSE(WalCheckpointer::Start(db).ok());
  sqlite3_close(db);
}

}  // namespace
}  // namespace a3p::storage
