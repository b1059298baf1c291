# The programs of clients/: the corridor simulator and the a3p CLI. HTTP only, through a3p::client.
add_executable(a3p-corridor corridor.cc client_flags.cc)
target_link_libraries(a3p-corridor PRIVATE a3p::client a3p::sim a3p::warnings)
# The CLI: main (cli.cc), the table of commands (cli_command.h) and a file per group of them.
add_executable(a3p cli.cc cli_command.cc cli_tokens.cc cli_ops.cc cli_report.cc cli_decide.cc
               cli_look.cc cli_print.cc cli_output.cc client_flags.cc import_source.cc)
target_link_libraries(a3p PRIVATE a3p::client nlohmann_json::nlohmann_json a3p::warnings)
# docs/examples/fig2.cc: the paper's Fig. 2 in the client library, kept compiling.
add_executable(fig2_example ${PROJECT_SOURCE_DIR}/docs/examples/fig2.cc)
target_link_libraries(fig2_example PRIVATE a3p::client a3p::warnings)
foreach(tool a3p a3p-corridor)
  target_include_directories(${tool} PRIVATE ${PROJECT_SOURCE_DIR})  # clients/tools/print_table.h
endforeach()
target_link_libraries(a3p-corridor PRIVATE CLI11::CLI11)
target_link_libraries(a3p PRIVATE CLI11::CLI11)
