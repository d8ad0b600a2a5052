add_library(sphbench_solvers solver.cpp registry.cpp builtin.cpp wcsph.cpp)
target_link_libraries(sphbench_solvers PUBLIC sphbench_common)
