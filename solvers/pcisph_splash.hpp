#pragma once
// The paper's improved-splash PCISPH: the density-error term is the larger of the predicted
// density deviation and the continuity equation's predicted density change over the next step:
//   e_den,i = rho*_i - rho0
//   e_div,i = (rho*_i / rho0) dt [ sum_j m (v*_i - v*_j) . gradW(x*_i - x*_j)
//                                  + sum_b psi_b v*_i . gradW(x*_i - x_b) ]   (v_b = 0)
//   error_term: density -> e_den | divergence -> e_div | max -> max(e_div, e_den)  [NLL24 eq. 18-19]
// pressure_update: accumulate (p += delta rho_err, default) | assign (p = delta rho_err).
// References: [NLL24] Niu, Lin, Li 2024; [SP09] Solenthaler & Pajarola 2009.
#include "solvers/pcisph_base.hpp"

namespace sph {

SolverInfo pcisph_splash_info();

}  // namespace sph
