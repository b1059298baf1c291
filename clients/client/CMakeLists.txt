# a3p::client - the client library: typed HTTP calls and the SMACH-style TaskMachine.
# Clients talk HTTP only: this target links neither core nor storage.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_C REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(a3p_client client.cc task_machine.cc)
add_library(a3p::client ALIAS a3p_client)
target_link_libraries(a3p_client PUBLIC a3p::base PkgConfig::HTTPLIB_C Threads::Threads
                      PRIVATE nlohmann_json::nlohmann_json a3p::warnings)
