cmake_minimum_required(VERSION 3.25)
project(sphbench VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPHBENCH_NATIVE "Compile for this CPU (-march=native)" ON)
option(SPHBENCH_DOUBLE "Use double precision (Real = double); float otherwise" OFF)
option(SPHBENCH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SPHBENCH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPHBENCH_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CLI11 REQUIRED)

# Usage requirements shared by every target of the project.
add_library(sphbench_options INTERFACE)
target_compile_options(sphbench_options INTERFACE -Wall -Wextra -Wpedantic -Wno-unknown-pragmas)
if(SPHBENCH_NATIVE)
  target_compile_options(sphbench_options INTERFACE -march=native)
endif()
if(SPHBENCH_DOUBLE)
  target_compile_definitions(sphbench_options INTERFACE SPHBENCH_REAL_DOUBLE=1)
endif()
if(SPHBENCH_SANITIZE)
  target_compile_options(sphbench_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(sphbench_options INTERFACE -fsanitize=address,undefined)
endif()

# Build facts recorded in every result's context block.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
get_target_property(_opts sphbench_options INTERFACE_COMPILE_OPTIONS)
string(REPLACE ";" " " _opts "${_opts}")
set(SPHBENCH_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}} ${_opts} ${OpenMP_CXX_FLAGS}")
string(STRIP "${SPHBENCH_FLAGS}" SPHBENCH_FLAGS)
add_custom_target(sphbench_git_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/git_info.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/git_info.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/git_info.hpp
  COMMENT "Recording the git commit")

if(SPHBENCH_BUILD_TESTS)
  enable_testing()
  # The environment of every CTest test. OMP_WAIT_POLICY=passive: threads that wait at a barrier
  # sleep instead of spinning. CTest runs two tests at a time on two cores and some tests use two
  # OpenMP threads; with spinning waiters a loaded machine turned a 0.4 s test into a 300 s
  # timeout (CI, stop 11; reproduced beside two busy loops: 18.7 s spinning, 1.5 s passive).
  set(SPHBENCH_TEST_ENVIRONMENT "OMP_WAIT_POLICY=passive")
endif()

add_subdirectory(common)
add_subdirectory(solvers)
add_subdirectory(benchmarks)

if(SPHBENCH_BUILD_TESTS)
  add_subdirectory(tests)
  add_subdirectory(fuzz)  # corpus replay of the scenario fuzz target (scripts/fuzz.sh runs libFuzzer)
endif()
