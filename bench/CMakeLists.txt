# bench/: the paper's reproduction and the speed measurements. Benchmarks are programs that print
# figures, never tests with timed assertions.
add_library(a3p_experiment experiment.cc)
add_library(a3p::experiment ALIAS a3p_experiment)
target_link_libraries(a3p_experiment PUBLIC a3p::core a3p::sim PRIVATE a3p::warnings)

add_executable(reproduce reproduce.cc)
target_link_libraries(reproduce PRIVATE a3p::experiment nlohmann_json::nlohmann_json a3p::warnings)

find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(core_bench core_bench.cc)
  target_link_libraries(core_bench PRIVATE a3p::experiment benchmark::benchmark a3p::warnings)
endif()
