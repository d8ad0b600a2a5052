// The one list of built-in solvers. A new solver is one file pair and one line here.
#include "solvers/dfsph.hpp"
#include "solvers/iisph.hpp"
#include "solvers/registry.hpp"
#include "solvers/pcisph.hpp"
#include "solvers/pcisph_splash.hpp"
#include "solvers/wcsph.hpp"

namespace sph {

void register_builtin_solvers(Registry& r) {
  r.add(wcsph_info());
  r.add(pcisph_info());
  r.add(pcisph_splash_info());
  r.add(iisph_info());
  r.add(dfsph_info());
}

}  // namespace sph
