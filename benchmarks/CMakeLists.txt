add_library(sphbench_driver driver.cpp matrix.cpp memory.cpp)
target_link_libraries(sphbench_driver PUBLIC sphbench_solvers)

add_executable(sphbench sphbench.cpp)
target_link_libraries(sphbench PRIVATE sphbench_driver CLI11::CLI11)
target_compile_definitions(sphbench PRIVATE SPHBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(SPHBENCH_BUILD_BENCHMARKS)
  add_subdirectory(micro)
endif()
