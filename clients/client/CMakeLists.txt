# a3p::client - the client library: typed HTTP calls and the SMACH-style TaskMachine.
# Clients talk HTTP only: this target links neither core nor storage.
add_library(a3p_client client.cc client_reads.cc task_machine.cc)
add_library(a3p::client ALIAS a3p_client)
target_link_libraries(a3p_client PUBLIC a3p::base PkgConfig::HTTPLIB Threads::Threads
                      PRIVATE nlohmann_json::nlohmann_json a3p::warnings)
