# bench/: the paper's reproduction and the speed measurements. Benchmarks are programs that print
# figures, never tests with timed assertions.
add_library(a3p_experiment experiment.cc)
add_library(a3p::experiment ALIAS a3p_experiment)
target_link_libraries(a3p_experiment PUBLIC a3p::core a3p::sim PRIVATE a3p::warnings)

# Child processes started and stopped by their PID, for the tests' daemons and the benches'.
add_library(a3p_child_process child_process.cc)
add_library(a3p::child_process ALIAS a3p_child_process)
target_include_directories(a3p_child_process PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_child_process PRIVATE a3p::warnings)

if(NOT A3P_BUILD_BENCH)
  return()
endif()

add_executable(fidelity fidelity.cc fidelity_checks.cc fidelity_thin.cc fidelity_plot.cc shapes.cc)
target_link_libraries(fidelity PRIVATE a3p::core a3p::experiment nlohmann_json::nlohmann_json
                      CLI11::CLI11 a3p::warnings)

# The fidelity checks are deterministic (seeded), so a quick run is a test; the full run
# (--seeds 20 --coverage-runs 1000, ~30 s) is what docs/learning.md reports.
if(A3P_BUILD_TESTS)
  add_test(NAME Fidelity.quick COMMAND fidelity --quick --out ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(Fidelity.quick PROPERTIES LABELS e2e)
endif()

add_executable(reproduce reproduce.cc)
target_link_libraries(reproduce PRIVATE a3p::experiment nlohmann_json::nlohmann_json CLI11::CLI11
                      a3p::warnings)

find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(core_bench core_bench.cc)
  target_link_libraries(core_bench PRIVATE a3p::experiment benchmark::benchmark a3p::warnings)
endif()

# HTTP figures of a3pd against a minimal cpp-httplib server measured in the same run.
find_package(SQLite3 REQUIRED)
add_executable(minimal_server minimal_server.cc)
target_link_libraries(minimal_server PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
# libpq: the raw-insert baseline of the PostgreSQL figures (pg_baseline.h); a3p::storage for
# IsPostgres, the daemon's own test of a connection string.
add_executable(http_bench http_bench.cc load.cc storage_phases.cc pg_baseline.cc)
target_link_libraries(http_bench PRIVATE a3p::child_process PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      SQLite::SQLite3 PkgConfig::LIBPQ a3p::sim a3p::storage Threads::Threads CLI11::CLI11)
add_dependencies(http_bench a3pd minimal_server)
