#pragma once
// The predictor-corrector base shared by classic PCISPH and the paper's improved-splash
// PCISPH. It owns the whole loop (predict v*, x*, rho* over the start-of-step neighbour lists;
// density error; pressure update clamped at zero; new pressure acceleration; stop rule); a leaf
// supplies only the density-error term and the pressure update.
//
// Loop [SP09 Alg. 1], p = 0 and a_p = 0 at the start of each step:
//   v* = v + dt (a_other + a_p);  x* = x + dt v*;  rho* = rho(x*) (fluid + boundary)
//   rho_err = error_term(...);  p = max(0, update(p, delta rho_err))
//   a_p = -sum_j m (p_i/rho*_i^2 + p_j/rho*_j^2) gradW_ij - boundary term, at the start-of-step x
// until at least min_iterations are done and the stop rule's compression max(rho_err_i, 0) / rho0
// (mean over the fluid, or the largest: stop_rule) is at most max_density_error, or
// max_iterations are reached (the skeleton of solvers/iteration.hpp). An iteration is four passes, two of them over the lists: the
// density (with the leaf's divergence when it needs it); the leaf's error; the pressure update
// fused with p/rho*^2 and the stop rule's mean and largest; the pressure force (from the step's gradients,
// StepGradients: no kernel evaluation) fused with the next iteration's prediction.
// delta = -1 / (beta (-S.S - sum gradW.gradW)), beta = 2 (dt m / rho0)^2, on the prototype
// particle's full lattice, recomputed whenever dt changes [SP09 eq. 8].
// References: [SP09] Solenthaler & Pajarola 2009, "Predictive-corrective incompressible SPH";
//             [NLL24] Niu, Lin, Li 2024 (the improved error term).
#include "solvers/iteration.hpp"
#include "solvers/registry.hpp"

namespace sph {

// The prototype sums of [SP09 eq. 8]: S.S + sum_j gradW_j . gradW_j over the full lattice.
template <int D>
Real pcisph_gradient_sum(const Kernel<D>& K, Real dx);

// The implicit solvers' floor on pressure_diagonal's D_i: a millionth of D_i of a particle inside
// the rest lattice (S = B = 0: m^2 sum_j |gradW_j|^2); below it a particle has no neighbours to
// push against and gets no pressure (IISPH, DFSPH).
template <int D>
double pressure_diagonal_floor(const State<D>& s) {
  return 1e-6 * double(s.mass) * double(s.mass) * double(pcisph_gradient_sum<D>(s.kernel, s.dx));
}

// delta for a time step dt [SP09 eq. 8].
inline double pcisph_delta(double gradient_sum, double dt, double mass, double rho0) {
  const double beta = 2.0 * (dt * mass / rho0) * (dt * mass / rho0);
  return 1.0 / (beta * gradient_sum);
}

// Parameters common to the family (min_iterations, max_iterations, max_density_error, stop_rule).
std::vector<ParamSpec> pcisph_common_params();
void pcisph_check_parameters(const Json& params);

template <int D>
class PredictorCorrector : public Solver<D> {
 public:
  PredictorCorrector(const Json& params, const State<D>& s);
  Json parameters() const override;
  double delta() const { return m_delta; }

 protected:
  // The leaf's density error per fluid particle from the predicted state (m_x_pred, m_v_pred,
  // m_rho_pred), written to err. May fill report.divergence_fraction.
  virtual void density_error(const State<D>& s, Real dt, Real* err, PressureReport& report) = 0;
  // true: p = delta rho_err (assignment); false: p += delta rho_err (accumulation, [SP09]).
  // Read once per iteration; the update itself is one expression in the base for every leaf.
  virtual bool assign_pressure() const { return false; }
  virtual Json leaf_parameters() const { return Json::object(); }
  // true: the leaf's error term needs the predicted velocity divergence, m_div_pred (computed
  // with the predicted density in one pass, compute_density_and_divergence).
  virtual bool needs_divergence() const { return false; }

  std::vector<Vec<D>> m_x_pred, m_v_pred;
  std::vector<Real> m_rho_pred, m_err;
  std::vector<Real> m_div_pred;  // only when needs_divergence()

 private:
  void solve_pressure(State<D>& s, Real dt, PressureReport& report) final;
  IterationControl m_control;
  double m_gradient_sum;
  double m_delta = 0, m_delta_dt = -1;
};

}  // namespace sph
