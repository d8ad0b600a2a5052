#pragma once
// Weakly compressible SPH: p = B ((rho/rho0)^gamma - 1), B = rho0 c^2 / gamma, negative
// pressures clamped to zero; dt additionally bounded by cfl dx / (c + v_max).
// c defaults to ten times the largest expected speed, sqrt(2 |g| H) plus the largest initial
// speed (H: the fluid's initial extent along gravity).
// References: [BT07] Becker & Teschner 2007, "Weakly compressible SPH for free surface flows".
#include "solvers/registry.hpp"

namespace sph {

// The equation of state [BT07 eq. 6], clamped at zero.
inline Real wcsph_pressure(Real rho, Real rho0, Real B, Real gamma) {
  const Real p = B * (std::pow(rho / rho0, gamma) - Real(1));
  return std::max(p, Real(0));
}

// Default speed of sound: 10 (sqrt(2 |g| H) + v0_max). Zero when the scene has no gravity and
// no initial motion (the scenario must then give c).
template <int D>
double wcsph_default_sound_speed(const State<D>& s);

SolverInfo wcsph_info();

}  // namespace sph
