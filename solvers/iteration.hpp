#pragma once
// The one home of the iterative pressure solves (PCISPH, IISPH, DFSPH's two solves): the loop
// skeleton, the stop rule, the iteration counting and the parameters that set them.
//
// An iteration is two calls: step() does the iteration's work up to its error and returns it
// (mean and largest over the fluid, as the solver defines it: a compression, or a density
// change over one step, relative to rho0); finish(last) does the rest, knowing whether the loop
// stops here (a solver skips the work that only a next iteration would use). The loop stops when at least min_iterations are done and
// the stop rule's error is at most the tolerance, or at max_iterations (a counted stop).
//   stop_rule = mean: the mean over fluid particles [SP09, ICS+14, BK17: the average error]
//   stop_rule = max:  the largest over fluid particles ("all particles" [SP09 sec. 3])
// References: [SP09] Solenthaler & Pajarola 2009; [ICS+14] Ihmsen et al. 2014;
//             [BK17] Bender & Koschier 2017.
#include <string>
#include <vector>

#include "common/json_reader.hpp"
#include "solvers/registry.hpp"

namespace sph {

enum class StopRule { mean, max };

// What one iteration measured.
struct IterationError {
  double mean = 0;
  double max = 0;
};

struct IterationControl {
  int min_iterations = 1;
  int max_iterations = 100;
  double tolerance = 0.01;
  StopRule rule = StopRule::mean;
  double of(const IterationError& e) const { return rule == StopRule::max ? e.max : e.mean; }
};

struct IterationOutcome {
  int iterations = 0;
  double error = 0;            // the stop rule's error at the last iteration
  IterationError last;         // both measures at the last iteration
  bool max_iterations_hit = false;  // stopped at max_iterations with the error above the tolerance
  bool diverged = false;  // max_iterations_hit, and the error above the first iteration's
};

// Runs step() (returns the iteration's IterationError), then finish(last), until the stop rule
// holds or max_iterations are done.
template <class Step, class Finish>
IterationOutcome iterate(const IterationControl& c, Step&& step, Finish&& finish) {
  IterationOutcome o;
  double first_error = 0;
  while (true) {
    o.last = step();
    ++o.iterations;
    o.error = c.of(o.last);
    if (o.iterations == 1) first_error = o.error;
    const bool converged = o.iterations >= c.min_iterations && o.error <= c.tolerance;
    const bool last = converged || o.iterations >= c.max_iterations;
    finish(last);
    if (last) {
      o.max_iterations_hit = !(o.error <= c.tolerance);
      o.diverged = o.max_iterations_hit && o.error > first_error;
      return o;
    }
  }
}

// The parameters of one iterative solve, named `<prefix>min_iterations`,
// `<prefix>max_iterations`, `<tolerance_name>` and `<prefix>stop_rule`.
struct IterationDefaults {
  std::string prefix;           // "" or e.g. "divergence_"
  std::string tolerance_name;   // "max_density_error", "max_divergence_error"
  std::string tolerance_doc;    // what the tolerance bounds
  int min_iterations = 1;
  int max_iterations = 100;
  double tolerance = 0.01;
};

std::vector<ParamSpec> iteration_params(const IterationDefaults& d);
// Reads them from resolved parameters; min_iterations > max_iterations is an input error
// (InputError("", "/<prefix>min_iterations", ...): SolverInfo::check_parameters' form).
IterationControl read_iteration_control(const Json& params, const IterationDefaults& d);
// The parameters as recorded in a result.
void write_iteration_control(Json& params, const IterationControl& c, const IterationDefaults& d);

}  // namespace sph
