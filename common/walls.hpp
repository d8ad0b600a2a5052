#pragma once
// The walls' pressure in the pressure force (scenario key boundary.pressure). A fluid particle i
// feels a wall particle b through the pair term of the symmetric pressure gradient,
//   a_i -= psi_b (p_i / rho_i^2 + p_b / rho_b^2) gradW_ib,
// and the two options differ in p_b:
//  - mirror: p_b = p_i, rho_b = rho_i, so the term is 2 p_i / rho_i^2. This is pressure
//    mirroring, the zeroth-order continuation of the fluid's pressure into the wall. The
//    reference library's PCISPH, IISPH and DFSPH apply Akinci et al. 2012's term with p_i / rho_i^2
//    once, i.e. a wall at zero pressure: the fluid next to it must compress until its own
//    pressure alone carries the wall's share (measured there: the bottom layer 55-90% high).
//    The mirror misses the body force's pressure difference between the fluid particle and
//    the wall particle below it (rho g dx to 2 rho g dx): the first row reads several percent
//    high (+7% on the bundled tanks at 1e-4).
//  - extrapolate [AHA12 eq. 27]: a wall particle's pressure from its fluid neighbours f,
//    Shepard-weighted, plus the hydrostatic term of the body force (static walls, a_wall = 0),
//      p_b = sum_f p_f W_bf / sum_f W_bf + max(0, sum_f rho_f g.(x_b - x_f) W_bf / sum_f W_bf),
//    rho_b = rho0. The hydrostatic part is held at >= 0 (a wall above the fluid does not pull
//    it) so that p_b is linear in the fluid's pressures plus a constant >= 0: with the solvers'
//    pressures >= 0 the wall never attracts. Inside the iterative solvers the walls' pressure is
//    recomputed from the current iterate before every pressure-force pass (the extrapolation
//    is part of the operator, as Band et al. 2018 do for IISPH); the implicit solvers' diagonal
//    keeps the mirror's self-coupling 2 B_i (pressure_diagonal: i's share of its walls'
//    pressure is below one, so the diagonal is over-estimated, which slows the Jacobi
//    iteration, never destabilises it).
// A wall particle with no fluid neighbour has p_b = 0 (it takes part in no pair).
// References: [AHA12] Adami, Hu, Adams 2012, "A generalized wall boundary condition for smoothed
//             particle hydrodynamics", J. Comput. Phys. 231; [AIAT12] Akinci et al. 2012;
//             Band, Gissler, Ihmsen, Cornelis, Peer, Teschner 2018, "Pressure boundaries for
//             implicit incompressible SPH", ACM TOG 37(2).
#include <vector>

#include "common/parallel.hpp"
#include "common/state.hpp"

namespace sph {

template <int D>
class WallPressureField {
 public:
  // For the start-of-step state (after the neighbour search and the density pass): the
  // boundary-to-fluid lists (the transpose of s.fb, in fluid order), the Shepard weights and
  // the hydrostatic term per wall particle.
  void prepare(const State<D>& s) {
    const Index nb = s.boundary.size();
    const Index nf = s.fluid.size();
    m_offsets.assign(size_t(nb) + 1, 0);
    for (Index i = 0; i < nf; ++i)
      for (Index b : s.fb.row(i)) ++m_offsets[size_t(b) + 1];
    for (Index b = 0; b < nb; ++b) m_offsets[size_t(b) + 1] += m_offsets[size_t(b)];
    m_fluid.resize(size_t(m_offsets.back()));
    m_weight.resize(m_fluid.size());
    std::vector<Index> fill(m_offsets.begin(), m_offsets.end() - 1);
    for (Index i = 0; i < nf; ++i)
      for (Index b : s.fb.row(i)) m_fluid[size_t(fill[size_t(b)]++)] = i;
    m_active.clear();
    for (Index b = 0; b < nb; ++b)
      if (m_offsets[size_t(b) + 1] > m_offsets[size_t(b)]) m_active.push_back(b);
    m_hydro.assign(size_t(nb), Real(0));
    m_pr.assign(size_t(nb), Real(0));
    const Vec<D>* xf = s.fluid.x.data();
    const Real* rho = s.fluid.rho.data();
    s.kernel.visit([&](const auto& K) {
      parallel_for(Index(m_active.size()), [&](Index a) {
        const Index b = m_active[size_t(a)];
        const Vec<D>& xb = s.boundary.x[size_t(b)];
        Real sum = 0, hydro = 0;
        for (Index k = m_offsets[size_t(b)]; k < m_offsets[size_t(b) + 1]; ++k) {
          const Index f = m_fluid[size_t(k)];
          const Vec<D> d = xb - xf[f];
          const Real w = K.W(d.norm());
          m_weight[size_t(k)] = w;
          sum += w;
          hydro += rho[f] * s.gravity.dot(d) * w;
        }
        const Real inv = sum > Real(0) ? Real(1) / sum : Real(0);
        for (Index k = m_offsets[size_t(b)]; k < m_offsets[size_t(b) + 1]; ++k) m_weight[size_t(k)] *= inv;
        m_hydro[size_t(b)] = std::max(Real(0), hydro * inv);
      });
    });
  }

  // pr_b = p_b / rho0^2 from the fluid's pr_f = p_f / rho_f^2 (p_f = pr_f rho_f^2, rho the array
  // pr was made with; nullptr pr: p_f = 0) and, when `hydrostatic`, the hydrostatic term.
  // Returns pr_b per boundary particle (valid until the next call).
  const Real* update(const State<D>& s, const Real* pr, const Real* rho, bool hydrostatic) {
    const Real inv_rho0_2 = Real(1) / (s.rho0 * s.rho0);
    parallel_for(Index(m_active.size()), [&](Index a) {
      const Index b = m_active[size_t(a)];
      Real p = hydrostatic ? m_hydro[size_t(b)] : Real(0);
      if (pr)
        for (Index k = m_offsets[size_t(b)]; k < m_offsets[size_t(b) + 1]; ++k) {
          const Index f = m_fluid[size_t(k)];
          p += m_weight[size_t(k)] * pr[f] * rho[f] * rho[f];
        }
      m_pr[size_t(b)] = p * inv_rho0_2;
    });
    return m_pr.data();
  }

  // p_b [Pa] of the last update, per boundary particle.
  Real pressure(const State<D>& s, Index b) const { return m_pr[size_t(b)] * s.rho0 * s.rho0; }
  const Real* pr() const { return m_pr.data(); }

 private:
  std::vector<Index> m_offsets, m_fluid, m_active;
  std::vector<Real> m_weight, m_hydro, m_pr;
};

}  // namespace sph
