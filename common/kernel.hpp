#pragma once
// SPH smoothing kernels with compact support radius h (W = 0 for r >= h), 2D and 3D.
// A Kernel is a small value type: no static radius, no singleton.
// Units: r and h in metres; W in 1/m^D; gradW in 1/m^(D+1).
// References: Monaghan 2005 (cubic spline, written with support h);
//             Wendland 1995, Dehnen & Aly 2012 (Wendland C2 normalisations).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "common/types.hpp"

namespace sph {

enum class KernelType { cubic_spline, wendland_c2 };

KernelType parse_kernel_type(const std::string& name);  // throws std::invalid_argument
const char* kernel_name(KernelType t);

// The kernel with its type fixed at compile time, so that a pass's per-pair loop has no branch
// on the type (Kernel::visit). The cubic spline's two pieces are both computed and the one in
// range taken as their minimum, which is exact: on [0, 1/2] the outer piece exceeds the inner by
// 8 (1/2 - q)^3 >= 0 (W) and by 6 q (1 - 2q) sigma/h^2 >= 0 (dW/dr / r, with r clamped to h/2
// there), on [1/2, 1] the inner exceeds the outer by 8 (q - 1/2)^3 and 6 (2q - 1)^2 / q sigma/h^2.
// A min compiles to vminss with no branch; the former `q <= 1/2 ? inner : outer` with the division
// inside made g++ 12 branch on every pair, about half of them mispredicted (perf annotate of the
// density-divergence pass).
template <int D, KernelType T>
struct KernelOf {
  Real h, inv_h, sigma;

  // W(r), r >= 0.
  Real W(Real r) const {
    const Real q = std::min(r * inv_h, Real(1));
    const Real s = Real(1) - q;
    Real w;
    if constexpr (T == KernelType::cubic_spline) {
      const Real inner = sigma * (Real(6) * q * q * (q - Real(1)) + Real(1));
      const Real outer = sigma * Real(2) * s * s * s;
      w = std::min(inner, outer);
    } else {
      const Real s2 = s * s;
      w = sigma * s2 * s2 * (Real(1) + Real(4) * q);
    }
    return r >= h ? Real(0) : w;  // compare r itself: r * (1/h) may round below 1 at r = h
  }

  // dW/dr divided by r (so that gradW = xij * dW_over_r(r)); finite at r = 0.
  Real dW_over_r(Real r) const {
    const Real q = std::min(r * inv_h, Real(1));
    const Real s = Real(1) - q;
    Real g;
    if constexpr (T == KernelType::cubic_spline) {
      const Real inner = sigma * inv_h * inv_h * (Real(18) * q - Real(12));           // d/dq(6q^3-6q^2)/q
      const Real outer = -sigma * Real(6) * s * s * inv_h / std::max(r, Real(0.5) * h);  // unchanged for r > h/2
      g = std::min(inner, outer);
    } else {
      g = -sigma * Real(20) * s * s * s * inv_h * inv_h;  // d/dq[(1-q)^4(1+4q)] = -20q(1-q)^3
    }
    return r >= h ? Real(0) : g;
  }
};

template <int D>
struct Kernel {
  static_assert(D == 2 || D == 3);
  KernelType type = KernelType::cubic_spline;
  Real h = 1;
  Real inv_h = 1;
  Real sigma = 0;  // normalisation

  Kernel() = default;
  Kernel(KernelType t, Real support) : type(t), h(support), inv_h(Real(1) / support) {
    const double pi = std::numbers::pi;
    const double hd = D == 2 ? double(h) * h : double(h) * h * h;
    if (type == KernelType::cubic_spline)
      sigma = Real((D == 2 ? 40.0 / (7.0 * pi) : 8.0 / pi) / hd);
    else
      sigma = Real((D == 2 ? 7.0 / pi : 21.0 / (2.0 * pi)) / hd);
  }

  // f(k) with k the KernelOf of this kernel's type: the passes branch on the type once, here.
  template <class F>
  decltype(auto) visit(F&& f) const {
    if (type == KernelType::cubic_spline) return f(KernelOf<D, KernelType::cubic_spline>{h, inv_h, sigma});
    return f(KernelOf<D, KernelType::wendland_c2>{h, inv_h, sigma});
  }

  Real W(Real r) const {
    return visit([r](const auto& k) { return k.W(r); });
  }
  Real dW_over_r(Real r) const {
    return visit([r](const auto& k) { return k.dW_over_r(r); });
  }

  // Gradient with respect to x_i of W(|xij|), xij = x_i - x_j.
  Vec<D> gradW(const Vec<D>& xij, Real r) const {
    if (r <= Real(0)) return Vec<D>::Zero();
    return xij * dW_over_r(r);
  }

  Real W0() const { return W(0); }
};

}  // namespace sph
