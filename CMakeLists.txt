cmake_minimum_required(VERSION 3.25)
project(a3p VERSION 0.1.0 LANGUAGES CXX)

# Options. A3P_WERROR is what CI turns on; locally warnings stay warnings.
option(A3P_WERROR "Treat compiler warnings as errors" OFF)
option(A3P_BUILD_TESTS "Build the GoogleTest suites" ON)
option(A3P_BUILD_BENCH "Build bench/ (reproduction and micro-benchmarks)" ON)
# The web page a3pd serves at / (clients/dashboard): needs Node.js and npm at build time.
option(A3P_DASHBOARD "Build and embed the dashboard (clients/dashboard; needs npm)" ON)
# The repository checks run as tests: clang-format drift, include layering, every option
# combination configuring, and (A3P_CLANG_CHECK) a second, clang build of everything.
option(A3P_UNITY "Build the server's files in batches (faster; see server/CMakeLists.txt)" ON)
option(A3P_CHECKS "Register the repository checks as tests" ON)
option(A3P_CLANG_CHECK "Register the clang build as a test (scripts/test.sh turns it on)" OFF)
option(A3P_CONTAINER_CHECK "Register the container test (scripts/container-test.sh) as a test" OFF)
# Sanitizers for the whole build (scripts/check-clang.sh: address,undefined; scripts/check-tsan.sh:
# thread), and the libFuzzer harnesses of tests/fuzz (clang only).
set(A3P_SANITIZE "" CACHE STRING "-fsanitize= list for every target (empty: none)")
option(A3P_FUZZ "Build the libFuzzer harnesses (tests/fuzz; needs clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Built binaries land in build/bin/ (docs/contract.md §7).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Boost 1.74 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
# The outcome bodies' fast path (server/wire/simd_outcomes.h): Debian 12's simdjson 3.0.
find_package(simdjson 3.0 REQUIRED CONFIG)
find_package(Threads REQUIRED)
find_package(CLI11 2.1 REQUIRED CONFIG)
# TLS for a3pd (server/net/transport.cc) and token hashing: Debian's OpenSSL 3, which cpp-httplib
# is built against already.
find_package(OpenSSL 3 REQUIRED)
# a3pd compresses answers itself with zlib (server/http/browser.h): cpp-httplib's own compression is
# brotli at its slowest setting.
find_package(ZLIB REQUIRED)
# Debian's cpp-httplib is a split build: its implementation is in libcpp-httplib.so, so compile
# with its pkg-config flags or the ABI differs silently. One imported target for every layer.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# libpq (Debian's libpq-dev, PostgreSQL 15): the PostgreSQL store, and the throw-away servers of
# its tests. Its C API, with a thin wrapper of our own (storage/pg_conn.h): a C++ binding would
# add a dependency for the twenty calls a3p makes.
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET GLOBAL libpq>=15)

if(A3P_SANITIZE)
  # Global on purpose: every object must be instrumented alike. Undefined behaviour is fatal.
  add_compile_options(-fsanitize=${A3P_SANITIZE} -fno-omit-frame-pointer)
  if(A3P_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=all)
  endif()
  add_link_options(-fsanitize=${A3P_SANITIZE})
endif()

# Warnings live on an interface target so no global flags are edited.
add_library(a3p_warnings INTERFACE)
target_compile_options(a3p_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion $<$<BOOL:${A3P_WERROR}>:-Werror>)
add_library(a3p::warnings ALIAS a3p_warnings)

# The public face shared by every layer (include/a3p: Status, the error table, the client API).
# Only include/ is exported: each layer target adds the repository root for its own headers,
# and tests/layering_test.sh checks that includes point one way.
add_library(a3p_base INTERFACE)
target_include_directories(a3p_base INTERFACE ${PROJECT_SOURCE_DIR}/include)
add_library(a3p::base ALIAS a3p_base)
# Every program's --version and a3pd's a3p_build_info (include/a3p/version.h).
target_compile_definitions(a3p_base INTERFACE A3P_VERSION="${PROJECT_VERSION}")

if(A3P_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# a3p_add_test(NAME src... LIBS lib...): one GoogleTest binary registered with CTest.
function(a3p_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main a3p::warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}"
                       WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endfunction()

add_subdirectory(core)
add_subdirectory(storage)
add_subdirectory(schemas)
add_subdirectory(server)
add_subdirectory(clients)
# bench/ always: the in-process experiment library it defines is shared with the tests; its
# programs are built with A3P_BUILD_BENCH.
add_subdirectory(bench)
if(A3P_BUILD_TESTS)
  add_subdirectory(tests)
endif()
