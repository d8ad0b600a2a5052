#pragma once
// Particle snapshots as legacy VTK polydata (ASCII), which ParaView opens: points with
// velocity, density and pressure, and the particle id. 2D positions get z = 0.
#include <string>

#include "common/state.hpp"

namespace sph {

template <int D>
std::string vtk_snapshot(const State<D>& s);

}  // namespace sph
