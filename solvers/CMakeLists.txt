add_library(sphbench_solvers solver.cpp registry.cpp builtin.cpp wcsph.cpp pcisph_base.cpp pcisph.cpp pcisph_splash.cpp iteration.cpp iisph.cpp dfsph.cpp)
target_link_libraries(sphbench_solvers PUBLIC sphbench_common)
