// Metrics (DESIGN section 5): density errors, splash fraction, probe pressure (Shepard
// interpolation), energies, divergence tests; thread-count independence of the reductions.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <limits>
#include <random>
#include <type_traits>
#include <vector>

#include "common/metrics.hpp"
#include "common/setup.hpp"
#include "common/sph_passes.hpp"

namespace sph {
namespace {

template <int D>
Box<D> cube(double lo, double hi) {
  Box<D> b;
  b.min.setConstant(Real(lo));
  b.max.setConstant(Real(hi));
  return b;
}

// A state of the given fluid (and boundary) positions with build_state's constants, neighbour
// lists and densities.
template <int D>
State<D> make_state(KernelType t, Real dx, const std::vector<Vec<D>>& fluid, const std::vector<Vec<D>>& boundary = {}) {
  State<D> s;
  s.dx = dx;
  s.h = 2 * dx;
  s.kernel = Kernel<D>(t, s.h);
  s.rho0 = 1000;
  s.mass = prototype_mass<D>(s.kernel, dx, s.rho0);
  s.prototype_neighbours = Index(prototype_neighbours<D>(dx, s.h).size());
  s.fluid.resize(Index(fluid.size()));
  for (Index i = 0; i < s.fluid.size(); ++i) {
    s.fluid.x[i] = fluid[size_t(i)];
    s.fluid.rho[i] = s.rho0;
    s.fluid.id[i] = i;
  }
  s.boundary.x = boundary;
  s.init_boundary();
  s.update_neighbours();
  compute_density(s, s.fluid.x.data(), s.fluid.rho.data());
  return s;
}

// A state holding only densities (what density_errors reads).
State<2> with_densities(const std::vector<Real>& rho) {
  State<2> s;
  s.rho0 = 1000;
  s.fluid.resize(Index(rho.size()));
  s.fluid.rho = rho;
  return s;
}

TEST(Metrics, DensityErrorsByDefinition) {
  // rho/rho0 - 1 = 0, +1%, -1%, +3%.
  const State<2> s = with_densities({1000, 1010, 990, 1030});
  const DensityErrors e = density_errors(s);
  // Each term is rounded in float (~1e-7 relative to 1): 1e-6 absolute tolerance.
  EXPECT_NEAR(e.avg, (0 + 0.01 + 0 + 0.03) / 4, 1e-6);  // compression only
  EXPECT_NEAR(e.abs, (0 + 0.01 + 0.01 + 0.03) / 4, 1e-6);
  EXPECT_NEAR(e.signed_, (0 + 0.01 - 0.01 + 0.03) / 4, 1e-6);
  EXPECT_NEAR(e.max, 0.03, 1e-6);
  EXPECT_NEAR(compression_error(1030, 1000), 0.03f, 1e-6f);
  EXPECT_EQ(compression_error(900, 1000), 0.0f);

  // All expanded: no compression at all, but abs and signed see it.
  const DensityErrors x = density_errors(with_densities({950, 980}));
  EXPECT_EQ(x.avg, 0.0);
  EXPECT_EQ(x.max, 0.0);
  EXPECT_NEAR(x.abs, 0.035, 1e-6);
  EXPECT_NEAR(x.signed_, -0.035, 1e-6);

  // No fluid: zeros, not NaN.
  const DensityErrors z = density_errors(with_densities({}));
  EXPECT_EQ(z.avg, 0.0);
  EXPECT_EQ(z.abs, 0.0);
  EXPECT_EQ(z.signed_, 0.0);
  EXPECT_EQ(z.max, 0.0);
}

TEST(Metrics, DensityErrorsOverManyBlocksAndThreads) {
  // More particles than one reduction block (1024), with a known mean: rho = rho0 (1 + c_i),
  // c_i cycling over {-2, 0, 1, 3} %.
  const int n = 5003;
  const double c[4] = {-0.02, 0.0, 0.01, 0.03};
  std::vector<Real> rho(n);
  double avg = 0, abs = 0, sgn = 0;
  for (int i = 0; i < n; ++i) {
    rho[size_t(i)] = Real(1000 * (1 + c[i % 4]));
    const double r = (double(rho[size_t(i)]) - 1000) / 1000;
    avg += std::max(r, 0.0) / n, abs += std::abs(r) / n, sgn += r / n;
  }
  const State<2> s = with_densities(rho);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const DensityErrors one = density_errors(s);
  omp_set_num_threads(2);
  const DensityErrors two = density_errors(s);
  omp_set_num_threads(saved);
  EXPECT_NEAR(one.avg, avg, 1e-6);
  EXPECT_NEAR(one.abs, abs, 1e-6);
  EXPECT_NEAR(one.signed_, sgn, 1e-6);
  EXPECT_NEAR(one.max, 0.03, 1e-6);
  // Bit for bit the same with 1 and 2 threads (fixed blocks, fixed order).
  EXPECT_EQ(one.avg, two.avg);
  EXPECT_EQ(one.abs, two.abs);
  EXPECT_EQ(one.signed_, two.signed_);
  EXPECT_EQ(one.max, two.max);
}

TEST(Metrics, SplashFractionCountsFluidAndBoundaryNeighbours) {
  // Hand-made lists: prototype 12 neighbours, so "splashed" means fewer than 3 in total.
  State<2> s;
  s.prototype_neighbours = 12;
  s.fluid.resize(6);
  const std::vector<Index> ff_counts = {0, 2, 3, 12, 1, 2};
  const std::vector<Index> fb_counts = {0, 0, 0, 0, 1, 1};  // 4: 2 in all, 5: 3 in all
  for (auto [counts, list] : {std::pair{&ff_counts, &s.ff}, std::pair{&fb_counts, &s.fb}}) {
    list->offsets = {0};
    for (Index c : *counts) {
      for (Index k = 0; k < c; ++k) list->indices.push_back(0);
      list->offsets.push_back(Index(list->indices.size()));
    }
  }
  // Below 3: particles 0 (0), 1 (2), 4 (2). Not: 2 (3, exactly a quarter), 3, 5 (2 + 1).
  EXPECT_DOUBLE_EQ(splash_fraction(s), 3.0 / 6.0);
  State<2> empty;
  EXPECT_EQ(splash_fraction(empty), 0.0);
}

TEST(Metrics, SplashFractionOfALatticeWithDroplets) {
  const Real dx = Real(0.05);
  auto pts = fill_box<2>(cube<2>(0, 0.5), dx);  // 10 x 10
  const Index lattice = Index(pts.size());
  // Three lone droplets and a pair (each the other's only neighbour): 5 splashed particles.
  // The lattice's corners keep at least 3 neighbours (the prototype's quarter).
  for (double x : {2.0, 3.0, 4.0}) pts.push_back(Vec<2>(Real(x), Real(x)));
  pts.push_back(Vec<2>(Real(5), Real(1)));
  pts.push_back(Vec<2>(Real(5.05), Real(1)));
  const State<2> s = make_state<2>(KernelType::cubic_spline, dx, pts);
  EXPECT_DOUBLE_EQ(splash_fraction(s), 5.0 / double(lattice + 5));
}

// Shepard interpolation on the rest lattice. Where the whole support of the probe and of its
// neighbours is inside the lattice, every weight m/rho_j W is m/rho0 W, and for p = a + b.x the
// error is b . sum_j W_j (x_j - x) / sum_j W_j: the lattice first moment (normalised), which the
// kernel battery bounds by 3e-3 h for the cubic spline and 1e-2 h for Wendland C2 at h = 2 dx.
// Tolerance |b| h times that bound, plus float rounding of p (1e-6 relative).
template <int D>
void check_probe_linear_field(KernelType t) {
  const Real dx = D == 2 ? Real(0.02) : Real(0.05);
  const Box<D> box = D == 2 ? cube<D>(0, 1) : cube<D>(-0.25, 0.5);
  State<D> s = make_state<D>(t, dx, fill_box<D>(box, dx));
  const double a = 2000;
  Eigen::Matrix<double, D, 1> b;
  b[0] = 300, b[1] = -700;
  if (D == 3) b[D - 1] = 500;
  auto field = [&](const Vec<D>& x) { return a + b.dot(x.template cast<double>()); };
  for (Index i = 0; i < s.fluid.size(); ++i) s.fluid.p[i] = Real(field(s.fluid.x[i]));
  const double moment = t == KernelType::cubic_spline ? 3e-3 : 1e-2;
  const double tol_linear = b.norm() * double(s.h) * moment;
  std::mt19937 rng(5 + D);
  for (int k = 0; k < 50; ++k) {
    // Random probes at least 2h + dx inside the lattice.
    Vec<D> x;
    for (int d = 0; d < D; ++d) {
      std::uniform_real_distribution<double> u(box.min[d] + 2 * s.h + dx, box.max[d] - 2 * s.h - dx);
      x[d] = Real(u(rng));
    }
    const double want = field(x);
    EXPECT_NEAR(probe_pressure(s, x), want, tol_linear + 1e-6 * std::abs(want))
        << kernel_name(t) << " at " << x.transpose();
  }
  // On a lattice point the neighbourhood is symmetric: the linear field is reproduced up to rounding.
  for (Index i = 0; i < s.fluid.size(); i += 97) {
    const Vec<D> x = s.fluid.x[i];
    Box<D> inner = box;
    inner.min.array() += 2 * s.h + dx;
    inner.max.array() -= 2 * s.h + dx;
    if (!inner.contains(x)) continue;
    EXPECT_NEAR(probe_pressure(s, x), field(x), 1e-5 * std::abs(field(x))) << kernel_name(t) << " at " << x.transpose();
  }
  // Shepard reproduces a constant wherever the fluid covers at least half of the probe's
  // support (no walls here: of all of it), up to the lattice's face; at its corners and outside
  // the probe reads 0 (a dry sensor), and far from all fluid too.
  for (Index i = 0; i < s.fluid.size(); ++i) s.fluid.p[i] = Real(1234.5);
  Vec<D> face = Real(0.5) * (box.min + box.max);
  face[0] = box.min[0] + Real(0.5) * dx;  // on the outer row's centres of a face
  for (const Vec<D>& x : {face, Vec<D>(box.max - Vec<D>::Constant(dx / 3))}) {  // and inside a corner
    ASSERT_GE(probe_completeness(s, x), probe_completeness_min) << kernel_name(t) << " at " << x.transpose();
    EXPECT_NEAR(probe_pressure(s, x), 1234.5, 1e-6 * 1234.5) << kernel_name(t) << " at " << x.transpose();
  }
  Vec<D> corner = box.min, outside = box.min, far = box.min;
  outside.array() -= Real(0.3) * s.h;
  far.array() -= Real(2) * s.h;
  for (const Vec<D>& x : {corner, outside, far}) {
    EXPECT_LT(probe_completeness(s, x), probe_completeness_min) << kernel_name(t) << " at " << x.transpose();
    EXPECT_EQ(probe_pressure(s, x), 0.0) << kernel_name(t) << " at " << x.transpose();
  }
}

TEST(Metrics, ProbePressureInterpolatesLinearField) {
  for (auto t : {KernelType::cubic_spline, KernelType::wendland_c2}) {
    check_probe_linear_field<2>(t);
    check_probe_linear_field<3>(t);
  }
}

TEST(Metrics, Energies) {
  State<2> s;
  s.mass = Real(0.25);
  s.gravity = Vec<2>(0, Real(-9.81));
  s.fluid.resize(3);
  s.fluid.x = {Vec<2>(0, 1), Vec<2>(1, 2), Vec<2>(-1, Real(-0.5))};
  s.fluid.v = {Vec<2>(1, 0), Vec<2>(0, -2), Vec<2>(3, 4)};
  EXPECT_NEAR(kinetic_energy(s), 0.5 * 0.25 * (1 + 4 + 25), 1e-6);
  EXPECT_NEAR(potential_energy(s), 0.25 * 9.81 * (1 + 2 - 0.5), 1e-5);  // -m g.x, zero at the origin
}

// The speed scale of a scene: sqrt(v0^2 + 2 |g| H), H the container's extent along gravity; the
// container's diagonal per second of the run where nothing falls or moves.
TEST(Metrics, SceneSpeedScale) {
  Scenario sc;
  sc.container.min = {0, 0, 0};
  sc.container.max = {4, 2, 1};
  sc.gravity = {0, -9.81, 0};
  BoxSpec f;
  f.min = {0, 0, 0};
  f.max = {1, 1, 1};
  f.velocity = {0, -3, 4};  // 5 m/s
  sc.fluid = {f, f};
  sc.fluid[0].velocity = {1, 0, 0};
  EXPECT_NEAR(scene_speed_scale(sc), std::sqrt(25 + 2 * 9.81 * 2), 1e-12);
  sc.gravity = {3, 0, -4};  // |g| = 5 along (0.6, 0, -0.8): H = 0.6 * 4 + 0.8 * 1
  EXPECT_NEAR(scene_speed_scale(sc), std::sqrt(25 + 2 * 5 * (0.6 * 4 + 0.8 * 1)), 1e-12);
  sc.gravity = {0, 0, 0};
  sc.fluid[1].velocity = {0, 0, 0};
  sc.fluid[0].velocity = {0, 0, 0};
  sc.t_end = 2;
  EXPECT_NEAR(scene_speed_scale(sc), std::sqrt(16.0 + 4 + 1) / 2, 1e-12);
  // build_state sets the limit at speed_limit_factor scales.
  sc.gravity = {0, -9.81};
  sc.container.min = {0, 0};
  sc.container.max = {1, 2};
  f.min = {0, 0};
  f.max = {1, 1};
  f.velocity = {0, 0};
  sc.fluid = {f};
  sc.dimension = 2;
  sc.particles = 200;
  const State<2> s = build_state<2>(sc);
  EXPECT_NEAR(double(s.speed_limit), speed_limit_factor * std::sqrt(2 * 9.81 * 2), 1e-4);
}

TEST(Metrics, DivergenceTests) {
  State<2> s;
  s.h = Real(0.1);
  s.rho0 = 1000;
  s.container = cube<2>(0, 1);
  s.fluid.resize(2);
  s.fluid.x = {Vec<2>(Real(0.5), Real(0.5)), Vec<2>(Real(1.05), Real(0.5))};  // outside by h/2: fine
  EXPECT_EQ(position_divergence(s), "");
  s.fluid.x[1][0] = Real(1.11);  // outside by more than h
  EXPECT_NE(position_divergence(s), "");
  s.fluid.x[1][0] = Real(0.5);
  s.fluid.v[0][1] = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_NE(position_divergence(s), "");
  s.fluid.v[0][1] = 0;
  s.fluid.x[0][0] = std::numeric_limits<Real>::infinity();
  EXPECT_NE(position_divergence(s), "");
  s.fluid.x[0][0] = Real(0.5);
  EXPECT_EQ(position_divergence(s), "");

  // A particle faster than the speed limit has diverged, one at it has not.
  s.speed_limit = Real(40);
  s.fluid.v[1] = Vec<2>(Real(24), Real(-32));  // |v| = 40
  EXPECT_EQ(position_divergence(s), "");
  s.fluid.v[1] = Vec<2>(Real(24), Real(-32.1));
  const std::string fast = position_divergence(s);
  EXPECT_NE(fast.find("faster than 40 m/s"), std::string::npos) << fast;
  s.fluid.v[1].setZero();

  DensityErrors e;
  e.max = 0.5;
  EXPECT_EQ(density_divergence(s, e), "");
  e.max = 1.5;
  EXPECT_NE(density_divergence(s, e), "");
  e.max = 0;
  e.avg = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(density_divergence(s, e), "");
}

TEST(Metrics, MeasureStateCollectsEverything) {
  const Real dx = Real(0.05);
  State<2> s = make_state<2>(KernelType::cubic_spline, dx, fill_box<2>(cube<2>(0, 0.5), dx));
  for (Index i = 0; i < s.fluid.size(); ++i) s.fluid.p[i] = 10, s.fluid.v[i] = Vec<2>(0, -1);
  s.gravity = Vec<2>(0, Real(-9.81));
  const DensityErrors e = density_errors(s);
  const StepMetrics m = measure_state<2>(s, {Vec<2>(Real(0.25), Real(0.25)), Vec<2>(5, 5)}, e);
  ASSERT_EQ(m.probe_pressure.size(), 2u);
  EXPECT_NEAR(m.probe_pressure[0], 10.0, 1e-4);  // plus the body force's term, zero by symmetry to rounding
  EXPECT_EQ(m.probe_pressure[1], 0.0);
  EXPECT_NEAR(m.v_max, 1.0, 1e-6);
  EXPECT_EQ(m.kinetic_energy, kinetic_energy(s));
  EXPECT_EQ(m.potential_energy, potential_energy(s));
  EXPECT_EQ(m.splash_fraction, 0.0);
  EXPECT_EQ(m.density.avg, e.avg);
}

// measure_state and density_errors take every quantity in one pass (deterministic_reduce); each
// must be bit for bit what its own function (one pass per quantity) gives, over several
// reduction blocks, with splashed particles and random velocities, on 1 and 2 threads.
TEST(Metrics, OnePassMetricsEqualTheirOwnPasses) {
  const Real dx = Real(0.02);
  std::vector<Vec<2>> x = fill_box<2>(cube<2>(0, 0.8), dx);  // 1600 particles: two blocks
  for (int k = 0; k < 7; ++k) x.push_back(Vec<2>(Real(3 + k), Real(3)));  // lone droplets
  State<2> s = make_state<2>(KernelType::cubic_spline, dx, x);
  ASSERT_GT(s.fluid.size(), 2 * reduction_block - 600);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-2, 2);
  for (Index i = 0; i < s.fluid.size(); ++i) s.fluid.v[i] = Vec<2>(u(rng), u(rng));
  s.gravity = Vec<2>(Real(0.3), Real(-9.81));
  const int saved = omp_get_max_threads();
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    const DensityErrors e = density_errors(s);
    const Index n = s.fluid.size();
    const Real* rho = s.fluid.rho.data();
    EXPECT_EQ(e.avg, deterministic_sum(n, [&](Index i) { return compression_error(rho[i], s.rho0); }) / n);
    EXPECT_EQ(e.abs, deterministic_sum(n, [&](Index i) { return std::abs(rho[i] - s.rho0) / s.rho0; }) / n);
    EXPECT_EQ(e.signed_, deterministic_sum(n, [&](Index i) { return (rho[i] - s.rho0) / s.rho0; }) / n);
    EXPECT_EQ(e.max, parallel_max(n, [&](Index i) { return compression_error(rho[i], s.rho0); }));
    EXPECT_GT(e.max, 0.0);
    const StepMetrics m = measure_state<2>(s, {}, e);
    EXPECT_EQ(m.splash_fraction, splash_fraction(s));
    EXPECT_NEAR(m.splash_fraction, 7.0 / double(n), 1e-12);
    EXPECT_EQ(m.kinetic_energy, kinetic_energy(s));
    EXPECT_EQ(m.potential_energy, potential_energy(s));
    EXPECT_EQ(m.v_max, double(max_speed(s)));
  }
  omp_set_num_threads(saved);
}

}  // namespace
}  // namespace sph
