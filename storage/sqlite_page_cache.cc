#include "storage/sqlite_page_cache.h"

#include <sqlite3.h>

#include <new>
#include <string>

#include "storage/huge_pages.h"

namespace a3p::storage {

Status UseHugePagesForSqliteCache(std::int64_t mb) {
  if (mb <= 0) return OkStatus();
  int header = 0;
  if (sqlite3_config(SQLITE_CONFIG_PCACHE_HDRSZ, &header) != SQLITE_OK) {
    return FailedPreconditionError("SQLite is initialised already: its page cache stays its own");
  }
  const std::size_t slot = (4096 + static_cast<std::size_t>(header) + 7) / 8 * 8;
  const std::size_t bytes =
      (static_cast<std::size_t>(mb) * (1u << 20) + kHugePage - 1) / kHugePage * kHugePage;
  void* region = nullptr;
  try {
    region = MapHugePages(bytes);  // the process's until it ends: SQLite's from now on
  } catch (const std::bad_alloc&) {
    return ResourceExhaustedError("no " + std::to_string(mb) + " MiB for SQLite's page cache");
  }
  if (sqlite3_config(SQLITE_CONFIG_PAGECACHE, region, static_cast<int>(slot),
                     static_cast<int>(bytes / slot)) != SQLITE_OK) {
    ::munmap(region, bytes);
    return FailedPreconditionError("SQLite is initialised already: its page cache stays its own");
  }
  return OkStatus();
}

}  // namespace a3p::storage
