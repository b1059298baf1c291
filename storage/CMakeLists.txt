# a3p::storage - the durable log, tasks, snapshots and events, on SQLite.
find_package(SQLite3 REQUIRED)
add_library(a3p_storage store.cc sqlite_store.cc token_store.cc backup.cc database_file.cc)
add_library(a3p::storage ALIAS a3p_storage)
target_include_directories(a3p_storage PUBLIC ${PROJECT_SOURCE_DIR})
# core: the byte codec of the stored blobs (core/bytes.h).
target_link_libraries(a3p_storage PUBLIC a3p::base a3p::core PRIVATE SQLite::SQLite3 a3p::warnings)

if(A3P_BUILD_TESTS)
  a3p_add_test(storage_test SOURCES sqlite_store_test.cc LIBS a3p::storage LABELS unit)
endif()
