#include "common/kernel.hpp"

#include <stdexcept>

namespace sph {

KernelType parse_kernel_type(const std::string& name) {
  if (name == "cubic_spline") return KernelType::cubic_spline;
  if (name == "wendland_c2") return KernelType::wendland_c2;
  throw std::invalid_argument("unknown kernel '" + name + "'");
}

const char* kernel_name(KernelType t) {
  return t == KernelType::cubic_spline ? "cubic_spline" : "wendland_c2";
}

}  // namespace sph
