// Memory in huge pages (storage/huge_pages.h) and SQLite's page cache in it
// (storage/sqlite_page_cache.h).
#include "storage/huge_pages.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdint>
#include <vector>

#include "storage/sqlite_page_cache.h"

namespace a3p::storage {
namespace {

TEST(HugePageAllocatorTest, ALargeArrayIsAlignedToAHugePageAndHoldsWhatIsWrittenToIt) {
  std::vector<std::uint64_t, HugePageAllocator<std::uint64_t>> big(3 * (1 << 20) / 8 + 5);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % kHugePage, 0u);
  for (std::size_t i = 0; i < big.size(); ++i) EXPECT_EQ(big[i], 0u) << i;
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
