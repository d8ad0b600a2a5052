#pragma once
// The shared SPH passes. Every pass walks the neighbour lists through for_neighbours (xij and
// rij computed once per pair) or for_pairs (xij and the pair's slot, for the passes that read
// the step's kernel gradients): parallel over fluid particles i, the caller's per-pair lambda
// inlined, writes to slot i only. Positions are a parameter of the density passes, so
// predicted-position passes reuse the start-of-step lists.
// References: [Mon05] Monaghan 2005 (SPH, artificial viscosity);
//             [AIAT12] Akinci et al. 2012 (boundary handling);
//             [BT07] Becker & Teschner 2007.
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <vector>

#include "common/input_error.hpp"
#include "common/parallel.hpp"
#include "common/state.hpp"

namespace sph {

// Calls f(j, xij, rij) for every neighbour j of particle i in `list`, xij = xi - xj[j].
template <int D, class F>
inline void for_neighbours(const NeighbourList& list, Index i, const Vec<D>& xi, const Vec<D>* xj, F&& f) {
  const Index* idx = list.indices.data();
  for (Index k = list.offsets[i], end = list.offsets[i + 1]; k < end; ++k) {
    const Index j = idx[k];
    const Vec<D> xij = xi - xj[j];
    const Real rij = xij.norm();
    f(j, xij, rij);
  }
}

// Calls f(k, j, xij) for every neighbour j of particle i in `list`, k the pair's slot in
// list.indices: the loop of the passes that read a per-pair value computed earlier (no distance).
template <int D, class F>
inline void for_pairs(const NeighbourList& list, Index i, const Vec<D>& xi, const Vec<D>* xj, F&& f) {
  const Index* idx = list.indices.data();
  for (Index k = list.offsets[i], end = list.offsets[i + 1]; k < end; ++k) {
    const Index j = idx[k];
    f(k, j, (xi - xj[j]).eval());
  }
}

// Kernel gradients of the start-of-step pairs. The viscosity pass and every pressure-force pass
// of a step walk the same lists at the same positions (the start-of-step x), so dW/dr / r of
// each fluid pair and the boundary's gradient sum are evaluated once per step, in the
// start-of-step density pass, instead of once per pass.
template <int D>
struct StepGradients {
  std::vector<Real> ff;          // dW/dr / r of each fluid pair at x, parallel to State::ff.indices
  std::vector<Vec<D>> boundary;  // sum_b psi_b gradW_ib at x, per fluid particle
  std::vector<Real> fb;          // dW/dr / r of each fluid-boundary pair at x, parallel to State::fb.indices
  // physics.pressure_gradient = corrected: the correction matrix L_i per fluid particle
  // (correction_matrices); = normalised: its isotropic part, the factor l_i per fluid particle
  // (normalisation_factors). Both empty under the standard gradient; at most one is filled.
  std::vector<Eigen::Matrix<Real, D, D>> L;
  std::vector<Real> l;

  // Whether these are sized for s's current lists (a list rebuild without a new density pass
  // leaves them stale; this catches it whenever the pair count changed).
  bool fits(const State<D>& s) const {
    return ff.size() == s.ff.total() && fb.size() == s.fb.total() && boundary.size() == size_t(s.fluid.size());
  }
};

// The density pass: rho_i = sum_j m W_ij + sum_b psi_b W_ib, self included. The same walk over
// the lists can also compute, by template argument (no branch per pair):
//  - Extra::divergence: the velocity divergence term of the improved-splash error [NLL24 eq. 18]
//      div_i = sum_j m (v_i - v_j) . gradW_ij + sum_b psi_b v_i . gradW_ib   (v_b = 0);
//  - Extra::gradients: the step's StepGradients (at the start-of-step positions).
// rho is the same sum in every mode (to rounding: g++ contracts the multiply-adds of each
// instantiation differently, so a mode's rho may differ from another's in the last bits).
// The kernel's type is fixed before the loop (Kernel::visit).
enum class DensityExtra { none, divergence, gradients };

template <int D, DensityExtra Extra>
inline void density_pass(const State<D>& s, const Vec<D>* x, const Vec<D>* v, Real* rho, Real* div,
                         StepGradients<D>* grad) {
  constexpr bool with_div = Extra == DensityExtra::divergence;
  constexpr bool with_grad = Extra == DensityExtra::gradients;
  const Vec<D>* xb = s.boundary.x.data();
  const Real* psi = s.boundary.psi.data();
  const Real W0 = s.kernel.W0();
  Real* g_ff = nullptr;
  Real* g_fb = nullptr;
  Vec<D>* g_b = nullptr;
  if constexpr (with_grad) {
    grad->ff.resize(s.ff.total());
    grad->fb.resize(s.fb.total());
    grad->boundary.resize(size_t(s.fluid.size()));
    g_ff = grad->ff.data();
    g_fb = grad->fb.data();
    g_b = grad->boundary.data();
  }
  s.kernel.visit([&](const auto& K) {
    parallel_for(s.fluid.size(), [&](Index i) {
      Real fluid = W0, fluid_div = 0;
      Index k = s.ff.offsets[i];  // the pair's slot (for_neighbours walks the row in order)
      for_neighbours(s.ff, i, x[i], x, [&](Index j, const Vec<D>& xij, Real rij) {
        fluid += K.W(rij);
        if constexpr (with_div) fluid_div += (v[i] - v[j]).dot(xij) * K.dW_over_r(rij);  // one product, not three
        if constexpr (with_grad) g_ff[k++] = K.dW_over_r(rij);
      });
      Real bnd = 0, bnd_div = 0;
      Vec<D> bnd_grad = Vec<D>::Zero();
      Index kb = s.fb.offsets[i];
      for_neighbours(s.fb, i, x[i], xb, [&](Index b, const Vec<D>& xib, Real rib) {
        bnd += psi[b] * K.W(rib);
        if constexpr (with_div) bnd_div += (psi[b] * K.dW_over_r(rib)) * v[i].dot(xib);
        if constexpr (with_grad) {
          const Real g = K.dW_over_r(rib);
          g_fb[kb++] = g;
          bnd_grad += (psi[b] * g) * xib;
        }
      });
      rho[i] = s.mass * fluid + bnd;
      if constexpr (with_div) div[i] = s.mass * fluid_div + bnd_div;
      if constexpr (with_grad) g_b[i] = bnd_grad;
    });
  });
}

// The kernel gradient correction of Bonet & Lok 1999 (Comput. Methods Appl. Mech. Engrg. 180,
// eq. 27; Randles & Libersky 1996): L_i = A_i^-1 with
//   A_i = sum_j V_j gradW_ij (x_j - x_i)^T + sum_b V_b gradW_ib (x_b - x_i)^T
//       = -sum_j V_j (dW/dr / r) x_ij x_ij^T - sum_b V_b (dW/dr / r) x_ib x_ib^T,  V_j = m / rho_j,
// so that sum_j V_j (f_j - f_i) L_i gradW_ij is the exact gradient of a linear field f on any
// arrangement (A_i is I on a complete lattice to the kernel's discretisation error: 1.013 for
// the 2D cubic spline at h = 2 dx). The pressure passes apply (L_i + L_j) / 2 to a fluid pair's
// gradient (pressure_force_pass) and L_i to a wall pair's.
// Where the support is incomplete (the free surface, a splash) A_i is singular or nearly so:
// there L_i = I, decided by A_i's smallest eigenvalue against 0.5, the completeness threshold
// of the probes (metrics.hpp, DualSPHysics' kclimit), not tuned. The implicit solvers'
// diagonals (pressure_diagonal, PCISPH's delta) keep the standard gradient: they scale the
// iteration's steps, while its fixed point is set by the corrected force it applies.
// The normalised gradient (physics.pressure_gradient = normalised) keeps only the isotropic part
// of L_i: the factor l_i = d / tr(A_i), so that a fluid pair's gradient is gradW_ij times
// (l_i + l_j) / 2 and a wall pair's times l_i. The pair force stays along x_ij, equal and
// opposite: linear and angular momentum are conserved, and the pressure force keeps the
// symmetric form's structure (a scalar field times the standard gradient), where L_i's
// anisotropic part turns pair forces off the line of centres. What it corrects is the
// arrangement's isotropic moment error: a tank at rest settles into a near-hexagonal packing
// whose A is 0.978 I in 2D (cubic spline, h = 2 dx; 1.013 I on the square lattice), so that the
// standard gradient is 2.2% weak and the fluid holds a pressure that much steeper than
// hydrostatic. Where the support is incomplete l_i = 1, by the same test on A_i's smallest
// eigenvalue as L_i. docs/physics_notes.md gives the measurements.
// Whether a symmetric matrix's smallest eigenvalue is at least `bound`. Gershgorin's discs
// decide most cases without the eigenvalues: every eigenvalue is at least min_k (A_kk -
// sum_{l != k} |A_kl|), and the smallest is at most the smallest diagonal entry; only between
// the two are they computed (Eigen's closed form, whose acos and cos cost more than the pair
// walk of A_i: 0.6 of DFSPH's 5.6 s on dam_break_splish_3d when taken for every particle).
template <int D>
inline bool smallest_eigenvalue_at_least(const Eigen::Matrix<Real, D, D>& A, Real bound) {
  Real disc = std::numeric_limits<Real>::infinity(), diagonal = disc;
  for (int k = 0; k < D; ++k) {
    Real off = 0;
    for (int l = 0; l < D; ++l)
      if (l != k) off += std::abs(A(k, l));
    disc = std::min(disc, A(k, k) - off);
    diagonal = std::min(diagonal, A(k, k));
  }
  if (disc >= bound) return true;
  if (diagonal < bound) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<Real, D, D>> eig;
  eig.computeDirect(A, Eigen::EigenvaluesOnly);
  return eig.eigenvalues().minCoeff() >= bound;
}

// A_i from the step's gradients and the start-of-step density, and what to do with it; one pass.
template <int D, class F>
inline void for_moment_matrices(const State<D>& s, const StepGradients<D>& grad, F&& f) {
  using Mat = Eigen::Matrix<Real, D, D>;
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* xb = s.boundary.x.data();
  const Real* rho = s.fluid.rho.data();
  const Real* vol = s.boundary.volume.data();
  const Real* g = grad.ff.data();
  const Real* gfb = grad.fb.data();
  parallel_for(s.fluid.size(), [&](Index i) {
    Mat A = Mat::Zero();
    for_pairs(s.ff, i, x[i], x, [&](Index k, Index j, const Vec<D>& xij) { A.noalias() -= (s.mass / rho[j] * g[k]) * (xij * xij.transpose()); });
    for_pairs(s.fb, i, x[i], xb, [&](Index k, Index b, const Vec<D>& xib) { A.noalias() -= (vol[b] * gfb[k]) * (xib * xib.transpose()); });
    f(i, A, smallest_eigenvalue_at_least(A, Real(0.5)));  // complete: the threshold above
  });
}

template <int D>
inline void correction_matrices(const State<D>& s, StepGradients<D>& grad) {
  using Mat = Eigen::Matrix<Real, D, D>;
  grad.l.clear();
  grad.L.resize(size_t(s.fluid.size()));
  Mat* L = grad.L.data();
  for_moment_matrices(s, grad, [&](Index i, const Mat& A, bool complete) { L[i] = complete ? Mat(A.inverse()) : Mat(Mat::Identity()); });
}

template <int D>
inline void normalisation_factors(const State<D>& s, StepGradients<D>& grad) {
  using Mat = Eigen::Matrix<Real, D, D>;
  grad.L.clear();
  grad.l.resize(size_t(s.fluid.size()));
  Real* l = grad.l.data();
  for_moment_matrices(s, grad, [&](Index i, const Mat& A, bool complete) { l[i] = complete ? Real(D) / A.trace() : Real(1); });
}

// The step's correction for s.pressure_gradient (none, L_i or l_i), after the density pass.
template <int D>
inline void gradient_corrections(const State<D>& s, StepGradients<D>& grad) {
  switch (s.pressure_gradient) {
    case PressureGradient::corrected: correction_matrices(s, grad); break;
    case PressureGradient::normalised: normalisation_factors(s, grad); break;
    case PressureGradient::standard: grad.L.clear(); grad.l.clear(); break;
  }
}

template <int D>
inline void compute_density(const State<D>& s, const Vec<D>* x, Real* rho) {
  density_pass<D, DensityExtra::none>(s, x, nullptr, rho, nullptr, nullptr);
}

template <int D>
inline void compute_density_and_divergence(const State<D>& s, const Vec<D>* x, const Vec<D>* v, Real* rho, Real* div) {
  density_pass<D, DensityExtra::divergence>(s, x, v, rho, div, nullptr);
}

// rho at the start-of-step positions (into s.fluid.rho) and the step's gradients, one pass.
template <int D>
inline void compute_density_and_gradients(State<D>& s, StepGradients<D>& grad) {
  density_pass<D, DensityExtra::gradients>(s, s.fluid.x.data(), nullptr, s.fluid.rho.data(), nullptr, &grad);
}

// a_i = g + 2(d+2) nu sum_j (m/rho_ij) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) gradW_ij  [Mon05]
// with rho_ij = (rho_i + rho_j) / 2. DESIGN writes rho_j; the pair-averaged density makes each
// pair's forces equal and opposite, so that total momentum is conserved, and equals rho_j
// wherever the density is uniform. No-slip walls (boundary.slip = no_slip; free_slip is the default) add
// the same term over the wall particles, static (v_b = 0), with psi_b for m and rho_i for
// rho_ib: + 2(d+2) nu sum_b (psi_b/rho_i) (v_i . x_ib) / (|x_ib|^2 + 0.01 h^2) gradW_ib, the
// viscous sum over all neighbours as DualSPHysics' artificial viscosity and the reference
// library's boundary viscosity take it; its reaction is the viscous part of the wall force
// (wall_force in solvers/solver.hpp). free_slip leaves it out (the walls carry pressure only).
template <int D>
inline void non_pressure_acceleration(const State<D>& s, const StepGradients<D>& grad, Vec<D>* a) {
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* v = s.fluid.v.data();
  const Real* rho = s.fluid.rho.data();
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  const Real* g = grad.ff.data();
  const Real coef = Real(2 * (D + 2)) * s.viscosity * s.mass;
  const Real eps = Real(0.01) * s.h * s.h;
  const Vec<D>* xb = s.boundary.x.data();
  const Real* psi = s.boundary.psi.data();
  const Real* gfb = grad.fb.data();
  const bool walls = s.no_slip && coef != Real(0);
  const Real inv_mass = Real(1) / s.mass;
  parallel_for(s.fluid.size(), [&](Index i) {
    Vec<D> visc = Vec<D>::Zero();
    if (coef != Real(0))
      for_pairs(s.ff, i, x[i], x, [&](Index k, Index j, const Vec<D>& xij) {
        const Real vx = (v[i] - v[j]).dot(xij);
        visc += (Real(2) * vx / ((rho[i] + rho[j]) * (xij.squaredNorm() + eps))) * (xij * g[k]);
      });
    if (walls) {
      Vec<D> wall = Vec<D>::Zero();
      for_pairs(s.fb, i, x[i], xb, [&](Index k, Index b, const Vec<D>& xib) {
        wall += (psi[b] * v[i].dot(xib) / (xib.squaredNorm() + eps)) * (xib * gfb[k]);
      });
      visc += (inv_mass / rho[i]) * wall;
    }
    a[i] = s.gravity + coef * visc;
  });
}

// a_i = -sum_j m (pr_i + pr_j) gradW_ij - sum_b psi_b (pr_i + pr_b) gradW_ib at the start-of-step
// positions, pr = p / rho^2 given per particle; the walls' pr_b is i's own (the mirror, this
// overload: 2 pr_i) or given per wall particle (the next overload; common/walls.hpp says which
// is which and why); the gradients are the step's (StepGradients), so the pass evaluates no
// kernel. then(i) runs right after a_i is written, in the same loop (a caller's
// per-particle work on slot i that would otherwise be a pass of its own).
template <int D, class Then>
inline void pressure_force(const State<D>& s, const StepGradients<D>& grad, const Real* pr, Vec<D>* a, Then&& then) {
  pressure_force(s, grad, pr, nullptr, a, then);
}

// The same with the walls' pressure given: pr_wall[b] = p_b / rho_b^2 per boundary particle
// (common/walls.hpp, boundary.pressure = extrapolate) in the pair term psi_b (pr_i + pr_b)
// gradW_ib; nullptr: the mirror, pr_b = pr_i. Under the corrected gradient (grad.L filled) a
// fluid pair's gradient carries the pair's mean (L_i + L_j) / 2, so that the pair's forces stay
// equal and opposite (momentum conserved), and the walls' terms L_i (their reaction in
// wall_force carries the same); the standard gradient's instantiation is the pass without it
// (a separate instantiation keeps its arithmetic, and so its rounding, as it was).
template <PressureGradient G, int D, class Then>
inline void pressure_force_pass(const State<D>& s, const StepGradients<D>& grad, const Real* pr, const Real* pr_wall,
                                Vec<D>* a, Then&& then) {
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* xb = s.boundary.x.data();
  const Real* psi = s.boundary.psi.data();
  const Real* g = grad.ff.data();
  const Real* gfb = grad.fb.data();
  const Vec<D>* g_b = grad.boundary.data();
  const auto* L = grad.L.data();
  const Real* l = grad.l.data();
  parallel_for(s.fluid.size(), [&](Index i) {
    const Real pi = pr[i];
    Vec<D> fluid = Vec<D>::Zero();
    if constexpr (G == PressureGradient::corrected)  // the pair's mean correction: equal and opposite pair forces
      for_pairs(s.ff, i, x[i], x, [&](Index k, Index j, const Vec<D>& xij) {
        fluid += ((pi + pr[j]) * g[k] * Real(0.5)) * ((L[i] + L[j]) * xij);
      });
    else if constexpr (G == PressureGradient::normalised)  // the same with the factors l
      for_pairs(s.ff, i, x[i], x, [&](Index k, Index j, const Vec<D>& xij) {
        fluid += ((pi + pr[j]) * g[k] * Real(0.5) * (l[i] + l[j])) * xij;
      });
    else
      for_pairs(s.ff, i, x[i], x, [&](Index k, Index j, const Vec<D>& xij) { fluid += ((pi + pr[j]) * g[k]) * xij; });
    if (pr_wall) {
      Vec<D> wall = Vec<D>::Zero();
      for_pairs(s.fb, i, x[i], xb, [&](Index k, Index b, const Vec<D>& xib) { wall += (psi[b] * pr_wall[b] * gfb[k]) * xib; });
      if constexpr (G == PressureGradient::corrected)
        a[i] = -s.mass * fluid - L[i] * (pi * g_b[i] + wall);
      else if constexpr (G == PressureGradient::normalised)
        a[i] = -s.mass * fluid - l[i] * (pi * g_b[i] + wall);
      else
        a[i] = -s.mass * fluid - pi * g_b[i] - wall;
    } else {
      if constexpr (G == PressureGradient::corrected)
        a[i] = -s.mass * fluid - L[i] * ((Real(2) * pi) * g_b[i]);
      else if constexpr (G == PressureGradient::normalised)
        a[i] = -s.mass * fluid - l[i] * ((Real(2) * pi) * g_b[i]);
      else
        a[i] = -s.mass * fluid - (Real(2) * pi) * g_b[i];
    }
    then(i);
  });
}

template <int D, class Then>
inline void pressure_force(const State<D>& s, const StepGradients<D>& grad, const Real* pr, const Real* pr_wall, Vec<D>* a,
                           Then&& then) {
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  if (!grad.L.empty())
    pressure_force_pass<PressureGradient::corrected>(s, grad, pr, pr_wall, a, then);
  else if (!grad.l.empty())
    pressure_force_pass<PressureGradient::normalised>(s, grad, pr, pr_wall, a, then);
  else
    pressure_force_pass<PressureGradient::standard>(s, grad, pr, pr_wall, a, then);
}

// The walls' share of the pressure acceleration alone, -sum_b psi_b pr_b gradW_ib, added to a
// (DFSPH's hydrostatic wall term, which its increments do not carry); times L_i under the
// corrected gradient, l_i under the normalised one.
template <PressureGradient G, int D>
inline void add_wall_pressure_pass(const State<D>& s, const StepGradients<D>& grad, const Real* pr_wall, Vec<D>* a) {
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* xb = s.boundary.x.data();
  const Real* psi = s.boundary.psi.data();
  const Real* gfb = grad.fb.data();
  const auto* L = grad.L.data();
  const Real* l = grad.l.data();
  parallel_for(s.fluid.size(), [&](Index i) {
    Vec<D> wall = Vec<D>::Zero();
    for_pairs(s.fb, i, x[i], xb, [&](Index k, Index b, const Vec<D>& xib) { wall += (psi[b] * pr_wall[b] * gfb[k]) * xib; });
    if constexpr (G == PressureGradient::corrected) wall = L[i] * wall;
    if constexpr (G == PressureGradient::normalised) wall = l[i] * wall;
    a[i] -= wall;
  });
}

template <int D>
inline void add_wall_pressure_acceleration(const State<D>& s, const StepGradients<D>& grad, const Real* pr_wall, Vec<D>* a) {
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  if (!grad.L.empty())
    add_wall_pressure_pass<PressureGradient::corrected>(s, grad, pr_wall, a);
  else if (!grad.l.empty())
    add_wall_pressure_pass<PressureGradient::normalised>(s, grad, pr_wall, a);
  else
    add_wall_pressure_pass<PressureGradient::standard>(s, grad, pr_wall, a);
}

// The density rate of a velocity field u at fluid particle i over the step's lists and
// gradients (the start-of-step positions, static walls v_b = 0):
//   Drho_i/Dt = sum_j m (u_i - u_j) . gradW_ij + u_i . sum_b psi_b gradW_ib
// One row walk, no kernel evaluation; for use inside a caller's parallel loop over i (a pass
// and its reduction in one loop). The implicit solvers' source term (u the advected velocity)
// and their matrix-free product (u the pressure acceleration) are this rate.
template <int D>
inline Real density_rate_at(const State<D>& s, const StepGradients<D>& grad, const Vec<D>* u, Index i) {
  const Vec<D>* x = s.fluid.x.data();
  const Real* g = grad.ff.data();
  Real fluid = 0;
  for_pairs(s.ff, i, x[i], x, [&](Index k, Index j, const Vec<D>& xij) { fluid += (u[i] - u[j]).dot(xij) * g[k]; });
  return s.mass * fluid + u[i].dot(grad.boundary[size_t(i)]);
}

// The diagonal of the implicit solvers' pressure system, from the step's gradients. With
// pr_i = p_i / rho_i^2 acting through pressure_force (the walls mirroring 2 pr_i), particle i's
// own pr_i changes its density rate by d(Drho_i/Dt) = -dt pr_i D_i, with
//   D_i = (S_i + 2 B_i) . (S_i + B_i) + m^2 sum_j |gradW_ij|^2,
//   S_i = m sum_j gradW_ij,  B_i = sum_b psi_b gradW_ib.
// IISPH's a_ii is -dt^2 D_i / rho_i^2 [ICS+14 eq. 13, with Akinci's boundary]; DFSPH's factor is
// alpha_i = rho_i / D_i [BK17 eq. 13, whose boundary term is B_i once: here the walls carry the
// mirrored pressure of every other solver, so B_i enters twice in the force]. One pass.
template <int D>
inline void pressure_diagonal(const State<D>& s, const StepGradients<D>& grad, Real* diag) {
  SPH_CHECK(grad.fits(s), "the step's gradients are not those of the current neighbour lists");
  const Vec<D>* x = s.fluid.x.data();
  const Real* g = grad.ff.data();
  const Real m = s.mass;
  parallel_for(s.fluid.size(), [&](Index i) {
    Vec<D> S = Vec<D>::Zero();
    Real sq = 0;
    for_pairs(s.ff, i, x[i], x, [&](Index k, Index, const Vec<D>& xij) {
      S += g[k] * xij;
      sq += g[k] * g[k] * xij.squaredNorm();
    });
    S *= m;
    const Vec<D>& B = grad.boundary[size_t(i)];
    diag[i] = (S + Real(2) * B).dot(S + B) + m * m * sq;
  });
}

// Symplectic Euler with a = a_other + a_pressure: v += dt a; x += dt v.
template <int D>
inline void integrate(State<D>& s, const Vec<D>* a_other, const Vec<D>* a_pressure, Real dt) {
  Vec<D>* x = s.fluid.x.data();
  Vec<D>* v = s.fluid.v.data();
  parallel_for(s.fluid.size(), [&](Index i) {
    const Vec<D> a = a_other[i] + a_pressure[i];
    v[i] += dt * a;
    x[i] += dt * v[i];
  });
}

// Whether integrate(s, a_other, a_pressure, dt) would leave a fluid particle where
// position_divergence (common/metrics.hpp) ends the run at the next step: a non-finite position
// or velocity, outside the container by more than h, or past the speed limit. The same update
// as integrate, read only: step rejection repeats such a step at half dt.
template <int D>
inline bool integration_would_diverge(const State<D>& s, const Vec<D>* a_other, const Vec<D>* a_pressure, Real dt) {
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* v = s.fluid.v.data();
  return parallel_max(s.fluid.size(), [&](Index i) {
           const Vec<D> a = a_other[i] + a_pressure[i];
           const Vec<D> vn = v[i] + dt * a;
           return particle_offence(s, Vec<D>(x[i] + dt * vn), vn);
         }) >= 1.0;
}

// Largest |a_i| over n vectors.
template <int D>
inline Real largest_norm(Index n, const Vec<D>* a) {
  return Real(std::sqrt(parallel_max(n, [&](Index i) { return a[i].squaredNorm(); })));
}

// Largest fluid speed [m/s].
template <int D>
inline Real max_speed(const State<D>& s) {
  return Real(std::sqrt(parallel_max(s.fluid.size(), [&](Index i) { return s.fluid.v[i].squaredNorm(); })));
}

}  // namespace sph
