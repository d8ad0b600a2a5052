#pragma once
// Turning a scenario into particles: lattice filling of fluid boxes (seeded jitter), the
// prototype particle (mass, neighbour count, PCISPH delta), and boundary sampling of the
// container walls and box obstacles.
//
// Boundary layout: `boundary_layers` (2) layers of particles on the continuation of a lattice
// of spacing ~dx, the first at dx/2 behind the wall surface. With Akinci volumes this gives a
// fluid particle of the rest lattice next to a flat wall a density within 3% of rho0 (cubic
// spline, h = 2 dx); one layer gives 6-7%, a layer on the wall surface itself over 40%.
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

// Boundary particles inside a solid box, the outermost `layers` layers.
template <int D>
std::vector<Vec<D>> sample_obstacle(const Box<D>& box, Real dx, int layers);

template <int D>
Box<D> to_box(const BoxSpec& b);
template <int D>
Vec<D> to_vec(const std::vector<double>& v);

// The whole initial state: fluid (jittered, obstacles cut out, ids in creation order), boundary
// with volumes, constants, and the first neighbour lists. Throws InputError when no fluid
// particle remains.
template <int D>
State<D> build_state(const Scenario& sc);

}  // namespace sph
