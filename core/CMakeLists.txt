# a3p::core - the learning and risk maths. No I/O, no JSON, no clock, no random source.
add_library(a3p_core
  learner.cc paper_learner.cc robust_learner.cc robust_shape.cc robust_codec.cc welch.cc table.cc episode.cc explore.cc
  risk.cc task_model.cc policy.cc codec.cc model_codec.cc bytes.cc drift.cc uncertainty.cc location_scale.cc)
add_library(a3p::core ALIAS a3p_core)
target_include_directories(a3p_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(a3p_core PUBLIC a3p::base Boost::headers Eigen3::Eigen PRIVATE a3p::warnings)

if(A3P_BUILD_TESTS)
  a3p_add_test(core_test
    SOURCES moments_test.cc welch_test.cc paper_learner_test.cc robust_learner_test.cc
            table_test.cc codec_test.cc episode_test.cc explore_test.cc risk_test.cc policy_test.cc
            real_logs_test.cc uncertainty_test.cc
    LIBS a3p::core
    LABELS unit)
endif()
