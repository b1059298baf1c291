# a3p::storage - the durable log, tasks, snapshots and events, on SQLite or PostgreSQL.
find_package(SQLite3 REQUIRED)
add_library(a3p_storage store.cc report_key.cc sqlite_store.cc wal_checkpointer.cc token_store.cc backup.cc database_file.cc
            sqlite_page_cache.cc pg_conn.cc pg_commit.cc pg_leases.cc pg_statements.cc fenced_store.cc postgres_store.cc pg_token_store.cc)
add_library(a3p::storage ALIAS a3p_storage)
target_include_directories(a3p_storage PUBLIC ${PROJECT_SOURCE_DIR})
# core: the byte codec of the stored blobs (core/bytes.h).
target_link_libraries(a3p_storage PUBLIC a3p::base a3p::core PRIVATE SQLite::SQLite3 PkgConfig::LIBPQ a3p::warnings)

if(A3P_BUILD_TESTS)
  # On both engines: SQLite, and a throw-away PostgreSQL (a3p_pg_server, tests/pg_server.h).
  a3p_add_test(storage_test SOURCES store_test.cc postgres_store_test.cc pg_lease_test.cc fenced_store_test.cc wal_checkpointer_test.cc huge_pages_test.cc LIBS a3p::storage a3p_pg_server PkgConfig::LIBPQ SQLite::SQLite3
               LABELS unit)
endif()
