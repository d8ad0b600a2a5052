#pragma once
// The explicit solver registry: register_builtin_solvers() lists every solver by its string
// name, with its parameters (type, default, range) and a factory per dimension. No static
// self-registration (a static library's linker may drop it).
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/scenario.hpp"
#include "solvers/solver.hpp"

namespace sph {

struct ParamSpec {
  enum class Kind { number, integer, choice };
  std::string name;
  Kind kind = Kind::number;
  std::string doc;
  Json default_value;  // null: computed by the solver ("auto")
  double lo = -1e300, hi = 1e300;
  bool lo_open = false;
  std::vector<std::string> choices;
};

template <int D>
using SolverFactory = std::function<std::unique_ptr<Solver<D>>(const Json& params, const State<D>& s, const Scenario& sc)>;

struct SolverInfo {
  std::string name;
  std::string description;
  std::vector<ParamSpec> params;
  // Checks that span parameters (e.g. min_iterations <= max_iterations) on the resolved
  // parameters; throws InputError("", "/key", expected), re-anchored under /solver/<name>. Optional.
  std::function<void(const Json&)> check_parameters;
  SolverFactory<2> make2;
  SolverFactory<3> make3;
};

class Registry {
 public:
  void add(SolverInfo info);
  const SolverInfo* find(const std::string& name) const;
  const std::vector<SolverInfo>& all() const { return m_solvers; }
  std::string names() const;  // "a | b | c"

 private:
  std::vector<SolverInfo> m_solvers;
};

void register_builtin_solvers(Registry& r);
const Registry& builtin_registry();

// The solver a run uses: `requested` if given, else the first entry of the scenario's solver
// block, else "wcsph". Unknown names are input errors.
std::string choose_solver(const Scenario& sc, const Registry& r, const std::string& requested);

// Strictly reads the scenario's parameters for `solver` (unknown keys, wrong types and ranges
// are input errors naming /solver/<name>/<key>) and fills in the defaults. Also checks that
// every solver named in the block is registered.
Json resolve_parameters(const Scenario& sc, const SolverInfo& info);

}  // namespace sph
