// Kernel battery (STYLE.md "Build and tests"): partition of unity, zero gradient sum and first
// moments on a regular lattice, gradient consistency, compact support, normalisation by
// quadrature, gradient against finite differences, continuity of the cubic spline's branches.
// Every check runs for both kernels in 2D and 3D.
//
// Lattice sums: by Poisson summation, sum_j W(x - x_j) dx^D - 1 is the sum of the kernel's
// Fourier transform at the non-zero reciprocal lattice vectors 2 pi k / dx (the aliasing error).
// It is small but not zero at h = 2 dx and falls quickly as h/dx grows, so every lattice test runs
// at h = 2 dx (the project's ratio) and at h = 4 dx with a tighter tolerance, and also checks
// that the finer ratio is the more accurate one.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "common/kernel.hpp"

namespace sph {
namespace {

constexpr KernelType kernel_types[] = {KernelType::cubic_spline, KernelType::wendland_c2};

// Offsets of the evaluation point x inside a lattice cell, in units of dx: two symmetric ones
// (on a lattice point, at a cell centre) and two generic off-lattice ones.
constexpr double symmetric_offsets[2][3] = {{0, 0, 0}, {0.5, 0.5, 0.5}};
constexpr double generic_offsets[2][3] = {{0.25, 0.1, 0.4}, {0.37, 0.81, 0.13}};

template <int D>
Vec<D> offset_point(const double (&o)[3], Real dx) {
  Vec<D> x;
  for (int d = 0; d < D; ++d) x[d] = Real(o[d]) * dx;
  return x;
}

// Calls f(x_j) for the lattice points k dx, k in [-n, n]^D.
template <int D, class F>
void for_lattice(int n, Real dx, F&& f) {
  Eigen::Matrix<int, D, 1> k = Eigen::Matrix<int, D, 1>::Constant(-n);
  while (true) {
    f(Vec<D>(k.template cast<Real>() * dx));
    int d = 0;
    for (; d < D; ++d) {
      if (++k[d] <= n) break;
      k[d] = -n;
    }
    if (d == D) break;
  }
}

struct LatticeSums {
  double pou = 0;                                         // sum_j W(x - x_j) dx^D
  Eigen::Vector3d moment{0, 0, 0};                        // sum_j (x_j - x) W dx^D  (first D entries used)
  Eigen::Vector3d grad{0, 0, 0};                          // sum_j gradW(x - x_j) dx^D
  Eigen::Matrix3d grad_moment = Eigen::Matrix3d::Zero();  // sum_j (x_j - x) gradW^T dx^D
  double grad_abs = 0;                                    // sum_j |gradW| dx^D, the scale of the cancellation
};

// Lattice sums in double of kernel values computed in Real.
template <int D>
LatticeSums lattice_sums(const Kernel<D>& K, Real dx, const Vec<D>& x) {
  const int n = int(std::ceil(K.h / dx)) + 2;  // covers the support from any x in the cell
  const double vol = std::pow(double(dx), D);
  LatticeSums s;
  for_lattice<D>(n, dx, [&](const Vec<D>& xj) {
    const Vec<D> xij = x - xj;
    const Real r = xij.norm();
    const double w = double(K.W(r)) * vol;
    const Vec<D> g = K.gradW(xij, r);
    s.pou += w;
    s.grad_abs += double(g.norm()) * vol;
    for (int a = 0; a < D; ++a) {
      s.moment[a] += double(xj[a] - x[a]) * w;
      s.grad[a] += double(g[a]) * vol;
      for (int b = 0; b < D; ++b) s.grad_moment(a, b) += double(xj[a] - x[a]) * double(g[b]) * vol;
    }
  });
  return s;
}

// Tolerances of the lattice tests, by kernel and h/dx. They bound the aliasing error described at
// the top. The cubic spline (the M4 B-spline, exact partition of unity on a 1D lattice at this
// ratio) is within a few 1e-3 of unity at h = 2 dx in 2D and 3D; Wendland C2, whose transform
// decays more slowly, is known to need more neighbours (Dehnen & Aly 2012) and is off by a few
// percent at h = 2 dx. At h = 4 dx both are an order of magnitude better. The first moment and the
// gradient moment are derivatives of the same aliasing sum, so their errors scale alike, the
// gradient moment's about ten times the value's (one power of the wave number more).
struct LatticeTolerance {
  double pou, moment_over_h, grad_moment;
};
LatticeTolerance lattice_tolerance(KernelType t, int ratio) {
  if (ratio == 2)
    return t == KernelType::cubic_spline ? LatticeTolerance{1e-2, 3e-3, 6e-2} : LatticeTolerance{5e-2, 1e-2, 6e-2};
  return t == KernelType::cubic_spline ? LatticeTolerance{5e-4, 2e-4, 5e-3} : LatticeTolerance{3e-3, 3e-4, 5e-3};
}

template <int D>
void check_partition_of_unity(KernelType t) {
  const Real dx = Real(0.05);
  double worst[2] = {0, 0};
  for (int ratio : {2, 4}) {
    const Kernel<D> K(t, Real(ratio) * dx);
    const double tol = lattice_tolerance(t, ratio).pou;
    double& w = worst[ratio == 2 ? 0 : 1];
    for (auto* offs : {&symmetric_offsets, &generic_offsets})
      for (auto& o : *offs) {
        const double pou = lattice_sums<D>(K, dx, offset_point<D>(o, dx)).pou;
        EXPECT_NEAR(pou, 1.0, tol) << kernel_name(t) << " D=" << D << " h=" << ratio << "dx offset (" << o[0] << ", "
                                   << o[1] << ", " << o[2] << ")";
        w = std::max(w, std::abs(pou - 1.0));
      }
  }
  // The finer ratio must be the more accurate one.
  EXPECT_LT(worst[1], worst[0]) << kernel_name(t) << " D=" << D;
}

template <int D>
void check_gradient_sum_symmetric(KernelType t) {
  const Real dx = Real(0.05);
  for (int ratio : {2, 4}) {
    const Kernel<D> K(t, Real(ratio) * dx);
    for (auto& o : symmetric_offsets) {
      const LatticeSums s = lattice_sums<D>(K, dx, offset_point<D>(o, dx));
      ASSERT_GT(s.grad_abs, 0.1 / K.h);  // the terms themselves are O(1/h): a real cancellation
      // Symmetric pairs cancel up to the rounding of x - x_j in float: 1e-5 of the sum of |terms|.
      for (int a = 0; a < D; ++a)
        EXPECT_LE(std::abs(s.grad[a]), 1e-5 * s.grad_abs)
            << kernel_name(t) << " D=" << D << " h=" << ratio << "dx offset " << o[0] << " axis " << a;
    }
  }
}

template <int D>
void check_first_moments(KernelType t) {
  const Real dx = Real(0.05);
  for (int ratio : {2, 4}) {
    const Kernel<D> K(t, Real(ratio) * dx);
    const double tol = lattice_tolerance(t, ratio).moment_over_h;
    for (auto& o : generic_offsets) {
      const LatticeSums s = lattice_sums<D>(K, dx, offset_point<D>(o, dx));
      EXPECT_LE(s.moment.norm() / K.h, tol) << kernel_name(t) << " D=" << D << " h=" << ratio << "dx offset " << o[0];
    }
    // On a symmetric point the first moment vanishes up to rounding.
    for (auto& o : symmetric_offsets) {
      const LatticeSums s = lattice_sums<D>(K, dx, offset_point<D>(o, dx));
      EXPECT_LE(s.moment.norm() / K.h, 1e-6) << kernel_name(t) << " D=" << D << " h=" << ratio << "dx offset " << o[0];
    }
  }
}

// sum_j (x_j - x) gradW(x - x_j)^T dx^D ~ identity: the discrete form of -int u (grad W)^T du = I
// (integration by parts), so it checks the gradient's normalisation and sign.
template <int D>
void check_gradient_moment(KernelType t) {
  const Real dx = Real(0.05);
  for (int ratio : {2, 4}) {
    const Kernel<D> K(t, Real(ratio) * dx);
    const double tol = lattice_tolerance(t, ratio).grad_moment;
    for (auto* offs : {&symmetric_offsets, &generic_offsets})
      for (auto& o : *offs) {
        const LatticeSums s = lattice_sums<D>(K, dx, offset_point<D>(o, dx));
        for (int a = 0; a < D; ++a)
          for (int b = 0; b < D; ++b)
            EXPECT_NEAR(s.grad_moment(a, b), a == b ? 1.0 : 0.0, tol)
                << kernel_name(t) << " D=" << D << " h=" << ratio << "dx offset " << o[0] << " (" << a << "," << b
                << ")";
      }
  }
}

template <int D>
void check_compact_support(KernelType t) {
  const Real h = Real(0.1);
  const Kernel<D> K(t, h);
  for (double q : {1.0, 1.0 + 1e-6, 1.001, 1.5, 10.0, 1e6}) {
    const Real r = Real(q) * h;
    EXPECT_EQ(K.W(r), Real(0)) << kernel_name(t) << " q=" << q;
    EXPECT_EQ(K.dW_over_r(r), Real(0)) << kernel_name(t) << " q=" << q;
    Vec<D> xij = Vec<D>::Zero();
    xij[0] = r;
    EXPECT_TRUE(K.gradW(xij, r).isZero(0)) << kernel_name(t) << " q=" << q;
  }
  // Inside the support W > 0 and the gradient is non-zero and points from j to i, i.e. against
  // xij (dW/dr < 0), down to just below h (q = 1 - 1e-3 keeps (1-q)^4 far from underflow).
  for (double q : {0.0, 1e-4, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999}) {
    const Real r = Real(q) * h;
    EXPECT_GT(K.W(r), Real(0)) << kernel_name(t) << " q=" << q;
    EXPECT_TRUE(std::isfinite(K.dW_over_r(r))) << kernel_name(t) << " q=" << q;
    if (q > 0) {
      EXPECT_LT(K.dW_over_r(r), Real(0)) << kernel_name(t) << " q=" << q;
      Vec<D> xij = Vec<D>::Zero();
      xij[D - 1] = r;
      const Vec<D> g = K.gradW(xij, r);
      EXPECT_LT(g[D - 1], Real(0)) << kernel_name(t) << " q=" << q;
      EXPECT_EQ(g.head(D - 1).norm(), Real(0));
    }
  }
  // W decreases monotonically through the support.
  Real prev = K.W(0);
  for (int k = 1; k <= 1000; ++k) {
    const Real w = K.W(h * Real(k) / 1000);
    EXPECT_LE(w, prev) << kernel_name(t) << " r=" << k << "/1000 h";
    prev = w;
  }
  EXPECT_EQ(K.W0(), K.W(0));
  EXPECT_EQ(K.gradW(Vec<D>::Zero(), Real(0)), Vec<D>::Zero());
}

// Composite Simpson in double of omega_D int_0^h r^(D-1) W(r) dr (omega_2 = 2 pi, omega_3 = 4 pi),
// split at h/2 where the cubic spline changes branch (both pieces are polynomials). With 4000
// panels the quadrature error is below 1e-10; the float kernel values add ~1e-7. So 1e-4 tests
// the normalisation sigma (a wrong constant is off by tens of percent) with a wide margin.
template <int D>
double ball_integral(const Kernel<D>& K) {
  const double omega = D == 2 ? 2 * std::numbers::pi : 4 * std::numbers::pi;
  auto f = [&](double r) { return std::pow(r, D - 1) * double(K.W(Real(r))); };
  auto simpson = [&](double a, double b, int n) {
    const double step = (b - a) / n;
    double s = f(a) + f(b);
    for (int k = 1; k < n; ++k) s += (k % 2 ? 4 : 2) * f(a + k * step);
    return s * step / 3;
  };
  const double h = K.h;
  return omega * (simpson(0, h / 2, 2000) + simpson(h / 2, h, 2000));
}

template <int D>
void check_normalisation(KernelType t) {
  for (double h : {0.01, 0.1, 1.0, 3.0}) {
    const Kernel<D> K(t, Real(h));
    EXPECT_NEAR(ball_integral<D>(K), 1.0, 1e-4) << kernel_name(t) << " D=" << D << " h=" << h;
  }
}

// Central differences of W against gradW at random points in and just outside the support.
// Step e = 2e-3 h. Truncation error ~ e^2/6 |W'''| ~ 1e-6 * 36 sigma/h ~ 4e-5 sigma/h; rounding of
// W in float (~3e-7 sigma) over 2e gives ~1e-4 sigma/h, and rounding of the perturbed r about as
// much. |gradW| peaks near 2 sigma/h. Tolerance: 1e-3 relative plus an absolute floor of
// 1e-3 sigma/h, about ten times the expected error.
template <int D>
void check_gradient_finite_difference(KernelType t) {
  const Real h = Real(0.1);
  const Kernel<D> K(t, h);
  std::mt19937 rng(1234 + D);
  std::uniform_real_distribution<double> u(-1.1, 1.1);
  const Real e = Real(2e-3) * h;
  const double floor = 1e-3 * double(K.sigma) / double(h);
  int tested = 0;
  while (tested < 400) {
    Vec<D> x;
    for (int d = 0; d < D; ++d) x[d] = Real(u(rng)) * h;
    const Real r = x.norm();
    if (r > Real(1.1) * h || r < Real(0.02) * h) continue;
    ++tested;
    const Vec<D> g = K.gradW(x, r);
    for (int d = 0; d < D; ++d) {
      Vec<D> xp = x, xm = x;
      xp[d] += e;
      xm[d] -= e;
      const Real step = xp[d] - xm[d];  // the step actually taken in float
      const double fd = (double(K.W(xp.norm())) - double(K.W(xm.norm()))) / double(step);
      EXPECT_NEAR(double(g[d]), fd, 1e-3 * std::abs(fd) + floor)
          << kernel_name(t) << " D=" << D << " q=" << r / h << " axis " << d;
    }
  }
}

// The cubic spline's two branches meet at q = 1/2 with equal value and equal gradient.
template <int D>
void check_cubic_continuity() {
  const Kernel<D> K(KernelType::cubic_spline, Real(0.1));
  const Real r = Real(0.5) * K.h;
  const Real below = std::nextafter(r, Real(0)), above = std::nextafter(r, Real(1));
  // Value at q = 1/2 is sigma/4 on both sides; float rounding near there is ~1e-7 sigma and W
  // changes by |W'| * ulp(r) ~ 1e-7 sigma across the two neighbouring floats.
  EXPECT_NEAR(K.W(r), K.sigma / 4, 1e-6 * K.sigma);
  EXPECT_NEAR(K.W(below), K.W(above), 1e-6 * K.sigma);
  // dW/dr / r = -3 sigma / h^2 at q = 1/2 on both branches.
  const double g = -3.0 * K.sigma / (double(K.h) * K.h);
  EXPECT_NEAR(K.dW_over_r(below), g, 1e-5 * std::abs(g));
  EXPECT_NEAR(K.dW_over_r(above), g, 1e-5 * std::abs(g));
  // And W is continuous (no jump) along a fine sweep through q = 1/2: neighbouring samples
  // differ by at most |W'|max * step = 2 sigma/h * 1e-4 h.
  Real prev = K.W(Real(0.49) * K.h);
  for (int k = 1; k <= 200; ++k) {
    const Real w = K.W((Real(0.49) + Real(k) * Real(1e-4)) * K.h);
    EXPECT_LE(std::abs(w - prev), Real(3e-4) * K.sigma) << "k=" << k;
    prev = w;
  }
}

TEST(Kernel, PartitionOfUnityOnLattice) {
  for (auto t : kernel_types) {
    check_partition_of_unity<2>(t);
    check_partition_of_unity<3>(t);
  }
}

TEST(Kernel, ZeroGradientSumOnSymmetricLattice) {
  for (auto t : kernel_types) {
    check_gradient_sum_symmetric<2>(t);
    check_gradient_sum_symmetric<3>(t);
  }
}

TEST(Kernel, FirstMomentsVanishOnLattice) {
  for (auto t : kernel_types) {
    check_first_moments<2>(t);
    check_first_moments<3>(t);
  }
}

TEST(Kernel, GradientMomentIsIdentity) {
  for (auto t : kernel_types) {
    check_gradient_moment<2>(t);
    check_gradient_moment<3>(t);
  }
}

TEST(Kernel, CompactSupport) {
  for (auto t : kernel_types) {
    check_compact_support<2>(t);
    check_compact_support<3>(t);
  }
}

TEST(Kernel, IntegratesToOneOverTheBall) {
  for (auto t : kernel_types) {
    check_normalisation<2>(t);
    check_normalisation<3>(t);
  }
}

TEST(Kernel, GradientMatchesFiniteDifferences) {
  for (auto t : kernel_types) {
    check_gradient_finite_difference<2>(t);
    check_gradient_finite_difference<3>(t);
  }
}

TEST(Kernel, CubicSplineContinuousAtHalf) {
  check_cubic_continuity<2>();
  check_cubic_continuity<3>();
}

// The header promises W = 0 for r >= h, and the neighbour search includes pairs at exactly
// r = h (|xij|^2 <= h^2), so W(h) and gradW at r = h must be exactly zero. Computing
// q = r * inv_h rounds to 0.99999994 for about one support radius in eight (inv_h = 1/h rounded
// down); kernel.hpp therefore compares r with h directly. These radii were failing cases.
TEST(Kernel, ZeroAtExactlyTheSupportRadius) {
  for (Real h : {Real(0.1), Real(0.025), Real(1.46841216), Real(3.96827769), Real(5.2459569)})
    for (auto t : kernel_types) {
      const Kernel<2> K2(t, h);
      const Kernel<3> K3(t, h);
      EXPECT_EQ(K2.W(h), Real(0)) << kernel_name(t) << " h=" << h << " q=" << h * K2.inv_h;
      EXPECT_EQ(K3.W(h), Real(0)) << kernel_name(t) << " h=" << h;
      EXPECT_EQ(K2.dW_over_r(h), Real(0)) << kernel_name(t) << " h=" << h;
      EXPECT_EQ(K3.dW_over_r(h), Real(0)) << kernel_name(t) << " h=" << h;
    }
}

TEST(Kernel, NamesRoundTrip) {
  for (auto t : kernel_types) EXPECT_EQ(parse_kernel_type(kernel_name(t)), t);
  EXPECT_THROW(parse_kernel_type("gaussian"), std::invalid_argument);
}

}  // namespace
}  // namespace sph
