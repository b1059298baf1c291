# libFuzzer harnesses over everything that decodes outside input or stored bytes. Built by
# scripts/check-clang.sh (A3P_FUZZ=ON with clang, ASan and UBSan) and run there for a bounded time
# from the seed corpus in corpus/NAME/ (docs/ops.md, "Continuous checks").
foreach(name json_bodies csv_rows snapshot)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE a3p::server a3p::warnings)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
