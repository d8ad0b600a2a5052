#pragma once
// The solver interface. Solver<D>::step() is shared and not overridden (template method):
//   divergence check -> neighbour search -> density -> measurement (observer, timed apart)
//   -> non-pressure forces -> time step -> solve_pressure (the hook) -> symplectic Euler.
// A solver supplies only solve_pressure (the pressure acceleration for this step) and,
// optionally, a bound on dt. It sees the shared State and owns only its private arrays.
// References: DESIGN.md sections 3-5.
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/json_reader.hpp"
#include "common/metrics.hpp"
#include "common/sph_passes.hpp"
#include "common/state.hpp"
#include "common/walls.hpp"

namespace sph {

// How the step length is chosen: fixed, or adaptive:
//   dt = min(dt_max, dt_cfl, solver bound, the step carried by iteration adaptation or rejection)
// dt_cfl is the step in which the fastest particle, accelerated by the largest non-pressure
// acceleration, moves cfl dx: (v_max + a_max dt) dt = cfl dx, i.e.
//   dt_cfl = 2 cfl dx / (v_max + sqrt(v_max^2 + 4 a_max cfl dx))
// (cfl_step). It bounds the predicted speed |v + a dt| <= v_max + a_max dt of the reference
// library (SPlisHSPlasH's CFL step, where a is the non-pressure acceleration of the step),
// solved for dt instead of lagged by one step; at rest it is sqrt(cfl dx / a_max), Monaghan's
// force criterion dt = C sqrt(h / |a|) with C = sqrt(cfl dx / h) (0.35 at cfl 0.25, h = 2 dx;
// Monaghan 1992 uses 0.25). A fluid at rest gets a step set by gravity and dx, not by dt_max.
struct TimeStepRule {
  bool fixed = false;
  Real dt_fixed = 0;
  Real cfl = 0.25;
  Real dt_max = 0.005;
  // Iteration-count adaptation (adaptive steps, iterative solvers; the reference library's
  // cflMethod 2): after a step whose accepted solve took more than iterations_high iterations
  // the next step is at most iteration_shrink times it; below iterations_low it may grow by
  // iteration_growth per step; in between it is held; never above the CFL bound. The first
  // step is first_step_fraction of the CFL bound, so the step grows into what the solve can
  // carry instead of starting at the bound (measured, docs/physics_notes.md: at rest the bound
  // is 21-48 ms on the stability study's dam breaks at CFL 0.2-1, and iisph and dfsph at 1e-4
  // stopped at 100 iterations and diverged within 3-5 steps from a first step of 37-50 ms).
  bool adapt_iterations = true;
  int iterations_low = 5, iterations_high = 10;
  double iteration_shrink = 0.9, iteration_growth = 1.1;
  // The carried cap (iteration adaptation, rejection's cap) never goes below this fraction of
  // the uncapped step, so that neither compounds toward dt = 0 over the steps (the runaway of
  // docs/physics_notes.md). 2^-6, the floor of six halvings: the deepest adaptation measured on
  // the bundled scenes at their defaults is 1/24 (hydrostatic_2d, pcisph: 0.21 ms under 5 ms).
  double min_step_fraction = 1.0 / 64;
  double first_step_fraction = 1.0 / 8;
  // The next time the run must be at exactly (a snapshot, the end) [s]; +inf: none. Applied
  // after every other bound, fixed dt included: a step that would reach or cross it ends
  // exactly there (shortened), and so does one that would stop short of it by at most
  // stop_merge_fraction of the step (stretched by at most that fraction), so that no sliver
  // of a step is left over. Adaptive steps also split what is left into two equal steps when
  // it is more than one step and less than two (stop_split_dt), so that the step before a stop
  // is never a sliver: an incompressible solve removes the state's density error within the
  // step, at a pressure that grows as 1/dt^2 (measured: a 0.5 us last step of a 0.24 ms run
  // pushed on the floor of a tank at rest with 74,000 times the fluid's weight, and that one
  // step moved the last fifth's mean wall force by 6.6%). Must lie after the state's time.
  double t_stop = std::numeric_limits<double>::infinity();
  // Step rejection (iterative solvers): a step whose pressure solve fails (its iteration
  // diverged at max_iterations, or the step carries the largest predicted compression over
  // reject_compression from a state within it, or integrating it would throw a particle past
  // the speed limit or out of the container) is solved again at half the step, up to
  // max_rejections times and never below 2^-max_rejections of the uncapped step; after a
  // rejection the next steps are capped at the accepted step, the cap growing by dt_growth per
  // step [IAGT10: PCISPH's density-error-driven step, reverted and repeated when too large].
  int max_rejections = 6;
  double reject_compression = 0.05;
  double dt_growth = 1.1;
};

inline constexpr double stop_merge_fraction = 1e-6;

// The CFL step (TimeStepRule): the dt > 0 with (v_max + a_max dt) dt = cfl dx; +inf when the
// fluid neither moves nor accelerates.
inline double cfl_step(double cfl, double dx, double v_max, double a_max) {
  const double d = cfl * dx;
  const double den = v_max + std::sqrt(v_max * v_max + 4 * a_max * d);
  return den > 0 ? 2 * d / den : std::numeric_limits<double>::infinity();
}

// Whether a step of length dt from time t ends at the stop t_stop (see TimeStepRule::t_stop).
inline bool step_reaches_stop(double t, double dt, double t_stop) {
  return t_stop - t <= dt * (1 + stop_merge_fraction);
}

// An adaptive step dt from t toward the stop t_stop that does not reach it: half of what is
// left when that is under two steps (the two steps to the stop are then equal, neither a
// sliver), else dt itself.
inline double stop_split_dt(double t, double dt, double t_stop) {
  const double left = t_stop - t;
  return left < 2 * dt ? 0.5 * left : dt;
}

// What solve_pressure reports for one step.
struct PressureReport {
  int iterations = 0;          // 0 for non-iterative solvers
  double solver_error = 0;     // the solver's own residual at its stop
  bool max_iterations_hit = false;
  // Stopped at max_iterations with the stop rule's error above its first iteration's: the
  // iteration diverged (it did not merely converge slowly).
  bool iteration_diverged = false;
  double divergence_fraction = -1;  // pcisph_splash: fraction whose error came from e_div (<0: n/a)
  // dfsph's divergence solve (before its density solve): iterations (<0: no such solve), its
  // residual at the stop, and whether it stopped at its max_iterations above the tolerance.
  int divergence_iterations = -1;
  double divergence_error = 0;
  bool divergence_max_iterations_hit = false;
  // The largest predicted compression max(rho - rho0, 0) / rho0 at the solve's stop (<0: the
  // solver predicts none, e.g. WCSPH).
  double compression_max = -1;
  // Solves of this step that were rejected (step rejection), and their iterations.
  int rejections = 0;
  int rejected_iterations = 0;
};

// The force of the fluid on each body (the container, then the obstacles) [N; 2D: N per metre
// of depth]: the reaction of the boundary terms of the pressure acceleration the step applies,
//   F_body = sum_i sum_{b in body} m psi_b (pr_i + pr_b) gradW_ib
// plus, with no-slip walls, wall_viscous_force. It reads the start-of-step velocities and
// densities (s.fluid.v, s.fluid.rho), which the solvers leave as they are until integrate.
// Flattened: body k's component d at k * D + d.
template <int D>
std::vector<double> wall_force(const State<D>& s, const StepGradients<D>& grad, const Real* pr, const Real* pr_wall);

// The reaction of the no-slip walls' viscous term (non_pressure_acceleration in
// common/sph_passes.hpp) on each body, zero when free-slip or inviscid:
//   F_body = -sum_i sum_{b in body} m a_ib, a_ib = 2(d+2) nu (psi_b/rho_i) (v_i . x_ib) / (|x_ib|^2 + 0.01 h^2) gradW_ib,
// in wall_force's layout. One sequential pass in list order: deterministic. Measurement only.
template <int D>
std::vector<double> wall_viscous_force(const State<D>& s, const StepGradients<D>& grad);

struct PhaseSeconds {
  double neighbour_search = 0, non_pressure = 0, pressure_solve = 0, integrate = 0, measure = 0;
  double solver() const { return neighbour_search + non_pressure + pressure_solve + integrate; }
  PhaseSeconds& operator+=(const PhaseSeconds& o);
};

struct StepResult {
  bool diverged = false;
  std::string reason;
  Real dt = 0;
  PressureReport pressure;
  PhaseSeconds seconds;
  DensityErrors density;  // of the start-of-step state (always measured: divergence test)
  // The fluid's force on each body under the accepted solve (wall_force plus the no-slip walls'
  // viscous reaction), on steps the observer measured; empty otherwise.
  std::vector<double> wall_force;
};

// Called in the middle of a step with the start-of-step state (after neighbours and density).
template <int D>
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void observe(const State<D>& s, const DensityErrors& e) = 0;
};

template <int D>
class Solver {
 public:
  virtual ~Solver() = default;
  // One step; never overridden.
  StepResult step(State<D>& s, const TimeStepRule& rule, StepObserver<D>* observer);
  // Every resolved parameter, as recorded in the result.
  virtual Json parameters() const = 0;
  virtual std::string name() const = 0;
  // Whether solve_pressure iterates (iteration adaptation applies); WCSPH does not.
  virtual bool iterative() const { return true; }
  // The dt this solver would take for the state's current velocities (for `sphbench check`).
  Real choose_dt(const State<D>& s, const TimeStepRule& rule) const;
  // The step without the carried cap: the fixed step, or (adaptive) min(dt_max, cfl_step, the
  // solver's bound), with a_max the largest non-pressure acceleration [m/s^2].
  Real uncapped_dt(const State<D>& s, const TimeStepRule& rule, Real a_max) const;
  // The cap on dt carried from the previous steps by iteration adaptation and step rejection
  // (+inf when none).
  double dt_cap() const { return m_dt_cap; }

 protected:
  // Fills m_a_pressure (pressure acceleration per fluid particle) and s.fluid.p for this step.
  // On entry s.fluid.rho holds the start-of-step density and m_a_other the non-pressure
  // acceleration (gravity + viscosity).
  virtual void solve_pressure(State<D>& s, Real dt, PressureReport& report) = 0;
  // Extra bound on dt (e.g. the speed of sound); +inf when none.
  virtual Real dt_bound(const State<D>&, Real /*v_max*/, const TimeStepRule&) const {
    return std::numeric_limits<Real>::infinity();
  }

  std::vector<Vec<D>> m_a_other;     // non-pressure acceleration [m/s^2]
  std::vector<Vec<D>> m_a_pressure;  // pressure acceleration [m/s^2]
  StepGradients<D> m_grad;           // the step's kernel gradients at the start-of-step positions
  std::vector<Real> m_pass_scratch;  // p / rho^2 per particle, for the pressure-force pass
  WallPressureField<D> m_walls;      // the walls' pressure (boundary.pressure = extrapolate)
  // Set by solve_pressure before it returns: pr = p / rho^2 per fluid particle of the pressure
  // acceleration it leaves in m_a_pressure (the sum of every solve of the step), and the
  // density pr was made with (what the wall force and the walls' pressure are measured from).
  const Real* m_final_pr = nullptr;
  const Real* m_final_rho = nullptr;

  // The walls' pr_b for a pressure-force pass of pr (rho as WallPressureField::update), or
  // nullptr under the mirror.
  const Real* wall_pr(const State<D>& s, const Real* pr, const Real* rho, bool hydrostatic = true) {
    return s.wall_pressure == WallPressureMode::extrapolate ? m_walls.update(s, pr, rho, hydrostatic) : nullptr;
  }
  // pressure_force of pr with the walls of s.wall_pressure.
  template <class Then>
  void pressure_force_walls(const State<D>& s, const Real* pr, const Real* rho, Vec<D>* a, Then&& then) {
    pressure_force(s, m_grad, pr, wall_pr(s, pr, rho), a, then);
  }

 private:
  // free_dt (uncapped_dt) under the carried cap and its floor (adaptive steps only).
  Real carried_dt(Real free_dt, const TimeStepRule& rule) const;
  // carried_dt, shortened to the next stop.
  Real capped_dt(Real free_dt, const State<D>& s, const TimeStepRule& rule) const;

  double m_dt_cap = std::numeric_limits<double>::infinity();
  bool m_started = false;  // a step was taken (iteration adaptation's first step)
  std::vector<Real> m_p_saved;  // the pressure before a solve, restored when it is rejected
};

}  // namespace sph
