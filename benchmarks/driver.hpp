#pragma once
// Running one scenario with one solver to a result document (sphbench.result/1), shared by
// `sphbench run`, `sphbench check` and the tests. Everything that can be wrong with the input
// is checked by prepare() before anything runs or is written.
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/scenario.hpp"
#include "solvers/registry.hpp"

namespace sph {

struct RunSpec {
  Scenario scenario;
  std::string solver;  // resolved name
  Json parameters;     // resolved from the scenario (defaults filled)
  int threads = 1;
  std::string out;            // result file ("" : none)
  bool progress = false;      // progress line on standard error
  std::string progress_label; // prefix of the progress line
  std::string progress_suffix; // appended to the progress line (e.g. the matrix's time left)
  const std::atomic<int>* stop = nullptr;  // non-zero: abandon the run (a signal arrived)
};

// Thrown by run_simulation when *spec.stop became non-zero; nothing has been written for the run
// except snapshots already taken.
struct Interrupted {
  int signal;
};

// Chooses the solver, resolves its parameters and checks every solver block. Throws InputError.
RunSpec prepare_run(Scenario sc, const std::string& requested_solver, int threads);

// Runs and returns the result. The run ends exactly at time.end, and steps end exactly on the
// snapshot times (the step that would cross one is shortened, see TimeStepRule::t_stop).
// Snapshots (measure.snapshots) are written beside `out` as <out without .json>.snapshots/
// t<time>.vtp (VTK XML PolyData, common/vtk.hpp), listed with their times in the ParaView
// collection <out without .json>.pvd, rewritten after each snapshot. Divergence is a result, not
// an exception.
Json run_simulation(const RunSpec& spec);

// What the scenario resolves to (spacing, counts, mass, dt, solver parameters), without running.
Json describe_run(const RunSpec& spec);

// The scenario's time-step rule (fixed dt, or CFL with dt_max).
TimeStepRule time_rule(const Scenario& sc);

// Sets OpenMP's thread count; throws InputError for a count outside [1, 1024].
void set_threads(int threads);

}  // namespace sph
