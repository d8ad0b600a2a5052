#pragma once
// Helpers shared by the GoogleTest files (tests/test_*.cpp).
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "benchmarks/driver.hpp"
#include "common/neighbour_search.hpp"
#include "solvers/registry.hpp"

namespace sph::test_util {

// Rows of a list, each sorted (row order within the grid is its own; only the sets must agree).
inline std::vector<std::vector<Index>> sorted_rows(const NeighbourList& l) {
  std::vector<std::vector<Index>> rows;
  for (Index i = 0; i < l.rows(); ++i) {
    auto r = l.row(i);
    rows.emplace_back(r.begin(), r.end());
    std::sort(rows.back().begin(), rows.back().end());
  }
  return rows;
}

// The registered solver `name` for scenario sc and state s, with its resolved parameters.
template <int D>
std::unique_ptr<Solver<D>> make_solver(const std::string& name, const Scenario& sc, const State<D>& s) {
  RunSpec spec = prepare_run(sc, name, 1);
  const SolverInfo* info = builtin_registry().find(name);
  if constexpr (D == 2) return info->make2(spec.parameters, s, sc);
  else return info->make3(spec.parameters, s, sc);
}

}  // namespace sph::test_util
