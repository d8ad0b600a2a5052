#pragma once
// Implicit incompressible SPH: the discretised pressure Poisson equation of one step,
//   sum over the pressure's effect on the density:  (A p)_i = rho0 - rho_adv_i,
// solved matrix-free by relaxed Jacobi on the step's lists and gradients.
//   v_adv = v + dt a_other;  rho_adv_i = rho_i + dt Drho_i/Dt(v_adv)        [ICS+14 eq. 4]
//   (A p)_i = dt^2 Drho_i/Dt(a_p(p)),  a_p the shared pressure force          [ICS+14 eq. 9]
//   a_ii = -dt^2 D_i / rho_i^2  (pressure_diagonal)                           [ICS+14 eq. 13]
//   p_i <- max(0, p_i + omega (rho0 - rho_adv_i - (A p)_i) / a_ii)            [ICS+14 eq. 12]
// The walls enter the source, the product and a_ii with v_b = 0 and the mirrored pressure of
// every other solver. Warm start p^0 = warm_start p(t - dt) [ICS+14 sec. 3.3], a quarter by
// default (the paper's half let deep tanks boil; docs/physics_notes.md). An iteration measures
// the compression that its pressures give, rho_i^l = rho_adv_i + (A p^l)_i, then (unless the
// stop rule holds) updates p: the pressure integrated is the one whose error was measured.
// References: [ICS+14] Ihmsen, Cornelis, Solenthaler, Horvath, Teschner 2014, "Implicit
//             Incompressible SPH", IEEE TVCG 20(3).
#include "solvers/registry.hpp"

namespace sph {

SolverInfo iisph_info();

}  // namespace sph
