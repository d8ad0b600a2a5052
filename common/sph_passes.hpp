#pragma once
// The shared SPH passes. Every pass walks the neighbour lists through for_neighbours (the one
// neighbour loop): parallel over fluid particles i, xij and rij computed once per pair, the
// caller's per-pair lambda inlined, writes to slot i only. Positions are a parameter, so
// predicted-position passes reuse the start-of-step lists.
// References: [Mon05] Monaghan 2005 (SPH, artificial viscosity);
//             [AIAT12] Akinci et al. 2012 (boundary handling);
//             [BT07] Becker & Teschner 2007.
#include <cmath>
#include <vector>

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

// The density pass: rho_i = sum_j m W_ij + sum_b psi_b W_ib, self included. With `div` (the
// improved-splash error [NLL24 eq. 18]) the same walk over the lists also sums the velocity
// divergence term
//   div_i = sum_j m (v_i - v_j) . gradW_ij + sum_b psi_b v_i . gradW_ib   (v_b = 0),
// and rho is the same sum either way. The choice is a template argument and the kernel's type
// is fixed before the loop (Kernel::visit): no branch on either per pair.
template <int D, bool WithDivergence>
inline void density_pass(const State<D>& s, const Vec<D>* x, const Vec<D>* v, Real* rho, Real* div) {
  const Vec<D>* xb = s.boundary.x.data();
  const Real* psi = s.boundary.psi.data();
  const Real W0 = s.kernel.W0();
  s.kernel.visit([&](const auto& K) {
    parallel_for(s.fluid.size(), [&](Index i) {
      Real fluid = W0, fluid_div = 0;
      for_neighbours(s.ff, i, x[i], x, [&](Index j, const Vec<D>& xij, Real rij) {
        fluid += K.W(rij);
        if constexpr (WithDivergence) fluid_div += (v[i] - v[j]).dot(xij * K.dW_over_r(rij));
      });
      Real bnd = 0, bnd_div = 0;
      for_neighbours(s.fb, i, x[i], xb, [&](Index b, const Vec<D>& xib, Real rib) {
        bnd += psi[b] * K.W(rib);
        if constexpr (WithDivergence) bnd_div += psi[b] * v[i].dot(xib * K.dW_over_r(rib));
      });
      rho[i] = s.mass * fluid + bnd;
      if constexpr (WithDivergence) div[i] = s.mass * fluid_div + bnd_div;
    });
  });
}

template <int D>
inline void compute_density(const State<D>& s, const Vec<D>* x, Real* rho) {
  density_pass<D, false>(s, x, nullptr, rho, nullptr);
}

template <int D>
inline void compute_density_and_divergence(const State<D>& s, const Vec<D>* x, const Vec<D>* v, Real* rho, Real* div) {
  density_pass<D, true>(s, x, v, rho, div);
}

// a_i = g + 2(d+2) nu sum_j (m/rho_ij) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) gradW_ij  [Mon05]
// with rho_ij = (rho_i + rho_j) / 2 (fluid-fluid only: walls are free-slip). DESIGN writes
// rho_j; the pair-averaged density makes each pair's forces equal and opposite, so that total
// momentum is conserved, and equals rho_j wherever the density is uniform.
template <int D>
inline void non_pressure_acceleration(const State<D>& s, Vec<D>* a) {
  const Vec<D>* x = s.fluid.x.data();
  const Vec<D>* v = s.fluid.v.data();
  const Real* rho = s.fluid.rho.data();
  const Real coef = Real(2 * (D + 2)) * s.viscosity * s.mass;
  const Real eps = Real(0.01) * s.h * s.h;
  s.kernel.visit([&](const auto& K) {
    parallel_for(s.fluid.size(), [&](Index i) {
      Vec<D> visc = Vec<D>::Zero();
      if (coef != Real(0))
        for_neighbours(s.ff, i, x[i], x, [&](Index j, const Vec<D>& xij, Real rij) {
          const Real vx = (v[i] - v[j]).dot(xij);
          visc += (Real(2) * vx / ((rho[i] + rho[j]) * (rij * rij + eps))) * (xij * K.dW_over_r(rij));
        });
      a[i] = s.gravity + coef * visc;
    });
  });
}

// a_i = -sum_j m (pr_i + pr_j) gradW_ij - sum_b psi_b (2 pr_i) gradW_ib, pr = p / rho^2 given
// per particle, the boundary carrying the mirrored pressure and density of i [AIAT12 eq. 10].
// then(i) runs right after a_i is written, in the same loop (a caller's per-particle work on
// slot i that would otherwise be a pass of its own).
template <int D, class Then>
inline void pressure_force(const State<D>& s, const Vec<D>* x, const Real* pr, Vec<D>* a, Then&& then) {
  const Vec<D>* xb = s.boundary.x.data();
  const Real* psi = s.boundary.psi.data();
  s.kernel.visit([&](const auto& K) {
    parallel_for(s.fluid.size(), [&](Index i) {
      const Real pi = pr[i];
      Vec<D> fluid = Vec<D>::Zero();
      for_neighbours(s.ff, i, x[i], x, [&](Index j, const Vec<D>& xij, Real rij) {
        fluid += ((pi + pr[j]) * K.dW_over_r(rij)) * xij;
      });
      Vec<D> bnd = Vec<D>::Zero();
      for_neighbours(s.fb, i, x[i], xb, [&](Index b, const Vec<D>& xib, Real rib) { bnd += (psi[b] * K.dW_over_r(rib)) * xib; });
      a[i] = -s.mass * fluid - (Real(2) * pi) * bnd;
      then(i);
    });
  });
}

// The same from p and rho: p/rho^2 is computed once per particle (into `scratch`), not once
// per pair.
template <int D>
inline void pressure_acceleration(const State<D>& s, const Vec<D>* x, const Real* rho, const Real* p, Vec<D>* a,
                                  std::vector<Real>& scratch) {
  const Index n = s.fluid.size();
  scratch.resize(size_t(n));
  Real* pr = scratch.data();
  parallel_for(n, [&](Index i) { pr[i] = p[i] / (rho[i] * rho[i]); });
  pressure_force(s, x, pr, a, [](Index) {});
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

// Largest fluid speed [m/s].
template <int D>
inline Real max_speed(const State<D>& s) {
  return Real(std::sqrt(parallel_max(s.fluid.size(), [&](Index i) { return s.fluid.v[i].squaredNorm(); })));
}

}  // namespace sph
