#pragma once
#include <limits>
// The simulation state that every solver shares: constants, fluid particles (structure of
// arrays, reordered by cell), static boundary particles with Akinci volumes, and the
// start-of-step neighbour lists (fluid-fluid and fluid-boundary, compressed rows).
// Solver-private arrays (predicted positions, ...) live in the solver, not here.
// Units: SI. Array sizes: fluid arrays have fluid.size() entries, boundary arrays boundary.size().
// References: Akinci et al. 2012 (boundary volumes psi_b = rho0 V_b, V_b = 1 / sum_k W_bk).
#include <string>
#include <vector>

#include "common/kernel.hpp"
#include "common/neighbour_search.hpp"
#include "common/types.hpp"

namespace sph {

template <int D>
struct FluidParticles {
  std::vector<Vec<D>> x, v;   // position [m], velocity [m/s]
  std::vector<Real> rho, p;   // density [kg/m^3], pressure [Pa] (the last solve's)
  std::vector<Index> id;      // stable particle id (the arrays are reordered)
  Index size() const { return Index(x.size()); }
  void resize(Index n);
  // Reorders every array so that new slot k holds old slot order[k].
  void permute(const std::vector<Index>& order);
};

template <int D>
struct BoundaryParticles {
  std::vector<Vec<D>> x;     // position [m]
  std::vector<Real> volume;  // Akinci volume V_b [m^D]
  std::vector<Real> psi;     // rho0 V_b [kg]
  // The body each particle belongs to: 0 the container, k the k-th obstacle (scenario order).
  // Empty means every particle is the container's (init_boundary fills it).
  std::vector<Index> body;
  Index bodies = 1;          // the container and the obstacles
  Index size() const { return Index(x.size()); }
};

// How the walls carry pressure in the pressure force (scenario key boundary.pressure; see
// common/walls.hpp): the fluid particle's own pressure mirrored, or Adami's extrapolation.
enum class WallPressureMode { mirror, extrapolate };
// physics.pressure_gradient (common/sph_passes.hpp: correction_matrices, normalisation_factors).
enum class PressureGradient { standard, corrected, normalised };

template <int D>
struct State {
  Kernel<D> kernel;
  Real dx = 0;             // particle spacing (diameter) [m]
  Real h = 0;              // support radius, 2 dx [m]
  Real mass = 0;           // fluid particle mass [kg], from the prototype lattice
  Real rho0 = 1000;        // rest density [kg/m^3]
  Real viscosity = 0;      // kinematic viscosity nu [m^2/s]
  Vec<D> gravity = Vec<D>::Zero();
  WallPressureMode wall_pressure = WallPressureMode::extrapolate;
  bool no_slip = false;    // boundary.slip = no_slip: the viscosity acts between fluid and wall particles (v_b = 0)
  PressureGradient pressure_gradient = PressureGradient::standard;  // physics.pressure_gradient
  Box<D> container;
  Index prototype_neighbours = 0;  // neighbours of a particle inside the full rest lattice
  // A particle faster than this has diverged (position_divergence): speed_limit_factor times the
  // scene's speed scale, the largest initial speed plus the free fall over the container's
  // height, sqrt(v0^2 + 2 |g| H) (set by build_state; +inf when not set).
  Real speed_limit = std::numeric_limits<Real>::infinity();

  FluidParticles<D> fluid;
  BoundaryParticles<D> boundary;

  NeighbourList ff;  // fluid -> fluid (self excluded)
  NeighbourList fb;  // fluid -> boundary

  double t = 0;        // simulated time [s]
  long long step = 0;  // steps taken

  // Neighbour-list skin [m] (scenario key neighbours.skin times h; set before init_boundary).
  // 0: the lists are rebuilt from the grid at every update_neighbours. Above 0 (Verlet lists):
  // a build finds the candidates within h + skin, and the updates after it keep the pairs of
  // those that are within h, until some particle has moved skin / 2 from where the build saw
  // it (then every pair within h was within h + skin at the build). The lists hold the same
  // pairs either way (a test holds them against brute force); only their order in a row, and
  // so the rounding of the sums, differs.
  Real skin = 0;
  long long neighbour_builds = 0;  // full builds (grid, cell order, candidates) so far

  State() : m_fluid_grid(1), m_boundary_grid(1) {}
  // Sets the grids for support radius h, indexes the boundary, and computes psi = rho0 V_b.
  // When boundary.volume is not filled in, V_b is Akinci's 1 / sum_k W_bk over boundary
  // neighbours (self included); otherwise the given volumes are kept.
  void init_boundary();
  // Reorders the fluid by cell and rebuilds ff and fb from the current positions.
  // Positions must be finite (the caller checks divergence first).
  void update_neighbours();
  // The grids for queries at the current positions within h (probes): with a skin, their
  // cells are those of the last build, which still hold every point within h + skin / 2, and
  // their radius is h + skin (a caller weights by the kernel, zero beyond h).
  const GridSearch<D>& fluid_grid() const { return m_fluid_grid; }
  const GridSearch<D>& boundary_grid() const { return m_boundary_grid; }

 private:
  GridSearch<D> m_fluid_grid;
  GridSearch<D> m_boundary_grid;
  // With a skin: the positions at the last build (slot order) and its candidate lists.
  std::vector<Vec<D>> m_x_built;
  NeighbourList m_candidates_ff, m_candidates_fb;
  std::vector<Index> m_kept;  // filter scratch, parallel to a candidate list
  bool moved_less_than_half_skin() const;
  void keep_within_support(const NeighbourList& candidates, const Vec<D>* xj, NeighbourList& out);
};

// What ends a run for one fluid particle at x moving at v (position_divergence): 2 a non-finite
// position or velocity, 1 outside the container by more than h or faster than the speed limit,
// 0 fine. Step rejection asks it of the step's predicted end (integration_would_diverge).
template <int D>
inline double particle_offence(const State<D>& s, const Vec<D>& x, const Vec<D>& v) {
  if (!x.allFinite() || !v.allFinite()) return 2.0;
  return s.container.outside_by(x) > s.h || v.squaredNorm() > s.speed_limit * s.speed_limit ? 1.0 : 0.0;
}

}  // namespace sph
