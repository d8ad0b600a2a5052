// The walls' pressure, the wall force and the pressure probe against the analytic hydrostatic
// field p = rho0 |g| (H - y) imposed on a tank's rest lattice (common/walls.hpp, metrics.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "common/metrics.hpp"
#include "common/setup.hpp"
#include "common/sph_passes.hpp"
#include "common/walls.hpp"
#include "solvers/solver.hpp"

using namespace sph;

namespace {

constexpr double rho0 = 1000, g = 9.81;

Json tank(int dim, double H, double dx, const std::string& walls) {
  Json j = dim == 2 ? Json::parse(R"({"schema": "sphbench.scenario/1", "name": "t", "dimension": 2,
      "container": {"min": [0, 0], "max": [0.4, 0.6]}, "fluid": [{"min": [0, 0], "max": [0.4, 0.3]}],
      "time": {"end": 0.1}})")
                    : Json::parse(R"({"schema": "sphbench.scenario/1", "name": "t", "dimension": 3,
      "container": {"min": [0, 0, 0], "max": [0.2, 0.4, 0.16]}, "fluid": [{"min": [0, 0, 0], "max": [0.2, 0.3, 0.16]}],
      "time": {"end": 0.1}})");
  j["fluid"][0]["max"][1] = H;
  j["spacing"] = dx;
  j["boundary"] = {{"pressure", walls}};
  return j;
}

// The state with the hydrostatic field imposed: rho = rho0, p = rho0 g (H - y), and the step's
// gradients; H is the fluid's surface (the top of its box).
template <int D>
State<D> hydrostatic_state(const Json& j, double H, StepGradients<D>& grad) {
  State<D> s = build_state<D>(parse_scenario(j, "inline.json"));
  s.update_neighbours();
  compute_density_and_gradients(s, grad);
  for (Index i = 0; i < s.fluid.size(); ++i) {
    s.fluid.rho[i] = s.rho0;
    s.fluid.p[i] = Real(rho0 * g * (H - s.fluid.x[i][1]));
  }
  return s;
}

template <int D>
std::vector<Real> pr_of(const State<D>& s) {
  std::vector<Real> pr(size_t(s.fluid.size()));
  for (Index i = 0; i < s.fluid.size(); ++i) pr[size_t(i)] = s.fluid.p[i] / (s.fluid.rho[i] * s.fluid.rho[i]);
  return pr;
}

// A wall particle's extrapolated pressure continues the hydrostatic field into the wall:
// rho0 g (H - y_b) at every wall particle below the surface by a support radius (above, the
// hydrostatic term is held at zero by design), to rounding.
template <int D>
void check_extrapolation() {
  const double H = 0.3, dx = 0.02;
  StepGradients<D> grad;
  State<D> s = hydrostatic_state<D>(tank(D, H, dx, "extrapolate"), H, grad);
  const std::vector<Real> pr = pr_of(s);
  WallPressureField<D> walls;
  walls.prepare(s);
  walls.update(s, pr.data(), s.fluid.rho.data(), true);
  int checked = 0;
  // Wetted: a fluid neighbour inside the support (the lists also hold pairs at exactly h,
  // where the kernel and its gradient vanish: such a wall particle takes part in no force).
  std::vector<bool> wet(size_t(s.boundary.size()), false);
  for (Index i = 0; i < s.fluid.size(); ++i)
    for (Index b : s.fb.row(i))
      if ((s.fluid.x[i] - s.boundary.x[size_t(b)]).norm() < Real(0.999) * s.h) wet[size_t(b)] = true;
  for (Index b = 0; b < s.boundary.size(); ++b) {
    const double y = s.boundary.x[size_t(b)][1];
    if (!wet[size_t(b)] || y > H - s.h) continue;
    EXPECT_NEAR(walls.pressure(s, b), rho0 * g * (H - y), 1e-4 * rho0 * g * H) << "D=" << D << " wall particle at y = " << y;
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

TEST(WallPressure, ExtrapolationContinuesTheHydrostaticField) {
  check_extrapolation<2>();
  check_extrapolation<3>();
}

// The kernel's gradient moment on the rest lattice, -sum_j x_j,0^2 (dW/dr / r)_j dx^D over the
// prototype's neighbours: 1 in the continuum; on the lattice at h = 2 dx (cubic spline) 1.0131
// in 2D and 1.0200 in 3D. The discrete pressure gradient of a linear field is this factor times
// the field's: an imposed hydrostatic field pushes on the walls by this factor times the weight
// (and the fluid settles where its discrete gradient balances gravity, at 1/c of it).
template <int D>
double gradient_moment(const Kernel<D>& K, double dx) {
  double c = 0;
  for (auto& xj : prototype_neighbours<D>(Real(dx), K.h)) {
    const Real r = xj.norm();
    c -= double(xj[0]) * double(xj[0]) * double(K.dW_over_r(r)) * std::pow(dx, D);
  }
  return c;
}

// The fluid's force on the container of a tank carrying the hydrostatic field: along gravity,
// the weight times the lattice's gradient moment (the same force the fluid's own pressure
// gradient exerts on it), nothing across it (the tank is symmetric), with the extrapolated
// walls; the mirror misses the body force's pressure between the first row and the wall.
template <int D>
void check_wall_force(double dx, double tolerance) {
  const double H = 0.3;
  StepGradients<D> grad;
  State<D> s = hydrostatic_state<D>(tank(D, H, dx, "extrapolate"), H, grad);
  WallPressureField<D> walls;
  walls.prepare(s);
  const std::vector<Real> pr = pr_of(s);
  const Real* pr_wall = walls.update(s, pr.data(), s.fluid.rho.data(), true);
  const std::vector<double> f = wall_force(s, grad, pr.data(), pr_wall);
  ASSERT_EQ(f.size(), size_t(D));
  const double c = gradient_moment<D>(s.kernel, dx);
  EXPECT_NEAR(c, D == 2 ? 1.0131 : 1.0200, 1e-4);
  const double weight = double(s.mass) * double(s.fluid.size()) * g;
  EXPECT_NEAR(-f[1], c * weight, tolerance * weight) << "D=" << D << " dx=" << dx;
  for (int d = 0; d < D; ++d) {
    if (d != 1) {
      EXPECT_NEAR(f[size_t(d)], 0.0, 1e-4 * weight) << "D=" << D << " axis " << d;
    }
  }
  // The mirror's wall force is short of the weight: its walls carry p_i, not p_i + rho g dy.
  const std::vector<double> mirror = wall_force(s, grad, pr.data(), nullptr);
  EXPECT_LT(-mirror[1], -f[1]) << "D=" << D;
}

TEST(WallForce, TankAtRestCarriesItsWeight) {
  check_wall_force<2>(0.02, 0.005);
  check_wall_force<2>(0.01, 0.005);
  check_wall_force<3>(0.02, 0.005);
  check_wall_force<3>(0.01, 0.005);
}

// The probe reads the field where it is: on the floor (the wall surface y = 0), inside the
// fluid, and nothing above the surface; its completeness is about 1 at the wetted wall and
// inside, 0 where dry.
template <int D>
void check_probe() {
  const double H = 0.3, dx = 0.02;
  StepGradients<D> grad;
  State<D> s = hydrostatic_state<D>(tank(D, H, dx, "extrapolate"), H, grad);
  Vec<D> x = s.container.min + Real(0.5) * (s.container.max - s.container.min);
  for (double y : {0.0, 0.1, 0.2}) {
    x[1] = Real(y);
    EXPECT_NEAR(probe_pressure(s, x), rho0 * g * (H - y), 2e-3 * rho0 * g * H) << "D=" << D << " y=" << y;
    EXPECT_NEAR(probe_completeness(s, x), 1.0, 0.05) << "D=" << D << " y=" << y;
  }
  x[1] = Real(H + 2.5 * dx);
  EXPECT_EQ(probe_pressure(s, x), 0.0) << "D=" << D;
  EXPECT_LT(probe_completeness(s, x), probe_completeness_min);
  // A corner of the floor and a side wall is wetted too.
  x = s.container.min;
  x[1] = Real(0.1);
  EXPECT_NEAR(probe_pressure(s, x), rho0 * g * (H - 0.1), 5e-3 * rho0 * g * H) << "D=" << D << " side wall";
}

TEST(Probe, ReadsTheHydrostaticFieldOnAWallAndInside) {
  check_probe<2>();
  check_probe<3>();
}

// Each obstacle is a body of its own: a box standing on the floor of a tank at rest takes the
// weight of the water above it, and the container the rest.
TEST(WallForce, ObstaclesAreBodiesOfTheirOwn) {
  Json j = tank(2, 0.3, 0.01, "extrapolate");
  j["obstacles"] = Json::array({{{"min", {0.15, 0.0}}, {"max", {0.25, 0.1}}}});
  StepGradients<2> grad;
  State<2> s = hydrostatic_state<2>(j, 0.3, grad);
  ASSERT_EQ(s.boundary.bodies, 2);
  WallPressureField<2> walls;
  walls.prepare(s);
  const std::vector<Real> pr = pr_of(s);
  const std::vector<double> f = wall_force(s, grad, pr.data(), walls.update(s, pr.data(), s.fluid.rho.data(), true));
  ASSERT_EQ(f.size(), 4u);
  const double weight = double(s.mass) * double(s.fluid.size()) * g;
  // The box's top carries the column above it: rho0 g (H - 0.1) over its 0.1 m width.
  EXPECT_NEAR(-f[3], rho0 * g * 0.2 * 0.1, 0.05 * rho0 * g * 0.2 * 0.1);
  EXPECT_NEAR(f[2], 0.0, 1e-3 * weight);  // pushed equally from both sides
  EXPECT_NEAR(-(f[1] + f[3]), gradient_moment<2>(s.kernel, 0.01) * weight, 0.005 * weight);
}

}  // namespace

// A named sensor (measure.sensors) on a side wall reads the imposed hydrostatic field there,
// as a point and averaged over a face (a linear field's mean over a face centred on the sensor
// is its value at the centre); a sensor above the surface reads 0, one straddling the surface
// averages the wet part with the dry (0) part: above 0, below the field at the face's lowest
// point (the largest value on the face).
template <int D>
void check_sensor() {
  const double H = 0.3, dx = 0.02;
  StepGradients<D> grad;
  Json j = tank(D, H, dx, "extrapolate");
  const double xmax = j["container"]["max"][0].get<double>();
  std::vector<double> at(static_cast<size_t>(D), 0.0);
  at[0] = xmax;
  at[1] = 0.1;
  if (D == 3) at[2] = 0.08;
  j["measure"] = {{"sensors", Json::array({{{"name", "side"}, {"at", at}, {"size", 0.05}}})}};
  const Scenario sc = parse_scenario(j, "inline.json");
  ASSERT_EQ(sc.sensors.size(), 1u);
  EXPECT_EQ(sc.sensors[0].face_axis, 0) << "D=" << D << ": the sensor lies on the wall x = max";
  State<D> s = hydrostatic_state<D>(j, H, grad);
  SensorPoint<D> p;
  for (int d = 0; d < D; ++d) p.at[d] = Real(at[size_t(d)]);
  const double want = rho0 * g * (H - 0.1);
  EXPECT_NEAR(sensor_pressure(s, p), want, 5e-3 * rho0 * g * H) << "D=" << D << " point";
  p.size = 0.05;
  p.face_axis = 0;
  EXPECT_NEAR(sensor_pressure(s, p), want, 5e-3 * rho0 * g * H) << "D=" << D << " face";
  p.at[1] = Real(H + 3 * dx);
  EXPECT_EQ(sensor_pressure(s, p), 0.0) << "D=" << D << " dry";
  // Straddling the surface: the face's upper part is dry.
  p.at[1] = Real(H - 0.5 * dx);
  p.size = 0.1;
  const double straddling = sensor_pressure(s, p);
  EXPECT_LT(straddling, 0.9 * rho0 * g * (H - (double(p.at[1]) - 0.05))) << "D=" << D;
  EXPECT_GT(straddling, 0.0) << "D=" << D;
}

TEST(Sensor, ReadsTheHydrostaticFieldOnAWallAsAPointAndOverAFace) {
  check_sensor<2>();
  check_sensor<3>();
}

// A gauge's foot on the floor of the tank above, at x (and 0.05 m across in 3D).
template <int D>
Vec<D> floor_foot(const State<D>& s, double x) {
  Vec<D> foot = s.container.min;
  foot[0] = Real(x);
  if (D == 3) foot[2] = Real(0.05);
  return foot;
}

// A gauge's height in a tank at rest is the surface H (the top of the fluid box: the rest
// lattice's top row lies dx/2 below it) within a quarter of a spacing, at any foot on the floor,
// at two resolutions; a gauge over a dry part of the floor reads 0, and a tank full to the lid
// reads the line's whole length.
template <int D>
void check_gauge(double dx) {
  const double H = 0.3;
  StepGradients<D> grad;
  Json j = tank(D, H, dx, "extrapolate");
  State<D> s = hydrostatic_state<D>(j, H, grad);
  for (double x : {0.0, 0.13, 0.2}) {
    const Vec<D> foot = floor_foot(s, x);
    EXPECT_NEAR(gauge_height(s, foot), H, 0.25 * dx) << "D=" << D << " dx=" << dx << " foot x=" << x;
  }
  // Half the floor dry: the fluid fills x < 0.2 only.
  Json half = j;
  half["fluid"][0]["max"][0] = 0.2;
  State<D> sh = hydrostatic_state<D>(half, H, grad);
  Vec<D> foot = sh.container.min;
  foot[0] = Real(0.35);
  EXPECT_EQ(gauge_height(sh, foot), 0.0) << "D=" << D << " dry floor";
  foot[0] = Real(0.1);
  EXPECT_NEAR(gauge_height(sh, foot), H, 0.25 * dx) << "D=" << D << " wet half";
  // Full to the lid.
  Json full = j;
  full["fluid"][0]["max"][1] = full["container"]["max"][1];
  const double lid = full["container"]["max"][1].get<double>();
  State<D> sf = hydrostatic_state<D>(full, lid, grad);
  foot = sf.container.min;
  foot[0] = Real(0.1);
  EXPECT_NEAR(gauge_height(sf, foot), lid, 0.25 * dx) << "D=" << D << " full";
}

TEST(Gauge, ReadsTheSurfaceOfATankAtRest) {
  check_gauge<2>(0.02);
  check_gauge<2>(0.01);
  check_gauge<3>(0.02);
}

// The interior density measure (interior_density_error) leaves out the first row below the free
// surface and nothing else: in a tank at rest on its lattice, the interior is every particle but
// the top row, beside the walls too; its error is the interior particles' own mean.
template <int D>
void check_interior(double dx) {
  const double H = 0.3;
  StepGradients<D> grad;
  State<D> s = hydrostatic_state<D>(tank(D, H, dx, "extrapolate"), H, grad);
  compute_density(s, s.fluid.x.data(), s.fluid.rho.data());
  Index top = 0;
  for (Index i = 0; i < s.fluid.size(); ++i) top += double(s.fluid.x[i][1]) > H - dx ? 1 : 0;
  const InteriorError e = interior_density_error(s);
  EXPECT_NEAR(e.fraction, 1.0 - double(top) / double(s.fluid.size()), 1e-12) << "D=" << D << " dx=" << dx;
  double all = 0;
  for (Index i = 0; i < s.fluid.size(); ++i) all += std::abs(double(s.fluid.rho[i]) - rho0) / rho0;
  EXPECT_LT(e.error, all / double(s.fluid.size())) << "D=" << D << ": the surface row's deficit is left out";
  EXPECT_GE(e.error, 0.0);
}

TEST(Metrics, InteriorDensityErrorLeavesOutTheSurfaceRow) {
  check_interior<2>(0.02);
  check_interior<2>(0.01);
  check_interior<3>(0.02);
}

// The depth gauge (kind "depth"): the wetted length of the line. In a tank at rest it reads the
// surface H like the highest-point gauge; with a slab of water held above the tank's water (a
// jet passing over the gauge), the highest point reads the slab's top, the depth the water's
// depth plus the slab's thickness.
template <int D>
void check_gauge_depth(double dx) {
  const double H = 0.3;
  StepGradients<D> grad;
  Json j = tank(D, H, dx, "extrapolate");
  State<D> s = hydrostatic_state<D>(j, H, grad);
  const Vec<D> foot = floor_foot(s, 0.13);
  EXPECT_NEAR(gauge_depth(s, foot), H, 0.25 * dx) << "D=" << D << " dx=" << dx;
  Json jet = j;
  Json slab = jet["fluid"][0];
  slab["min"][1] = 0.34;
  slab["max"][1] = 0.38;
  jet["fluid"].push_back(slab);
  State<D> sj = hydrostatic_state<D>(jet, H, grad);
  EXPECT_NEAR(gauge_height(sj, foot), 0.38, 0.25 * dx) << "D=" << D << " the slab's top";
  EXPECT_NEAR(gauge_depth(sj, foot), H + 0.04, 0.5 * dx) << "D=" << D << " the water and the slab";
}

TEST(Gauge, DepthReadsTheWettedLength) {
  check_gauge_depth<2>(0.01);
  check_gauge_depth<3>(0.01);
}

// No-slip walls (boundary.slip): a tank's fluid moving as a whole at u along the floor has no
// viscous force among its own particles (v_ij = 0), so what viscosity does is the walls' term:
// free-slip, none at all; no-slip, it opposes the motion of the first row along the floor, vanishes beyond a
// support radius from every wall, and its reaction on the container (wall_viscous_force, solvers/) is the
// fluid's lost momentum, sum_i m (a_i - g), to rounding.
template <int D>
void check_no_slip() {
  const double H = 0.2, dx = 0.02, u = 0.5;
  for (const std::string slip : {"no_slip", "free_slip"}) {
    Json j = tank(D, H, dx, "extrapolate");
    j["boundary"]["slip"] = slip;
    j["physics"] = {{"viscosity", 1e-3}};
    StepGradients<D> grad;
    State<D> s = hydrostatic_state<D>(j, H, grad);
    ASSERT_EQ(s.no_slip, slip == "no_slip");
    for (Index i = 0; i < s.fluid.size(); ++i) {
      s.fluid.v[i] = Vec<D>::Zero();
      s.fluid.v[i][0] = Real(u);
    }
    std::vector<Vec<D>> a(size_t(s.fluid.size()));
    non_pressure_acceleration(s, grad, a.data());
    const std::vector<double> f = wall_viscous_force(s, grad);
    ASSERT_EQ(f.size(), size_t(D));
    std::vector<double> lost(D, 0.0);
    int near_floor = 0;
    for (Index i = 0; i < s.fluid.size(); ++i) {
      const Vec<D> visc = a[size_t(i)] - s.gravity;
      for (int d = 0; d < D; ++d) lost[size_t(d)] -= double(s.mass) * double(visc[d]);
      double to_wall = 1e30;
      for (int d = 0; d < D; ++d)
        if (d != 1) to_wall = std::min({to_wall, double(s.fluid.x[i][d] - s.container.min[d]), double(s.container.max[d] - s.fluid.x[i][d])});
      to_wall = std::min(to_wall, double(s.fluid.x[i][1] - s.container.min[1]));
      if (slip == "free_slip" || to_wall > double(s.h) + 1e-6) {
        EXPECT_EQ(visc.norm(), Real(0)) << slip << " D=" << D << " particle " << i;
      } else if (double(s.fluid.x[i][1]) < double(s.h - s.dx) && to_wall == double(s.fluid.x[i][1] - s.container.min[1]) &&
                 std::abs(double(s.fluid.x[i][0]) - 0.2) < 0.05) {
        EXPECT_LT(visc[0], Real(0)) << "D=" << D << " the floor drags particle " << i << " at y " << s.fluid.x[i][1];
        ++near_floor;
      }
    }
    if (slip == "no_slip") {
      EXPECT_GT(near_floor, 0) << "D=" << D;
      EXPECT_GT(f[0], 0.0) << "D=" << D << ": the fluid drags the container along";
    }
    const double scale = std::abs(lost[0]) + 1e-12;
    for (int d = 0; d < D; ++d) EXPECT_NEAR(f[size_t(d)], lost[size_t(d)], 1e-4 * scale) << slip << " D=" << D << " axis " << d;
  }
}

TEST(NoSlipWalls, DragTheFluidAlongTheFloorAndTakeItsMomentum) {
  check_no_slip<2>();
  check_no_slip<3>();
}

// physics.pressure_gradient = corrected (correction_matrices, Bonet & Lok 1999): L_i makes the
// discrete gradient of a linear field exact on any arrangement, walls included, wherever the
// support is complete; the standard gradient is off by the arrangement's moment error.
template <int D>
void check_gradient_correction(double jitter) {
  const double H = 0.3, dx = 0.02;
  Json j = tank(D, H, dx, "extrapolate");
  j["jitter"] = jitter;
  j["seed"] = 7;
  j["physics"] = {{"pressure_gradient", "corrected"}};
  StepGradients<D> grad;
  State<D> s = hydrostatic_state<D>(j, H, grad);
  ASSERT_EQ(s.pressure_gradient, PressureGradient::corrected);
  correction_matrices(s, grad);
  ASSERT_EQ(grad.L.size(), size_t(s.fluid.size()));
  Vec<D> slope = Vec<D>::Zero();
  for (int d = 0; d < D; ++d) slope[d] = Real(0.5 + d);  // f(x) = 1 + slope . x
  const auto f = [&](const Vec<D>& x) { return 1 + double(slope.dot(x)); };
  double worst_corrected = 0, worst_standard = 0;
  int checked = 0;
  for (Index i = 0; i < s.fluid.size(); ++i) {
    if (double(s.fluid.x[i][1]) > H - 1.5 * double(s.h)) continue;  // complete support only
    Vec<D> sum = Vec<D>::Zero();
    Index k = s.ff.offsets[i];
    for (Index jn : s.ff.row(i)) {
      const Vec<D> xij = s.fluid.x[i] - s.fluid.x[jn];
      sum += Real(double(s.mass / s.fluid.rho[jn]) * (f(s.fluid.x[jn]) - f(s.fluid.x[i]))) * grad.ff[size_t(k++)] * xij;
    }
    Index kb = s.fb.offsets[i];
    for (Index b : s.fb.row(i)) {
      const Vec<D> xib = s.fluid.x[i] - s.boundary.x[size_t(b)];
      sum += Real(double(s.boundary.volume[size_t(b)]) * (f(s.boundary.x[size_t(b)]) - f(s.fluid.x[i]))) * grad.fb[size_t(kb++)] * xib;
    }
    worst_standard = std::max(worst_standard, double((sum - slope).norm() / slope.norm()));
    worst_corrected = std::max(worst_corrected, double((grad.L[size_t(i)] * sum - slope).norm() / slope.norm()));
    ++checked;
  }
  EXPECT_GT(checked, 50);
  EXPECT_LT(worst_corrected, 1e-4) << "D=" << D << " jitter " << jitter;
  EXPECT_GT(worst_standard, 5e-3) << "D=" << D << " jitter " << jitter;  // what the correction removes
}

TEST(CorrectedGradient, IsExactForALinearFieldOnAnyArrangement) {
  check_gradient_correction<2>(0.0);
  check_gradient_correction<2>(0.1);
  check_gradient_correction<3>(0.1);
}

// On the rest lattice carrying the hydrostatic field, the corrected pressure acceleration
// balances gravity below the surface's support (the lattice's symmetry leaves no zeroth-moment
// term); the standard one pushes by the lattice's gradient moment (1.0131 in 2D). The rows
// next to the floor row take part of its correction (the pair mean), and the row on
// the floor keeps a residual: the walls' Akinci volumes are not the lattice's, so sum_b
// psi_b gradW_ib leaves a zeroth moment that the symmetric pressure term carries (2 p_i L_i Z_i)
// and L_i does not remove; there the correction only reduces the error (asserted: by 40% at least).
TEST(CorrectedGradient, HydrostaticFieldBalancesGravity) {
  const double H = 0.3, dx = 0.02;
  double floor_row[2] = {0, 0};
  for (const bool corrected : {false, true}) {
    Json j = tank(2, H, dx, "extrapolate");
    if (corrected) j["physics"] = {{"pressure_gradient", "corrected"}};
    StepGradients<2> grad;
    State<2> s = hydrostatic_state<2>(j, H, grad);
    if (corrected) correction_matrices(s, grad);
    WallPressureField<2> walls;
    walls.prepare(s);
    const std::vector<Real> pr = pr_of(s);
    const Real* pr_wall = walls.update(s, pr.data(), s.fluid.rho.data(), true);
    std::vector<Vec<2>> a(size_t(s.fluid.size()));
    pressure_force(s, grad, pr.data(), pr_wall, a.data(), [](Index) {});
    const double expect = corrected ? 1.0 : gradient_moment<2>(s.kernel, dx) * double(s.mass) / (rho0 * dx * dx);
    int checked = 0;
    for (Index i = 0; i < s.fluid.size(); ++i) {
      const double y = s.fluid.x[i][1], ay = double(a[size_t(i)][1]) / g;
      if (y > H - 1.5 * double(s.h)) continue;
      if (y < dx) {  // the row on the floor
        floor_row[corrected] = std::max(floor_row[corrected], std::abs(ay - 1));
        continue;
      }
      // The rows whose support reaches the floor row share its L_j through the pair mean.
      const double tolerance = corrected && y < 0.5 * dx + double(s.h) ? 5e-3 : 2e-3;
      EXPECT_NEAR(ay, expect, tolerance) << (corrected ? "corrected" : "standard") << " at " << s.fluid.x[i].transpose();
      ++checked;
    }
    EXPECT_GT(checked, 100);
  }
  EXPECT_GT(floor_row[0], 0.02);
  EXPECT_LT(floor_row[1], 0.6 * floor_row[0]);
}

// physics.pressure_gradient = normalised (normalisation_factors): l_i = d / tr(A_i), the
// isotropic part of L_i. On an arrangement whose moment matrix is isotropic (the square and cubic
// rest lattices: A_i = c I away from walls and the surface) it is L_i, so the discrete gradient
// of a linear field is exact there; on a jittered arrangement it keeps the pair gradients along
// x_ij. (Where A_i's smallest eigenvalue is at least 0.5 but its support is cut, as in the top
// row, l_i exceeds 1/c: 1.3-1.5 there, as L_i's normal component is about 2.)
template <int D>
void check_gradient_normalisation() {
  const double H = 0.3, dx = 0.02;
  Json j = tank(D, H, dx, "extrapolate");
  j["physics"] = {{"pressure_gradient", "normalised"}};
  StepGradients<D> grad;
  State<D> s = hydrostatic_state<D>(j, H, grad);
  ASSERT_EQ(s.pressure_gradient, PressureGradient::normalised);
  gradient_corrections(s, grad);
  ASSERT_TRUE(grad.L.empty());
  ASSERT_EQ(grad.l.size(), size_t(s.fluid.size()));
  Vec<D> slope = Vec<D>::Zero();
  for (int d = 0; d < D; ++d) slope[d] = Real(0.5 + d);  // f(x) = 1 + slope . x
  const auto f = [&](const Vec<D>& x) { return 1 + double(slope.dot(x)); };
  // A_i = c (m / (rho0 dx^d)) I on the lattice (V_j = m / rho0 here), so l_i is its inverse.
  const double c = gradient_moment<D>(s.kernel, dx) * double(s.mass) / (rho0 * std::pow(dx, D));
  double worst_normalised = 0, worst_standard = 0;
  int checked = 0;
  for (Index i = 0; i < s.fluid.size(); ++i) {
    const Vec<D>& xi = s.fluid.x[i];
    bool interior = double(xi[1]) > double(s.h) && double(xi[1]) < H - 1.5 * double(s.h);
    for (int d = 0; d < D; ++d)
      if (d != 1) interior = interior && double(xi[d] - s.container.min[d]) > double(s.h) && double(s.container.max[d] - xi[d]) > double(s.h);
    if (!interior) continue;
    EXPECT_NEAR(double(grad.l[size_t(i)]), 1.0 / c, 1e-4) << xi.transpose();
    Vec<D> sum = Vec<D>::Zero();
    Index k = s.ff.offsets[i];
    for (Index jn : s.ff.row(i)) {
      const Vec<D> xij = xi - s.fluid.x[jn];
      sum += Real(double(s.mass / s.fluid.rho[jn]) * (f(s.fluid.x[jn]) - f(xi))) * grad.ff[size_t(k++)] * xij;
    }
    worst_standard = std::max(worst_standard, double((sum - slope).norm() / slope.norm()));
    worst_normalised = std::max(worst_normalised, double((grad.l[size_t(i)] * sum - slope).norm() / slope.norm()));
    ++checked;
  }
  EXPECT_GT(checked, 20) << "D=" << D;
  EXPECT_LT(worst_normalised, 1e-4) << "D=" << D;
  EXPECT_GT(worst_standard, 1e-2) << "D=" << D;  // the lattice's moment error, 1.3% (2D) and 2.0% (3D)
}

TEST(NormalisedGradient, IsExactForALinearFieldOnAnIsotropicArrangement) {
  check_gradient_normalisation<2>();
  check_gradient_normalisation<3>();
}

// The normalised pressure force is a sum of pair forces along x_ij, equal and opposite: on a
// jittered tank with an arbitrary pressure field, the fluid pairs' share of the pressure forces
// has no net force and no net torque (the walls' share is their reaction, wall_force). The
// corrected gradient's pair forces carry (L_i + L_j) / 2 x_ij, off the line of centres: a torque.
TEST(NormalisedGradient, PairForcesConserveLinearAndAngularMomentum) {
  const double H = 0.3, dx = 0.02;
  double torque[2] = {0, 0}, scale[2] = {0, 0};
  for (const char* form : {"normalised", "corrected"}) {
    const int which = std::string(form) == "normalised" ? 0 : 1;
    Json j = tank(2, H, dx, "extrapolate");
    j["physics"] = {{"pressure_gradient", form}};
    j["jitter"] = 0.2;
    j["seed"] = 11;
    StepGradients<2> grad;
    State<2> s = hydrostatic_state<2>(j, H, grad);
    gradient_corrections(s, grad);
    std::vector<Real> pr(size_t(s.fluid.size()));
    for (Index i = 0; i < s.fluid.size(); ++i)  // any field: a hydrostatic part and a bump
      pr[size_t(i)] = Real((1000 * 9.81 * (H - s.fluid.x[i][1]) + 300 * std::sin(20 * s.fluid.x[i][0])) / (1000.0 * 1000.0));
    std::vector<Vec<2>> a(size_t(s.fluid.size()));
    // Walls at pr_b = 0: their share of a_i is then -l_i pr_i sum_b psi_b gradW_ib (L_i ... under
    // the corrected gradient), taken off below; what remains is the fluid pairs' share.
    std::vector<Real> pr_wall(size_t(s.boundary.size()), Real(0));
    pressure_force(s, grad, pr.data(), pr_wall.data(), a.data(), [](Index) {});
    double F[2] = {0, 0}, T = 0, mag = 0;
    for (Index i = 0; i < s.fluid.size(); ++i) {
      Vec<2> wall = pr[size_t(i)] * grad.boundary[size_t(i)];
      if (which == 0) wall = grad.l[size_t(i)] * wall;
      else wall = grad.L[size_t(i)] * wall;
      const Vec<2> fluid = a[size_t(i)] + wall;  // a = -m fluid - walls
      F[0] += double(fluid[0]);
      F[1] += double(fluid[1]);
      T += double(s.fluid.x[i][0]) * double(fluid[1]) - double(s.fluid.x[i][1]) * double(fluid[0]);
      mag += double(fluid.norm()) * double(s.fluid.x[i].norm());
    }
    EXPECT_NEAR(F[0], 0.0, 1e-5 * mag) << form;
    EXPECT_NEAR(F[1], 0.0, 1e-5 * mag) << form;
    torque[which] = std::abs(T);
    scale[which] = mag;
  }
  // Measured: 1.2e-9 (normalised, rounding) and 7.8e-5 (corrected) of the scale.
  EXPECT_LT(torque[0], 1e-7 * scale[0]) << "normalised: pair forces along the line of centres";
  EXPECT_GT(torque[1], 1e-5 * scale[1]) << "corrected: the anisotropic part turns them (what the check can see)";
}
