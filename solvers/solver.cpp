#include "solvers/solver.hpp"

#include <algorithm>
#include <chrono>

#include "common/sph_passes.hpp"

namespace sph {

PhaseSeconds& PhaseSeconds::operator+=(const PhaseSeconds& o) {
  neighbour_search += o.neighbour_search;
  non_pressure += o.non_pressure;
  pressure_solve += o.pressure_solve;
  integrate += o.integrate;
  measure += o.measure;
  return *this;
}

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point& t0) {
  const auto t1 = Clock::now();
  const double s = std::chrono::duration<double>(t1 - t0).count();
  t0 = t1;
  return s;
}
}  // namespace

template <int D>
Real Solver<D>::uncapped_dt(const State<D>& s, const TimeStepRule& rule, Real a_max) const {
  if (rule.fixed) return rule.dt_fixed;
  const Real vmax = max_speed(s);
  const double cfl = cfl_step(rule.cfl, s.dx, vmax, a_max);
  const Real dt = Real(std::min(double(rule.dt_max), cfl));
  return std::min(dt, dt_bound(s, vmax, rule));
}

template <int D>
Real Solver<D>::carried_dt(Real free_dt, const TimeStepRule& rule) const {
  if (rule.fixed) return free_dt;
  return Real(std::min(double(free_dt), std::max(m_dt_cap, rule.min_step_fraction * double(free_dt))));
}

template <int D>
Real Solver<D>::capped_dt(Real free_dt, const State<D>& s, const TimeStepRule& rule) const {
  const Real dt = carried_dt(free_dt, rule);
  // The step to the next stop, in double: the state lands on it exactly (step()).
  if (step_reaches_stop(s.t, dt, rule.t_stop)) return Real(rule.t_stop - s.t);
  return rule.fixed ? dt : Real(stop_split_dt(s.t, dt, rule.t_stop));
}

template <int D>
Real Solver<D>::choose_dt(const State<D>& s, const TimeStepRule& rule) const {
  // Before a step the non-pressure acceleration is not computed: gravity stands for it (the
  // viscosity of a fluid at rest is zero).
  return capped_dt(uncapped_dt(s, rule, s.gravity.norm()), s, rule);
}

template <int D>
StepResult Solver<D>::step(State<D>& s, const TimeStepRule& rule, StepObserver<D>* observer) {
  SPH_CHECK(rule.t_stop > s.t, "the step's stop time " + std::to_string(rule.t_stop) + " is not after t = " +
                                   std::to_string(s.t));
  StepResult r;
  auto t0 = Clock::now();
  r.reason = position_divergence(s);
  if (!r.reason.empty()) {
    r.diverged = true;
    return r;
  }
  s.update_neighbours();
  r.seconds.neighbour_search = since(t0);

  compute_density_and_gradients(s, m_grad);
  gradient_corrections(s, m_grad);
  if (s.wall_pressure == WallPressureMode::extrapolate) m_walls.prepare(s);
  r.seconds.non_pressure = since(t0);

  r.density = density_errors(s);
  r.reason = density_divergence(s, r.density);
  if (!r.reason.empty()) {
    r.diverged = true;
    r.seconds.measure = since(t0);
    return r;
  }
  if (observer) observer->observe(s, r.density);
  r.seconds.measure = since(t0);

  const Index n = s.fluid.size();
  m_a_other.resize(size_t(n));
  m_a_pressure.resize(size_t(n));
  non_pressure_acceleration(s, m_grad, m_a_other.data());
  // The step before the carried cap: the step's dt, and the floor of its rejections.
  const Real a_max = rule.fixed ? Real(0) : largest_norm(n, m_a_other.data());
  const Real free_dt = uncapped_dt(s, rule, a_max);
  const bool adapts = !rule.fixed && rule.adapt_iterations && iterative();
  if (adapts && !m_started) m_dt_cap = rule.first_step_fraction * double(free_dt);
  m_started = true;
  r.dt = capped_dt(free_dt, s, rule);
  // The step before it was shortened to a stop: what iteration adaptation scales.
  const double dt_unstopped = carried_dt(free_dt, rule);
  r.seconds.non_pressure += since(t0);

  // Step rejection (adaptive steps only): a failed solve is repeated at half the step from the
  // pressure it started with; the neighbour lists, density and non-pressure forces do not
  // depend on dt. The last try is kept whatever it gives.
  const bool may_reject = !rule.fixed && rule.max_rejections > 0;
  if (may_reject) m_p_saved.assign(s.fluid.p.begin(), s.fluid.p.end());
  int rejections = 0, rejected_iterations = 0;
  // No try below 2^-max_rejections of the step the rule takes without rejection's cap: the
  // rejections of one step and of the steps after it do not compound.
  const double dt_floor = may_reject ? std::ldexp(double(free_dt), -rule.max_rejections) : 0.0;
  while (true) {
    r.pressure = PressureReport{};
    solve_pressure(s, r.dt, r.pressure);
    // Failed: the iteration diverged, or the step carries the largest compression above the
    // bound and it is the step's doing: the compression the step adds (predicted minus the
    // start-of-step largest) is at least the excess, i.e. the state is within the bound and a
    // shorter step can get back under it. A compression the state already has is not undone by a shorter step:
    // repeating the solve would only shrink dt, and an incompressible solve removes the state's
    // error within the step at a velocity that grows as dt shrinks (measured on dam_break_2d at
    // 10,000 particles: the state sat at 5.0%, each step was halved six times, dt compounded
    // down to 1e-10 s and the fluid exploded at 3e5 m/s). A slowly converging solve at
    // max_iterations is kept (and counted in max_iterations_hit).
    const double excess = r.pressure.compression_max - rule.reject_compression;
    const double added = r.pressure.compression_max - r.density.max;
    // Or the step would end the run: integrating it would throw a particle past the speed
    // limit or out of the container (position_divergence at the next step). A solve that passed
    // both tests above can do that where its fixed point does not exist (the paper's term at
    // tight tolerances, docs/physics_notes.md); measured on stability.json's dam_break_2d
    // (pcisph_splash, CFL 0.5, seed 2: a particle at 194 m/s at 0.51 s).
    // A run that ends ok never meets it, so it changes only runs that diverged before.
    const bool failed = r.pressure.iteration_diverged ||
                        (excess > 0 && added >= excess) ||
                        (may_reject && integration_would_diverge(s, m_a_other.data(), m_a_pressure.data(), r.dt));
    if (!may_reject || !failed || rejections >= rule.max_rejections || 0.5 * double(r.dt) < dt_floor * (1 - 1e-6)) break;
    ++rejections;
    rejected_iterations += r.pressure.iterations;
    std::copy(m_p_saved.begin(), m_p_saved.end(), s.fluid.p.begin());
    r.dt = Real(0.5) * r.dt;
  }
  r.pressure.rejections = rejections;
  r.pressure.rejected_iterations = rejected_iterations;
  // The cap carried to the next step: the accepted step after a rejection; else, under
  // iteration adaptation, this step scaled by its iteration count; else rejection's regrowth.
  const double taken = rejections > 0 ? double(r.dt) : dt_unstopped;
  if (rejections > 0)
    m_dt_cap = double(r.dt);
  else if (adapts)
    m_dt_cap = r.pressure.iterations > rule.iterations_high  ? rule.iteration_shrink * taken
               : r.pressure.iterations < rule.iterations_low ? rule.iteration_growth * taken
                                                             : taken;
  else if (may_reject)
    m_dt_cap = std::min(m_dt_cap * rule.dt_growth, 1e30);
  r.seconds.pressure_solve = since(t0);
  if (observer) {
    SPH_CHECK(m_final_pr && m_final_rho, "the solver did not name the pressure it applied");
    r.wall_force = wall_force(s, m_grad, m_final_pr, wall_pr(s, m_final_pr, m_final_rho));
    r.seconds.measure += since(t0);
  }

  integrate(s, m_a_other.data(), m_a_pressure.data(), r.dt);
  s.t = step_reaches_stop(s.t, r.dt, rule.t_stop) ? rule.t_stop : s.t + r.dt;
  s.step += 1;
  r.seconds.integrate = since(t0);
  return r;
}

template <int D>
std::vector<double> wall_force(const State<D>& s, const StepGradients<D>& grad, const Real* pr, const Real* pr_wall) {
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  std::vector<double> f(size_t(s.boundary.bodies) * D, 0.0);
  const Real* psi = s.boundary.psi.data();
  const Index* body = s.boundary.body.data();
  const Real* g = grad.fb.data();
  // One sequential pass over the fluid-boundary pairs, in list order: deterministic. Under the
  // corrected gradient each pair's force on i carries i's L_i (pressure_force), under the
  // normalised one l_i; its reaction too.
  const bool corrected = !grad.L.empty(), normalised = !grad.l.empty();
  for (Index i = 0; i < s.fluid.size(); ++i)
    for_pairs(s.fb, i, s.fluid.x[i], s.boundary.x.data(), [&](Index k, Index b, const Vec<D>& xib) {
      const double c = double(s.mass) * double(psi[b]) * double(pr[i] + (pr_wall ? pr_wall[b] : pr[i])) * double(g[k]);
      const Vec<D> dir = corrected ? Vec<D>(grad.L[size_t(i)] * xib) : normalised ? Vec<D>(grad.l[size_t(i)] * xib) : xib;
      double* fb = f.data() + size_t(body[b]) * D;
      for (int d = 0; d < D; ++d) fb[d] += c * double(dir[d]);
    });
  if (s.no_slip && s.viscosity != Real(0)) {
    const std::vector<double> viscous = wall_viscous_force(s, grad);
    for (size_t k = 0; k < f.size(); ++k) f[k] += viscous[k];
  }
  return f;
}

template <int D>
std::vector<double> wall_viscous_force(const State<D>& s, const StepGradients<D>& grad) {
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  std::vector<double> f(size_t(s.boundary.bodies) * D, 0.0);
  if (!s.no_slip || s.viscosity == Real(0)) return f;
  const double coef = double(2 * (D + 2)) * double(s.viscosity);
  const double eps = 0.01 * double(s.h) * double(s.h);
  const Real* psi = s.boundary.psi.data();
  const Index* body = s.boundary.body.data();
  const Real* g = grad.fb.data();
  for (Index i = 0; i < s.fluid.size(); ++i) {
    const Vec<D>& vi = s.fluid.v[i];
    const double mi_over_rho = double(s.mass) / double(s.fluid.rho[i]);
    for_pairs(s.fb, i, s.fluid.x[i], s.boundary.x.data(), [&](Index k, Index b, const Vec<D>& xib) {
      const double c = -coef * mi_over_rho * double(psi[b]) * double(vi.dot(xib)) / (double(xib.squaredNorm()) + eps) * double(g[k]);
      double* fb = f.data() + size_t(body[b]) * D;
      for (int d = 0; d < D; ++d) fb[d] += c * double(xib[d]);
    });
  }
  return f;
}

template std::vector<double> wall_viscous_force<2>(const State<2>&, const StepGradients<2>&);
template std::vector<double> wall_viscous_force<3>(const State<3>&, const StepGradients<3>&);
template std::vector<double> wall_force<2>(const State<2>&, const StepGradients<2>&, const Real*, const Real*);
template std::vector<double> wall_force<3>(const State<3>&, const StepGradients<3>&, const Real*, const Real*);

template class Solver<2>;
template class Solver<3>;

}  // namespace sph
