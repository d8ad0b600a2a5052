# The scenario loader's fuzz target (scenario_target.cpp), replayed by CTest over the committed
# corpus with the project's own compiler, so that CI needs no clang. libFuzzer itself is built
# and run by scripts/fuzz.sh (clang++).
add_executable(sphbench_fuzz_replay replay_main.cpp scenario_target.cpp)
target_link_libraries(sphbench_fuzz_replay PRIVATE sphbench_common)
add_test(NAME fuzz.replay_corpus COMMAND sphbench_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(fuzz.replay_corpus PROPERTIES TIMEOUT 120)
