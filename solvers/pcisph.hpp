#pragma once
// Classic PCISPH: rho_err = rho* - rho0 [SP09 eq. 7].
// References: [SP09] Solenthaler & Pajarola 2009.
#include "common/parallel.hpp"
#include "solvers/pcisph_base.hpp"

namespace sph {

SolverInfo pcisph_info();

// The classic error term, shared with pcisph_splash's `density` branch.
inline void density_deviation(const std::vector<Real>& rho_pred, Real rho0, Real* err) {
  parallel_for(Index(rho_pred.size()), [&](Index i) { err[i] = rho_pred[i] - rho0; });
}

}  // namespace sph
