# a3p::server - the HTTP API (a3pd) on cpp-httplib and nlohmann_json. The map of its files is in
# docs/architecture.md.
# The dashboard's files (clients/dashboard), bundled by esbuild and embedded (dashboard_assets.h).
# embed_assets is a build tool; with A3P_DASHBOARD=OFF nothing is embedded and / answers 404.
add_executable(embed_assets http/embed_assets.cc)
target_link_libraries(embed_assets PRIVATE a3p::warnings)
set_target_properties(embed_assets PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tools)
set(A3P_DASHBOARD_SRC ${PROJECT_SOURCE_DIR}/clients/dashboard)
set(A3P_DASHBOARD_OUT ${CMAKE_BINARY_DIR}/dashboard CACHE INTERNAL "the built dashboard")
set(assets_cc ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cc)
if(A3P_DASHBOARD)
  file(GLOB dashboard_sources CONFIGURE_DEPENDS ${A3P_DASHBOARD_SRC}/src/*
       ${PROJECT_SOURCE_DIR}/clients/ts/src/*.ts)
  set(built ${A3P_DASHBOARD_OUT}/index.html ${A3P_DASHBOARD_OUT}/app.js ${A3P_DASHBOARD_OUT}/app.css)
  add_custom_command(
    OUTPUT ${built}
    COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/build-dashboard.sh ${A3P_DASHBOARD_OUT}
    DEPENDS ${dashboard_sources} ${A3P_DASHBOARD_SRC}/index.html
            ${A3P_DASHBOARD_SRC}/package-lock.json ${PROJECT_SOURCE_DIR}/scripts/build-dashboard.sh
    COMMENT "Bundling the dashboard (esbuild)"
    VERBATIM)
  add_custom_command(
    OUTPUT ${assets_cc}
    COMMAND embed_assets ${assets_cc} / ${A3P_DASHBOARD_OUT}/index.html
            /ui/app.js ${A3P_DASHBOARD_OUT}/app.js /ui/app.css ${A3P_DASHBOARD_OUT}/app.css
    DEPENDS embed_assets ${built}
    COMMENT "Embedding the dashboard"
    VERBATIM)
else()
  add_custom_command(OUTPUT ${assets_cc} COMMAND embed_assets ${assets_cc} DEPENDS embed_assets
                     VERBATIM)
endif()
add_library(a3p_dashboard_assets STATIC ${assets_cc})
target_include_directories(a3p_dashboard_assets PRIVATE ${PROJECT_SOURCE_DIR})

# The rooms, each a folder, lowest first: a room includes only the rooms below it
# (docs/architecture.md, "Server"; checked by scripts/check-layering.sh).
add_library(a3p_server
  # service: the daemon's memory and its writes, no HTTP, no JSON but a definition's stored form.
  service/history.cc service/history_worker.cc service/task_state.cc service/snapshot.cc service/definition_codec.cc
  service/change_feed.cc service/ledger.cc service/service.cc service/service_load.cc service/service_place.cc
  service/import_spool.cc service/import_reader.cc service/import_checks.cc service/import_session.cc service/queries.cc service/validate.cc
  service/auth.cc service/backup_copy.cc service/lease_keeper.cc service/ownership.cc service/change_relay.cc
  # wire: the JSON and CSV codecs, problems, query parameters.
  wire/csv.cc wire/simd_outcomes.cc wire/wire_parse.cc wire/wire_encode.cc wire/wire_dashboard.cc wire/wire_cluster.cc wire/wire_tokens.cc
  wire/problem.cc wire/query_params.cc
  # net: the connections (knows no route): deadlines, caps, TLS, the worker pool.
  net/conn.cc net/socket_stream.cc net/worker_pool.cc net/idle_loop.cc net/transport.cc net/forward.cc
  # http: the route table, handlers, browsers, metrics, and the dispatch on the transport.
  http/access.cc http/access_log.cc http/routes.cc http/handlers.cc http/cluster_reads.cc http/token_handlers.cc http/backup_handler.cc
  http/model_handlers.cc http/dashboard_handlers.cc http/import_handler.cc http/answer_cache.cc http/answer_warmer.cc
  http/metrics.cc http/process_metrics.cc http/browser.cc http/http_server.cc)
add_library(a3p::server ALIAS a3p_server)
# Its files share most of their headers: compiled in batches (CMake's unity build) they build
# in about half the time. A3P_UNITY=OFF (the clang check) compiles each file alone, which checks
# that each includes what it uses.
set_target_properties(a3p_server PROPERTIES UNITY_BUILD ${A3P_UNITY} UNITY_BUILD_BATCH_SIZE 8)
target_include_directories(a3p_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_server
  PUBLIC a3p::storage a3p::core a3p::openapi a3p_dashboard_assets Threads::Threads
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json simdjson::simdjson OpenSSL::SSL OpenSSL::Crypto ZLIB::ZLIB
          a3p::warnings)

# The program: settings (flags, environment, config file) and the daemon's life.
add_executable(a3pd daemon/main.cc daemon/options.cc daemon/config.cc)
target_link_libraries(a3pd PRIVATE a3p::server CLI11::CLI11 nlohmann_json::nlohmann_json a3p::warnings)

if(A3P_BUILD_TESTS)
  # report_ids_test runs on both engines: SQLite, and a throw-away PostgreSQL (tests/pg_server.h).
  a3p_add_test(server_test SOURCES service/validate_test.cc service/service_test.cc
               service/report_ids_test.cc service/log_retention_test.cc service/lease_keeper_test.cc service/change_relay_test.cc
               service/definition_codec_test.cc wire/wire_test.cc
               http/routes_test.cc http/access_test.cc net/socket_stream_test.cc
               LIBS a3p::server a3p_pg_server nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
                    OpenSSL::SSL LABELS unit)
  target_compile_definitions(server_test PRIVATE A3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
