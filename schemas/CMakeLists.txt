# a3p::openapi - the bundled API description, embedded (served by a3pd at /v1/openapi.json).
# bundle_openapi is a build tool: it reads schemas/openapi.yaml (yaml-cpp) and the files it
# refers to, and writes ${CMAKE_BINARY_DIR}/openapi.json and the C++ file that embeds it.
find_package(yaml-cpp REQUIRED)

add_executable(bundle_openapi bundle_openapi.cc)
target_link_libraries(bundle_openapi PRIVATE yaml-cpp nlohmann_json::nlohmann_json a3p::warnings)
set_target_properties(bundle_openapi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tools)

file(GLOB_RECURSE A3P_SCHEMA_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.json ${CMAKE_CURRENT_SOURCE_DIR}/*.yaml)
set(A3P_OPENAPI_JSON ${CMAKE_BINARY_DIR}/openapi.json CACHE INTERNAL "the bundled description")
add_custom_command(
  OUTPUT ${A3P_OPENAPI_JSON} ${CMAKE_CURRENT_BINARY_DIR}/openapi_embed.cc
  COMMAND bundle_openapi ${CMAKE_CURRENT_SOURCE_DIR} ${A3P_OPENAPI_JSON}
          ${CMAKE_CURRENT_BINARY_DIR}/openapi_embed.cc
  DEPENDS bundle_openapi ${A3P_SCHEMA_SOURCES}
  COMMENT "Bundling schemas/openapi.yaml into openapi.json"
  VERBATIM)

add_library(a3p_openapi STATIC ${CMAKE_CURRENT_BINARY_DIR}/openapi_embed.cc)
add_library(a3p::openapi ALIAS a3p_openapi)
target_include_directories(a3p_openapi PUBLIC ${PROJECT_SOURCE_DIR})
