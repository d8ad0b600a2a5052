#include "solvers/pcisph_base.hpp"

#include "common/setup.hpp"
#include "common/sph_passes.hpp"

namespace sph {

template <int D>
Real pcisph_gradient_sum(const Kernel<D>& K, Real dx) {
  Vec<D> S = Vec<D>::Zero();
  double sq = 0;
  for (auto& xj : prototype_neighbours<D>(dx, K.h)) {
    const Vec<D> xij = -xj;  // x_0 - x_j with x_0 = 0
    const Vec<D> g = K.gradW(xij, xij.norm());
    S += g;
    sq += double(g.dot(g));
  }
  return Real(double(S.dot(S)) + sq);
}

namespace {
const IterationDefaults pcisph_iteration{"", "max_density_error",
                                         "stop when the stop rule's max(rho_err, 0)/rho0 is at most this", 3, 100, 1e-4};
}  // namespace

std::vector<ParamSpec> pcisph_common_params() { return iteration_params(pcisph_iteration); }
void pcisph_check_parameters(const Json& params) { read_iteration_control(params, pcisph_iteration); }

template <int D>
PredictorCorrector<D>::PredictorCorrector(const Json& params, const State<D>& s)
    : m_control(read_iteration_control(params, pcisph_iteration)), m_gradient_sum(pcisph_gradient_sum<D>(s.kernel, s.dx)) {}

template <int D>
Json PredictorCorrector<D>::parameters() const {
  Json p;
  write_iteration_control(p, m_control, pcisph_iteration);
  const Json leaf = leaf_parameters();
  for (auto it = leaf.begin(); it != leaf.end(); ++it) p[it.key()] = it.value();
  return p;
}

template <int D>
void PredictorCorrector<D>::solve_pressure(State<D>& s, Real dt, PressureReport& report) {
  const Index n = s.fluid.size();
  if (double(dt) != m_delta_dt) {
    m_delta = pcisph_delta(m_gradient_sum, dt, s.mass, s.rho0);
    m_delta_dt = dt;
  }
  const Real delta = Real(m_delta);
  m_x_pred.resize(size_t(n));
  m_v_pred.resize(size_t(n));
  m_rho_pred.resize(size_t(n));
  m_err.resize(size_t(n));
  const bool divergence = needs_divergence();
  if (divergence) m_div_pred.resize(size_t(n));
  Real* p = s.fluid.p.data();
  Vec<D>* a_p = this->m_a_pressure.data();
  const Vec<D>* a_other = this->m_a_other.data();
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* v = s.fluid.v.data();
  const Real inv_rho0 = Real(1) / s.rho0;
  const Real keep = assign_pressure() ? Real(0) : Real(1);
  Vec<D>* x_pred = m_x_pred.data();
  Vec<D>* v_pred = m_v_pred.data();
  const Real* rho_pred = m_rho_pred.data();
  const Real* err = m_err.data();
  this->m_pass_scratch.resize(size_t(n));
  Real* pr = this->m_pass_scratch.data();
  // v* and x* from the current a_p; runs inside the pressure-force pass (slot i only).
  const auto predict = [&](Index i) {
    v_pred[i] = v[i] + dt * (a_other[i] + a_p[i]);
    x_pred[i] = x[i] + dt * v_pred[i];
  };
  parallel_for(n, [&](Index i) {  // p = 0 and a_p = 0 at the start of each step
    p[i] = 0;
    a_p[i].setZero();
    predict(i);
  });
  const auto step = [&] {
    if (divergence)
      compute_density_and_divergence(s, x_pred, v_pred, m_rho_pred.data(), m_div_pred.data());
    else
      compute_density(s, x_pred, m_rho_pred.data());
    density_error(s, dt, m_err.data(), report);
    // One pass: the pressure update, p/rho*^2 for the force pass, and the stop rule's mean and
    // largest compression.
    const SumsAndMax<1> e = deterministic_reduce(n, SumsAndMax<1>{}, [&](SumsAndMax<1>& a, Index i) {
      p[i] = std::max(Real(0), keep * p[i] + delta * err[i]);
      pr[i] = p[i] / (rho_pred[i] * rho_pred[i]);
      const double c = double(std::max(err[i], Real(0)) * inv_rho0);
      a.sum[0] += c;
      a.max = std::max(a.max, c);
    });
    return IterationError{e.sum[0] / double(std::max<Index>(n, 1)), e.max};
  };
  // a_p from the new pressures at the start-of-step x; unless this was the last iteration,
  // the next iteration's v* and x* in the same loop.
  const auto finish = [&](bool last) {
    if (last)
      this->pressure_force_walls(s, pr, rho_pred, a_p, [](Index) {});
    else
      this->pressure_force_walls(s, pr, rho_pred, a_p, predict);
  };
  const IterationOutcome o = iterate(m_control, step, finish);
  // The density of this step's end is predicted by the last iteration; the shared rho keeps
  // the start-of-step value (it is what the metrics measure).
  report.iterations = o.iterations;
  report.solver_error = o.error;
  report.max_iterations_hit = o.max_iterations_hit;
  report.iteration_diverged = o.diverged;
  report.compression_max = o.last.max;
  this->m_final_pr = pr;
  this->m_final_rho = rho_pred;
}

template class PredictorCorrector<2>;
template class PredictorCorrector<3>;
template Real pcisph_gradient_sum<2>(const Kernel<2>&, Real);
template Real pcisph_gradient_sum<3>(const Kernel<3>&, Real);

}  // namespace sph
