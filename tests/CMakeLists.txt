find_package(GTest REQUIRED)
include(GoogleTest)
# Every tests/test_*.cpp is part of the one test executable.
file(GLOB SPHBENCH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(SPHBENCH_TEST_SOURCES)
  add_executable(sphbench_tests ${SPHBENCH_TEST_SOURCES})
  target_link_libraries(sphbench_tests PRIVATE sphbench_driver GTest::gtest_main)
  target_compile_definitions(sphbench_tests PRIVATE SPHBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(sphbench_tests DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 300 ENVIRONMENT "${SPHBENCH_TEST_ENVIRONMENT}")
endif()

# Tests of the program and the files it writes (Debian's python3 with python3-jsonschema).
file(GLOB SPHBENCH_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(t ${SPHBENCH_PY_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME py.${name} COMMAND /usr/bin/python3 ${t})
  set_tests_properties(py.${name} PROPERTIES TIMEOUT 600
    ENVIRONMENT "SPHBENCH=$<TARGET_FILE:sphbench>;SPHBENCH_SOURCE_DIR=${PROJECT_SOURCE_DIR};${SPHBENCH_TEST_ENVIRONMENT}")
endforeach()

# The accuracy gate: the regression matrices with this build against results/baselines, every
# non-timing number (scripts/accuracy_gate.sh; speed is never gated on stored numbers). Not in
# the sanitizer build: its -O1 without -march=native rounds the sums differently from the
# release build that made the baseline (and ASan makes the 10 cells minutes long).
if(NOT SPHBENCH_SANITIZE)
  add_test(NAME gate.accuracy COMMAND ${PROJECT_SOURCE_DIR}/scripts/accuracy_gate.sh $<TARGET_FILE:sphbench>)
  set_tests_properties(gate.accuracy PROPERTIES TIMEOUT 600 ENVIRONMENT "${SPHBENCH_TEST_ENVIRONMENT}")
endif()
