// SQLite's page cache in huge pages: one region, shared by the process's connections, from which
// SQLite takes their cache pages (SQLITE_CONFIG_PAGECACHE); once it is nearly used up, the caches
// reuse their own pages rather than grow, so it is their budget in all. A large
// import fills a connection's whole cache (StoreOptions::cache_mb) with fresh pages; in 4 KiB
// pages that was a fault per page (~10 µs each on the 2-core VM of docs/ops.md, "Performance"),
// in huge pages it is one per 2 MiB. The cost: SQLite threads its free list through the whole
// region when it starts, so the region is resident from then on, as a database's buffer pool is.
#pragma once

#include <cstdint>

#include "a3p/status.h"

namespace a3p::storage {

// Gives SQLite a region of `mb` MiB for 4 KiB database pages (the default page size; a larger
// page goes to malloc), each with SQLite's header beside it: somewhat fewer than mb * 256. Must
// come before the process opens its first SQLite connection; after, SQLite refuses it
// (FailedPrecondition) and keeps its own allocation, which works as well.
Status UseHugePagesForSqliteCache(std::int64_t mb);

}  // namespace a3p::storage
