# a3p::sim - simulated task domains (a JSON file format) and a seeded sampler for them.
# Used by the in-process reproduction and by the simulator clients; it does not link core.
add_library(a3p_sim domain.cc sampler.cc report.cc report_output.cc report_figures.cc)
add_library(a3p::sim ALIAS a3p_sim)
target_include_directories(a3p_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_sim PUBLIC a3p::base PRIVATE nlohmann_json::nlohmann_json a3p::warnings)
target_compile_definitions(a3p_sim PUBLIC A3P_DOMAINS_DIR="${PROJECT_SOURCE_DIR}/domains")

if(A3P_BUILD_TESTS)
  a3p_add_test(sim_test SOURCES domain_test.cc sampler_test.cc report_figures_test.cc LIBS a3p::sim
               LABELS unit)
endif()
