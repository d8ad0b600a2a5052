# The fuzz target of the scenario and matrix loaders (scenario_target.cpp), replayed by CTest over
# the committed corpus with the project's own compiler, so that CI needs no clang. libFuzzer
# itself is built (SPHBENCH_LIBFUZZER, clang++ only) and run by scripts/fuzz.sh.
add_executable(sphbench_fuzz_replay replay_main.cpp scenario_target.cpp)
target_link_libraries(sphbench_fuzz_replay PRIVATE sphbench_driver)
add_test(NAME fuzz.replay_corpus COMMAND sphbench_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(fuzz.replay_corpus PROPERTIES TIMEOUT 120 ENVIRONMENT "${SPHBENCH_TEST_ENVIRONMENT}")

option(SPHBENCH_LIBFUZZER "Build sphbench_fuzzer (clang++ with -fsanitize=fuzzer; see scripts/fuzz.sh)" OFF)
if(SPHBENCH_LIBFUZZER)
  # scripts/fuzz.sh instruments every target (CMAKE_CXX_FLAGS_FUZZ: fuzzer-no-link, ASan, UBSan);
  # only this one links libFuzzer's main.
  add_executable(sphbench_fuzzer libfuzzer_main.cpp scenario_target.cpp)
  target_link_libraries(sphbench_fuzzer PRIVATE sphbench_driver)
  target_link_options(sphbench_fuzzer PRIVATE -fsanitize=fuzzer)
endif()
