#pragma once
// Turning a scenario into particles: lattice filling of fluid boxes (seeded jitter), the
// prototype particle (mass, neighbour count, PCISPH delta), and boundary sampling of the
// container walls and box obstacles.
//
// Boundary layout: `boundary_layers` (2, = h/dx) layers of particles on the continuation of a
// lattice of spacing ~dx, the first at dx/2 behind the wall surface.
// Volumes (scenario key boundary.volume):
//  - "lattice" (default): V_b = the lattice cell volume (prod of the per-axis spacings). The
//    walls then continue the rest lattice, so a fluid particle of the rest lattice has density
//    rho0 next to walls, edges and corners alike.
//  - "akinci": V_b = 1 / sum_k W_bk over boundary neighbours [Akinci12]. Made for one layer
//    sampling a surface; on this multi-layer lattice it over-weights the first layer by ~60%:
//    a rest-lattice particle next to a flat wall gets 1.026-1.030 rho0 (cubic spline, h = 2dx),
//    more at edges and corners (one layer: 1.06-1.07; a layer on the wall surface: over 1.4).
//    That excess kicks WCSPH at t = 0 and makes PCISPH's iteration diverge in the first step
//    of a thin 3D tank (hydrostatic_3d), which is why it is not the default.
// References: Akinci et al. 2012; Solenthaler & Pajarola 2009 (prototype particle).
#include <vector>

#include "common/scenario.hpp"
#include "common/state.hpp"

namespace sph {

inline constexpr int boundary_layers = 2;

// Positions of the full rest lattice of spacing dx around the origin within radius h, self
// excluded (the prototype particle's neighbours).
template <int D>
std::vector<Vec<D>> prototype_neighbours(Real dx, Real h);

// m = rho0 / sum_j W(x0 - xj) over the prototype lattice, self included.
template <int D>
Real prototype_mass(const Kernel<D>& K, Real dx, Real rho0);

// Lattice of spacing dx centred in the box (per axis max(1, round(size/dx)) points).
template <int D>
std::vector<Vec<D>> fill_box(const Box<D>& box, Real dx);

// Boundary particles outside the container box (a closed shell of `layers` layers).
template <int D>
std::vector<Vec<D>> sample_container(const Box<D>& box, Real dx, int layers);
// The cell volume of the lattice sample_container / sample_obstacle use for this box.
template <int D>
Real boundary_cell_volume(const Box<D>& box, Real dx);

// Boundary particles inside a solid box, the outermost `layers` layers.
template <int D>
std::vector<Vec<D>> sample_obstacle(const Box<D>& box, Real dx, int layers);

template <int D>
Box<D> to_box(const BoxSpec& b);
template <int D>
Vec<D> to_vec(const std::vector<double>& v);

// Fluid and boundary particles that build_state makes for this scenario, counted without
// building them: per fluid box the lattice's points minus those the obstacles block (each
// obstacle blocks a product of index intervals, one per axis, evaluated with the same float
// expressions as build_state; their union is counted row by row along the longest axis), and the
// boundary shells in closed form. Exact (the tests compare it with build_state on boxes,
// obstacles, 2D/3D and jitter); time ~ rows x obstacles, no memory per particle. Throws the same
// InputError as build_state when no fluid particle remains.
struct ParticleCounts {
  long long fluid = 0, boundary = 0;
};
template <int D>
ParticleCounts count_particles(const Scenario& sc);
ParticleCounts count_particles(const Scenario& sc);  // by sc.dimension

// The scene's speed scale [m/s]: the largest initial speed of a fluid box plus the free fall
// over the container's extent along gravity, sqrt(v0^2 + 2 |g| H); without gravity or motion, the
// container's diagonal per simulated second of the run (so that it is never zero).
double scene_speed_scale(const Scenario& sc);
// A fluid particle faster than this many speed scales has diverged (State::speed_limit): an
// inviscid fall from the container's top reaches one scale, a splash jet a few; a run whose
// solver threw particles out at tens of scales is not a fluid any more.
constexpr double speed_limit_factor = 20;

// The whole initial state: fluid (jittered, obstacles cut out, ids in creation order), boundary
// with volumes, constants, and the first neighbour lists. Throws InputError when no fluid
// particle remains.
template <int D>
State<D> build_state(const Scenario& sc);

}  // namespace sph
