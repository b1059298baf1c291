# a3p::server - the HTTP API (a3pd) on cpp-httplib and nlohmann_json. The map of its files is in
# docs/architecture.md.
add_library(a3p_server
  # The service: memory, the writer, imports.
  history.cc task_state.cc snapshot.cc service.cc service_load.cc import_spool.cc import_session.cc queries.cc
  # The edge: field rules, the JSON and CSV codecs, problems.
  validate.cc csv.cc wire_parse.cc wire_encode.cc problem.cc config.cc
  # HTTP: the route table, handlers, the answer cache, metrics and the transport.
  query_params.cc routes.cc auth.cc handlers.cc token_handlers.cc model_handlers.cc import_handler.cc answer_cache.cc
  metrics.cc process_metrics.cc worker_pool.cc transport.cc http_server.cc)
add_library(a3p::server ALIAS a3p_server)
# Its files share most of their headers: compiled in batches (CMake's unity build) they build
# in about half the time. A3P_UNITY=OFF (the clang check) compiles each file alone, which checks
# that each includes what it uses.
set_target_properties(a3p_server PROPERTIES UNITY_BUILD ${A3P_UNITY} UNITY_BUILD_BATCH_SIZE 8)
target_include_directories(a3p_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_server
  PUBLIC a3p::storage a3p::core a3p::openapi Threads::Threads
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json OpenSSL::SSL OpenSSL::Crypto
          a3p::warnings)

add_executable(a3pd main.cc)
target_link_libraries(a3pd PRIVATE a3p::server CLI11::CLI11 a3p::warnings)

if(A3P_BUILD_TESTS)
  a3p_add_test(server_test SOURCES validate_test.cc wire_test.cc service_test.cc routes_test.cc
               LIBS a3p::server nlohmann_json::nlohmann_json LABELS unit)
  target_compile_definitions(server_test PRIVATE A3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
