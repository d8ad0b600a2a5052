find_package(benchmark REQUIRED)
add_executable(sphbench_micro micro.cpp)
target_link_libraries(sphbench_micro PRIVATE sphbench_driver benchmark::benchmark)
