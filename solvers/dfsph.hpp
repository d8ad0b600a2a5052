#pragma once
// Divergence-free SPH: two implicit solves per step on the step's lists and gradients, each a
// Jacobi iteration on the density rate with the factor alpha_i = rho_i / D_i
// (pressure_diagonal), in the pressure-force form of every other solver (pr = kappa / rho).
//  1. Divergence solve (optional, `divergence_solve`), on the start-of-step velocity v:
//       pr_i += omega max(Drho_i/Dt(v*), 0) / (dt D_i);  v* += dt a_p(pr increments)  [BK17 Alg. 2]
//     until the stop rule's max(Drho/Dt, 0) dt / rho0 is at most max_divergence_error; a
//     particle with less than about 0.6 of a full neighbourhood gets no correction.
//     (Bender & Koschier run it at the end of the previous step, on the same positions and
//     velocity that this step starts from; the viscosity here sees v before it.)
//  2. Constant-density solve, on v* + dt a_other:
//       rho*_i = rho_i + dt Drho_i/Dt(v*);  pr_i += omega max(rho*_i - rho0, 0) / (dt^2 D_i);
//       v* += dt a_p(pr increments)                                                 [BK17 Alg. 3]
//     until the stop rule's max(rho* - rho0, 0) / rho0 is at most max_density_error.
// The integrated pressure acceleration is the sum of every increment's, so v(t + dt) = v*; the
// pressure the step reports (probes, snapshots, the wall force) is the sum of both solves', the
// pressure as it acts. With extrapolated walls (common/walls.hpp) the increments' walls carry the
// increments' extrapolation (linear) and the walls' hydrostatic term is applied once, with the
// body force, before the density solve.
// Each solve is warm-started from a quarter of the previous step's sums (per particle id), only
// where this step's v* compresses: the increments are clamped to push only (as SPlisHSPlasH's),
// so an overshoot cannot be taken back; the papers' full previous sums diverge on a settling
// tank. For the same reason the increments are relaxed (omega, 0.7: unrelaxed, a tank at rest
// cycles between over-push and fall; docs/physics_notes.md). An iteration measures the error of
// the current v*, then (unless the stop rule holds) applies its increments.
// References: [BK15] Bender & Koschier 2015, "Divergence-Free Smoothed Particle Hydrodynamics",
//             SCA; [BK17] Bender & Koschier 2017, "Divergence-Free SPH for Incompressible and
//             Viscous Fluids", IEEE TVCG 23(3).
#include "solvers/registry.hpp"

namespace sph {

SolverInfo dfsph_info();

}  // namespace sph
