#pragma once
// Basic types shared by every module: the floating-point type, fixed-size vectors, indices.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace sph {

#if defined(SPHBENCH_REAL_DOUBLE)
using Real = double;
inline constexpr const char* real_name = "double";
#else
using Real = float;
inline constexpr const char* real_name = "float";
#endif

using Index = std::int32_t;

template <int D>
using Vec = Eigen::Matrix<Real, D, 1>;

// Axis-aligned box [min, max].
template <int D>
struct Box {
  Vec<D> min = Vec<D>::Zero();
  Vec<D> max = Vec<D>::Zero();
  Vec<D> size() const { return max - min; }
  bool contains(const Vec<D>& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  // Largest distance by which p lies outside the box along any axis (0 inside).
  Real outside_by(const Vec<D>& p) const {
    return std::max(Real(0), std::max((min - p).maxCoeff(), (p - max).maxCoeff()));
  }
};

}  // namespace sph
