# a3p::server - the HTTP API (a3pd) on cpp-httplib and nlohmann_json. The map of its files is in
# docs/architecture.md.
# The dashboard's files (clients/dashboard), bundled by esbuild and embedded (dashboard_assets.h).
# embed_assets is a build tool; with A3P_DASHBOARD=OFF nothing is embedded and / answers 404.
add_executable(embed_assets embed_assets.cc)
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

add_library(a3p_server
  # The service: memory, the writer, imports.
  history.cc task_state.cc snapshot.cc change_feed.cc service.cc service_load.cc import_spool.cc import_session.cc queries.cc
  # The edge: field rules, the JSON and CSV codecs, problems.
  validate.cc csv.cc wire_parse.cc wire_encode.cc wire_dashboard.cc problem.cc config.cc
  # HTTP: the route table, handlers, the answer cache, metrics, browsers and the transport.
  query_params.cc routes.cc auth.cc handlers.cc token_handlers.cc backup_handler.cc model_handlers.cc dashboard_handlers.cc
  import_handler.cc answer_cache.cc metrics.cc process_metrics.cc browser.cc worker_pool.cc transport.cc http_server.cc)
add_library(a3p::server ALIAS a3p_server)
# Its files share most of their headers: compiled in batches (CMake's unity build) they build
# in about half the time. A3P_UNITY=OFF (the clang check) compiles each file alone, which checks
# that each includes what it uses.
set_target_properties(a3p_server PROPERTIES UNITY_BUILD ${A3P_UNITY} UNITY_BUILD_BATCH_SIZE 8)
target_include_directories(a3p_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_server
  PUBLIC a3p::storage a3p::core a3p::openapi a3p_dashboard_assets Threads::Threads
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json OpenSSL::SSL OpenSSL::Crypto ZLIB::ZLIB
          a3p::warnings)

add_executable(a3pd main.cc options.cc)
target_link_libraries(a3pd PRIVATE a3p::server CLI11::CLI11 a3p::warnings)

if(A3P_BUILD_TESTS)
  a3p_add_test(server_test SOURCES validate_test.cc wire_test.cc service_test.cc routes_test.cc
               LIBS a3p::server nlohmann_json::nlohmann_json LABELS unit)
  target_compile_definitions(server_test PRIVATE A3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
