// Memory in huge pages (storage/huge_pages.h) and SQLite's page cache in it
// (storage/sqlite_page_cache.h).
#include "storage/huge_pages.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdint>
#include <cstdlib>
#include <vector>

#include "storage/sqlite_page_cache.h"

namespace a3p::storage {
namespace {

TEST(HugePageAllocatorTest, ALargeArrayIsAlignedToAHugePageAndHoldsWhatIsWrittenToIt) {
  std::vector<std::uint64_t, HugePageAllocator<std::uint64_t>> big(3 * (1 << 20) / 8 + 5);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % kHugePage, 0u);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = i * 31;
  // Grown past its capacity: moved to a new mapping, the old one unmapped.
  big.resize(big.size() * 2, 7);
  for (std::size_t i = 0; i < big.size() / 2; ++i) ASSERT_EQ(big[i], i * 31) << i;
  EXPECT_EQ(big.back(), 7u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % kHugePage, 0u);
}

TEST(HugePageAllocatorTest, ASmallArrayIsOrdinaryMemory) {
  std::vector<int, HugePageAllocator<int>> small(100, 3);
  small.push_back(4);
  EXPECT_EQ(small.size(), 101u);
  EXPECT_EQ(small.back(), 4);
  EXPECT_EQ(small.front(), 3);
}

// In a fresh process: the region taken, then a database written; 0 when SQLite's cache pages
// came from the region (its PAGECACHE_USED count), else the step that failed.
int CachePagesFromTheRegion() {
  if (!UseHugePagesForSqliteCache(8).ok()) return 2;
  sqlite3* db = nullptr;
  if (sqlite3_open(":memory:", &db) != SQLITE_OK) return 3;
  if (sqlite3_exec(
          db,
          "CREATE TABLE t(x BLOB); WITH RECURSIVE n(k) AS (SELECT 1 UNION ALL SELECT k + 1 "
          "FROM n WHERE k < 2000) INSERT INTO t SELECT randomblob(500) FROM n",
          nullptr, nullptr, nullptr) != SQLITE_OK) {
    return 4;
  }
  int used = 0;
  int most = 0;
  sqlite3_status(SQLITE_STATUS_PAGECACHE_USED, &used, &most, 0);
  return most > 100 ? 0 : 5;  // 2,000 rows of 500 bytes: some 250 pages
}

// Before the first connection (a fresh process: the death test's "threadsafe" style runs the
// test binary again), SQLite takes the region, and its cache pages come from it.
TEST(SqlitePageCacheDeathTest, BeforeTheFirstConnectionTheCachePagesComeFromTheRegion) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::_Exit(CachePagesFromTheRegion()), ::testing::ExitedWithCode(0), "");
}

// Once a connection was opened, SQLite keeps its own page cache and says so; connections work
// either way.
TEST(SqlitePageCacheTest, AfterTheFirstConnectionItIsRefusedAndSqliteStillWorks) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(":memory:", &db), SQLITE_OK);
  const Status s = UseHugePagesForSqliteCache(8);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_EQ(
      sqlite3_exec(db, "CREATE TABLE t(x); INSERT INTO t VALUES (1)", nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(db);
  EXPECT_TRUE(UseHugePagesForSqliteCache(0).ok());  // none asked for: nothing to refuse
}

}  // namespace
}  // namespace a3p::storage
