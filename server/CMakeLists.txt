# a3p::server - the HTTP API (a3pd) on cpp-httplib and nlohmann_json.
# Debian's cpp-httplib is a split build: its implementation is in libcpp-httplib.so, so compile
# with its pkg-config flags or the ABI differs silently.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)

add_library(a3p_server service.cc wire.cc validate.cc csv.cc metrics.cc http_server.cc)
add_library(a3p::server ALIAS a3p_server)
target_link_libraries(a3p_server
  PUBLIC a3p::storage a3p::core PkgConfig::HTTPLIB Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json a3p::warnings)

add_executable(a3pd main.cc)
target_link_libraries(a3pd PRIVATE a3p::server a3p::warnings)

if(A3P_BUILD_TESTS)
  a3p_add_test(server_test SOURCES validate_test.cc wire_test.cc service_test.cc routes_test.cc
               LIBS a3p::server nlohmann_json::nlohmann_json LABELS unit)
  target_compile_definitions(server_test PRIVATE A3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
