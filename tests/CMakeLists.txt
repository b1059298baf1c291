# Cross-layer tests: the paper's experiment end to end, in process.
a3p_add_test(corridor_test SOURCES corridor_test.cc domains_test.cc LIBS a3p::experiment LABELS e2e)

# Integration tests: the real a3pd on a temporary database and a free port, over HTTP. Every
# response they receive is validated against schemas/ by tests/schema/validate.mjs (Ajv).
# A throw-away PostgreSQL 15 per test process (storage and daemon tests on that engine), and a
# proxy that cuts a connection at a chosen point.
add_library(a3p_pg_server STATIC pg_server.cc cut_proxy.cc)
target_include_directories(a3p_pg_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_pg_server PUBLIC PkgConfig::LIBPQ PRIVATE a3p::warnings)

add_library(a3p_daemon_harness STATIC daemon.cc)
target_link_libraries(a3p_daemon_harness PUBLIC PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      GTest::gtest a3p::base a3p::sim PRIVATE a3p::child_process a3p_pg_server
                      a3p::warnings)
target_compile_definitions(a3p_daemon_harness PUBLIC A3P_DAEMON_PATH="$<TARGET_FILE:a3pd>"
                           A3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(a3p_daemon_harness a3pd)
a3p_add_test(daemon_test SOURCES api_test.cc bad_input_test.cc durability_test.cc import_test.cc
             real_logs_test.cc race_test.cc transport_test.cc auth_test.cc
             bounded_work_test.cc metrics_test.cc dashboard_api_test.cc
             postgres_fault_test.cc cluster_nodes_test.cc
             LIBS a3p_daemon_harness a3p_pg_server ZLIB::ZLIB LABELS integration)
# The whole daemon suite again on PostgreSQL (tests/pg_server.h; TempDir::Db): the same answers,
# statuses and problems on both engines. (The fault test and the cluster's nodes run on
# PostgreSQL in either list.)
gtest_discover_tests(daemon_test TEST_PREFIX "postgres/"
                     TEST_FILTER "*-PostgresFaultTest.*:ClusterNodesTest.*"
                     DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     PROPERTIES LABELS "integration;postgres" ENVIRONMENT "A3P_TEST_ENGINE=postgres")
add_test(NAME SchemaTest.OpenApiOperationsHaveTheirSchemas
         COMMAND node ${PROJECT_SOURCE_DIR}/tests/schema/validate.mjs --check-spec)
set_tests_properties(SchemaTest.OpenApiOperationsHaveTheirSchemas PROPERTIES LABELS unit)

find_package(SQLite3 REQUIRED)  # ops_test reads the backups it makes
a3p_add_test(clients_test SOURCES clients_test.cc cli_test.cc ops_test.cc
             LIBS a3p_daemon_harness a3p::client a3p::experiment SQLite::SQLite3 LABELS e2e)
target_compile_definitions(clients_test PRIVATE A3P_CORRIDOR_PATH="$<TARGET_FILE:a3p-corridor>"
                           A3P_CLI_PATH="$<TARGET_FILE:a3p>")
add_dependencies(clients_test a3p-corridor a3p)
# The clients and the CLI against a3pd on PostgreSQL too (OpsTest is about SQLite files: not).
gtest_discover_tests(clients_test TEST_PREFIX "postgres/" TEST_FILTER "ClientsTest.*:CliTest.*"
                     DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     PROPERTIES LABELS "e2e;postgres" ENVIRONMENT "A3P_TEST_ENGINE=postgres")
if(TARGET reproduce)  # A3P_BUILD_BENCH
  target_compile_definitions(clients_test PRIVATE A3P_REPRODUCE_PATH="$<TARGET_FILE:reproduce>")
  add_dependencies(clients_test reproduce)
endif()

# The description as redocly, spectral, openapi-typescript + tsc and prism use it, over real
# traffic (scripts/check-api.sh).
add_test(NAME Api.thirdPartyTools COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-api.sh)
set_tests_properties(Api.thirdPartyTools PROPERTIES LABELS e2e
                     ENVIRONMENT "A3P_BUILD_DIR=${CMAKE_BINARY_DIR}")

# The dashboard in Debian's chromium (scripts/check-dashboard.sh).
if(A3P_DASHBOARD)
  add_test(NAME Dashboard.browser COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-dashboard.sh)
  set_tests_properties(Dashboard.browser PROPERTIES LABELS e2e
                       ENVIRONMENT "A3P_BUILD_DIR=${CMAKE_BINARY_DIR}")
endif()

# Three a3pd nodes and an edge on a replicated PostgreSQL while their machines fail under load:
# scripts/cluster-test.sh brings etcd and two Patroni-managed nodes up (scripts/cluster.sh) and
# runs cluster_test against them; alone, since its fault timings are the figures it prints (docs/ops.md, "Running a
# cluster"). Exit 77: skipped (Patroni or etcd missing outside CI).
add_executable(cluster_test cluster_fault_test.cc cluster_harness.cc)
target_link_libraries(cluster_test PRIVATE a3p_daemon_harness a3p::child_process PkgConfig::LIBPQ
                      GTest::gtest GTest::gtest_main a3p::warnings)
set_target_properties(cluster_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME Cluster.failover
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/cluster-test.sh $<TARGET_FILE:cluster_test>)
set_tests_properties(Cluster.failover PROPERTIES LABELS "integration;postgres" RUN_SERIAL TRUE
                     TIMEOUT 900 SKIP_RETURN_CODE 77)

# The alert rules, the Prometheus config and the Grafana board (scripts/check-ops.sh).
add_test(NAME Ops.monitoring COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-ops.sh)
set_tests_properties(Ops.monitoring PROPERTIES LABELS e2e ENVIRONMENT "A3P_BUILD_DIR=${CMAKE_BINARY_DIR}")

# Every ```sh block of README.md and docs/ runs as written (scripts/check-docs-examples.py).
add_test(NAME Docs.examples COMMAND python3 ${PROJECT_SOURCE_DIR}/scripts/check-docs-examples.py)
set_tests_properties(Docs.examples PROPERTIES LABELS repo ENVIRONMENT A3P_BUILD_DIR=${CMAKE_BINARY_DIR})

# The Python client's pytest suite against this build's a3pd (scripts/check-python.sh).
add_test(NAME Python.client COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-python.sh)
set_tests_properties(Python.client PROPERTIES LABELS e2e
                     ENVIRONMENT "A3P_DAEMON=$<TARGET_FILE:a3pd>;A3P_BUILD_DIR=${CMAKE_BINARY_DIR}")

if(A3P_FUZZ)
  add_subdirectory(fuzz)
endif()

# Repository checks (scripts/check-*.sh), as tests so the suite's summary reports them.
if(A3P_CHECKS)
  foreach(check format configure)
    add_test(NAME RepoCheck.${check} COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-${check}.sh)
    set_tests_properties(RepoCheck.${check} PROPERTIES LABELS repo)
  endforeach()
  # The rooms' include order, and a deliberate wrong include shown to be caught.
  add_test(NAME RepoCheck.layering
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layering.sh --self-test)
  set_tests_properties(RepoCheck.layering PROPERTIES LABELS repo)
  if(A3P_CLANG_CHECK)
    # The clang build (ASan + UBSan, fuzzers), then the suite and the fuzzers run from it, and
    # ThreadSanitizer over the concurrency tests: each alone, so that they do not slow the timed
    # tests down.
    add_test(NAME RepoCheck.clang COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-clang.sh)
    set_tests_properties(RepoCheck.clang PROPERTIES LABELS repo RUN_SERIAL TRUE TIMEOUT 2400
                         FIXTURES_SETUP clang_build)
    add_test(NAME Sanitizers.suite COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-sanitized.sh suite)
    foreach(harness json_bodies csv_rows snapshot)
      add_test(NAME Fuzz.${harness}
               COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-sanitized.sh fuzz ${harness} 40)
      set_tests_properties(Fuzz.${harness} PROPERTIES LABELS repo RUN_SERIAL TRUE TIMEOUT 300
                           FIXTURES_REQUIRED clang_build)
    endforeach()
    set_tests_properties(Sanitizers.suite PROPERTIES LABELS repo RUN_SERIAL TRUE TIMEOUT 2400
                         FIXTURES_REQUIRED clang_build)
    add_test(NAME Sanitizers.tsan COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-tsan.sh)
    set_tests_properties(Sanitizers.tsan PROPERTIES LABELS repo RUN_SERIAL TRUE TIMEOUT 2400)
  endif()
  if(A3P_CONTAINER_CHECK)
    # docker/Dockerfile built and run, docker/compose.yaml brought up (scripts/container-test.sh):
    # alone, since a cold image build takes both cores for minutes.
    add_test(NAME Container.image COMMAND ${PROJECT_SOURCE_DIR}/scripts/container-test.sh)
    # docs/ops.md's commands use build/bin/a3p: this build's (scripts/docs-deploying-test.sh).
    set_tests_properties(Container.image PROPERTIES LABELS repo RUN_SERIAL TRUE TIMEOUT 2400
                         ENVIRONMENT A3P_BUILD_DIR=${CMAKE_BINARY_DIR})
  endif()
endif()
