// Solver invariants, one body run over every registered solver (DESIGN section 4).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "benchmarks/driver.hpp"
#include "common/setup.hpp"
#include "common/sph_passes.hpp"
#include "solvers/pcisph_base.hpp"
#include "solvers/registry.hpp"
#include "tests/test_helpers.hpp"

using namespace sph;

namespace {

std::vector<std::string> solver_names() {
  std::vector<std::string> n;
  for (auto& s : builtin_registry().all()) n.push_back(s.name);
  return n;
}

Scenario scenario_from(const Json& j) { return parse_scenario(j, "inline.json"); }

Json base_2d() {
  return Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "t", "dimension": 2,
    "container": {"min": [0, 0], "max": [0.4, 0.6]},
    "fluid": [{"min": [0, 0], "max": [0.4, 0.3]}],
    "spacing": 0.02,
    "physics": {"viscosity": 0.01},
    "time": {"end": 0.6, "dt_max": 0.001}
  })");
}



class EverySolver : public ::testing::TestWithParam<std::string> {};

}  // namespace

// A 2D tank of water at rest, at the default step bound, stays at rest: small speeds at the end
// and, for the iterative solvers, a mean density error within the solver's tolerance; for every
// solver below 2%. The walls carry the fluid's weight: the time-averaged wall force of the last
// fifth within 3% (after 1 s the fluid still settles: measured 0.1-2.4% off, dfsph's fastest
// particle at 0.053 m/s; the bundled tank's targets after 2 s are ValidateSolver's).
TEST_P(EverySolver, HydrostaticTankSettles) {
  Json j = base_2d();
  j["time"].erase("dt_max");
  j["time"]["end"] = 1.0;
  set_threads(2);
  RunSpec spec = prepare_run(scenario_from(j), GetParam(), 2);
  const Json r = run_simulation(spec);
  ASSERT_EQ(r["status"], "ok") << r.dump().substr(0, 400);
  const Json& s = r["series"];
  const size_t n = s["t"].size();
  ASSERT_GT(n, 10u);
  const double H = 0.3, g = 9.81;
  const double v_free = std::sqrt(2 * g * H);
  // The last tenth of the run.
  double vmax = 0, err = 0;
  size_t cnt = 0;
  for (size_t k = n - n / 10; k < n; ++k, ++cnt) {
    vmax = std::max(vmax, s["v_max"][k].get<double>());
    err += s["density_error_avg"][k].get<double>();
  }
  err /= double(cnt);
  EXPECT_LT(vmax, 0.05 * v_free) << GetParam();
  EXPECT_LT(err, 0.02) << GetParam();
  const double weight = r["summary"]["fluid_weight"].get<double>();
  EXPECT_NEAR(-r["summary"]["tail"]["wall_force_mean"][0][1].get<double>(), weight, 0.03 * weight) << GetParam();
  if (GetParam() != "wcsph") {
    const double tol = r["run"]["parameters"]["max_density_error"].get<double>();
    EXPECT_LE(err, tol) << GetParam();
  }
}

// A tank at rest holds its pressure from step to step, not only on average: the container's force
// from the fluid along g, step by step over the last half of 1.5 s, varies about the weight by at
// most 15% (rms, each step weighted by its dt). Measured on this 15-row tank (normalised
// gradient, release build): wcsph 0.2%, iisph 8.1%, dfsph 7.1%, pcisph 10.3%, pcisph_splash
// 9.0%; DFSPH unrelaxed (omega 1, Bender & Koschier's) read 19.3% with the standard gradient,
// swinging between 0.45 and 1.79 of the weight (docs/physics_notes.md).
TEST_P(EverySolver, TankAtRestHoldsItsPressureFromStepToStep) {
  Json j = base_2d();
  j["time"].erase("dt_max");
  j["time"]["end"] = 1.5;
  set_threads(2);
  const Json r = run_simulation(prepare_run(scenario_from(j), GetParam(), 2));
  ASSERT_EQ(r["status"], "ok") << GetParam();
  const Json& s = r["series"];
  const size_t n = s["t"].size();
  const double weight = r["summary"]["fluid_weight"].get<double>();
  const double t_half = 0.5 * s["t"][n - 1].get<double>();
  // Time averages, each step weighted by its dt: the momentum balance holds for those, not for
  // the plain mean over steps (steps are not equally long; physics_notes.md, the wall force).
  double sum = 0, sq = 0, time = 0;
  size_t cnt = 0;
  for (size_t k = 0; k < n; ++k) {
    if (s["t"][k].get<double>() < t_half) continue;
    const double f = -s["wall_force"][k][0][1].get<double>() / weight, dt = s["dt"][k].get<double>();
    sum += dt * f;
    sq += dt * f * f;
    time += dt;
    ++cnt;
  }
  ASSERT_GT(cnt, 50u);
  const double mean = sum / time, rms = std::sqrt(std::max(0.0, sq / time - mean * mean));
  // The mean only within 5%: this small tank still sloshes slowly at 1.5 s, so a half-run window
  // does not carry the weight exactly (measured with the normalised gradient, release / ASan
  // build: pcisph_splash 1.024 / 0.963, iisph 1.009 / 1.018, the others within 1.2%); the momentum
  // balance itself is ValidateSolver.HydrostaticTankAtRest's (2 s, every step, within 1%).
  EXPECT_NEAR(mean, 1.0, 0.05) << GetParam();
  EXPECT_LT(rms, 0.15) << GetParam() << ": the force on the floor swings from step to step";
}

// A lone particle far from the walls has no pressure and falls exactly as symplectic Euler
// predicts: v_n = -g n dt, y_n = y0 - g dt^2 n (n + 1) / 2.
TEST_P(EverySolver, LoneParticleFallsBallistically) {
  Json j = base_2d();
  j["container"] = {{"min", {-5, -5}}, {"max", {5, 5}}};
  j["fluid"] = Json::array({Json{{"min", {0, 0}}, {"max", {0.02, 0.02}}}});
  j["time"] = {{"end", 0.2}, {"dt", 0.001}};
  j["physics"]["viscosity"] = 0.0;
  if (GetParam() == "wcsph") j["solver"] = {{"wcsph", {{"c", 20.0}}}};
  const Scenario sc = scenario_from(j);
  State<2> s = build_state<2>(sc);
  ASSERT_EQ(s.fluid.size(), 1);
  auto solver = test_util::make_solver<2>(GetParam(), sc, s);
  const TimeStepRule rule = time_rule(sc);
  const Vec<2> x0 = s.fluid.x[0];
  const int steps = 200;
  for (int k = 0; k < steps; ++k) ASSERT_FALSE(solver->step(s, rule, nullptr).diverged);
  const double dt = 0.001, g = 9.81;
  const double y = double(x0[1]) - g * dt * dt * steps * (steps + 1) / 2.0;
  EXPECT_NEAR(s.fluid.v[0][1], -g * dt * steps, 1e-4);
  EXPECT_NEAR(s.fluid.x[0][1], y, 1e-5);
  EXPECT_EQ(s.fluid.x[0][0], x0[0]);
  EXPECT_EQ(s.fluid.p[0], 0.0f);
}

// Without gravity and away from walls, internal forces are pairwise antisymmetric, so the total
// momentum stays what it was to round-off.
TEST_P(EverySolver, MomentumConservedWithoutGravityAndWalls) {
  Json j = base_2d();
  j["container"] = {{"min", {-3, -3}}, {"max", {3, 3}}};
  j["fluid"] = Json::array({Json{{"min", {-0.2, -0.2}}, {"max", {0.2, 0.2}}, {"velocity", {0.3, -0.1}}}});
  j["jitter"] = 0.05;  // 0.2 puts pairs 0.6 dx apart: 28% local compression, see the note on issue 3
  j["seed"] = 7;
  j["physics"] = {{"gravity", {0, 0}}, {"viscosity", 0.01}};
  j["time"] = {{"end", 0.05}, {"dt", 0.0005}};
  if (GetParam() == "wcsph") j["solver"] = {{"wcsph", {{"c", 20.0}}}};
  const Scenario sc = scenario_from(j);
  State<2> s = build_state<2>(sc);
  // Random velocities on top of the drift, so that pressure and viscosity both act.
  for (Index i = 0; i < s.fluid.size(); ++i)
    s.fluid.v[i] += Vec<2>(Real(0.2 * std::sin(1.7 * i)), Real(0.2 * std::cos(2.3 * i)));
  auto momentum = [&] {
    Eigen::Vector2d P = Eigen::Vector2d::Zero();
    double scale = 0;
    for (Index i = 0; i < s.fluid.size(); ++i) {
      P += s.mass * s.fluid.v[i].cast<double>();
      scale += s.mass * s.fluid.v[i].norm();
    }
    return std::make_pair(P, scale);
  };
  auto [P0, scale] = momentum();
  auto solver = test_util::make_solver<2>(GetParam(), sc, s);
  const TimeStepRule rule = time_rule(sc);
  double pmax = 0;
  for (int k = 0; k < 100; ++k) {
    const StepResult r = solver->step(s, rule, nullptr);
    ASSERT_FALSE(r.diverged) << "step " << k << ": " << r.reason << ", iterations " << r.pressure.iterations;
    pmax = std::max(pmax, double(*std::max_element(s.fluid.p.begin(), s.fluid.p.end())));
  }
  EXPECT_EQ(s.fb.total(), 0u) << "the fluid must stay away from the walls";
  auto [P1, scale1] = momentum();
  (void)scale1;
  // Float round-off: each step adds ~1e-7 relative per particle force; 100 steps, random signs.
  EXPECT_LT((P1 - P0).norm(), 1e-5 * scale) << GetParam() << " dP " << (P1 - P0).transpose();
  EXPECT_GT(pmax, 0.0) << "the test must exercise the pressure forces";
}

// The PCISPH family: iterations within [min_iterations, max_iterations], and the solver's
// residual within tolerance whenever it stopped before max_iterations.
TEST_P(EverySolver, IterationsWithinBoundsAndErrorWithinTolerance) {
  Json j = base_2d();
  j["fluid"] = Json::array({Json{{"min", {0, 0}}, {"max", {0.15, 0.3}}}});
  j["time"] = {{"end", 0.3}, {"dt_max", 0.002}};
  if (GetParam() != "wcsph")
    j["solver"] = {{GetParam(), {{"min_iterations", 2}, {"max_iterations", 40}, {"max_density_error", 0.005}}}};
  set_threads(2);
  RunSpec spec = prepare_run(scenario_from(j), GetParam(), 2);
  const Json r = run_simulation(spec);
  const Json& s = r["series"];
  ASSERT_GT(s["t"].size(), 10u);
  if (GetParam() == "wcsph") {
    for (auto& it : s["iterations"]) EXPECT_EQ(it.get<int>(), 0);
    return;
  }
  int below_max = 0;
  for (size_t k = 0; k < s["t"].size(); ++k) {
    const int it = s["iterations"][k].get<int>();
    EXPECT_GE(it, 2);
    EXPECT_LE(it, 40);
    if (it < 40) {
      ++below_max;
      EXPECT_LE(s["solver_error"][k].get<double>(), 0.005);
    }
  }
  EXPECT_GT(below_max, 0);
  EXPECT_EQ(r["summary"]["max_iterations_hit"].get<int>(), [&] {
    int c = 0;
    for (size_t k = 0; k < s["t"].size(); ++k)
      c += s["iterations"][k].get<int>() == 40 && s["solver_error"][k].get<double>() > 0.005;
    return c;
  }());
}

INSTANTIATE_TEST_SUITE_P(Registered, EverySolver, ::testing::ValuesIn(solver_names()),
                         [](const auto& info) { return info.param; });

// pcisph_splash with error_term = density is classic PCISPH, bit for bit.
TEST(PcisphSplash, DensityTermReproducesClassicBitForBit) {
  Json j = base_2d();
  j["fluid"] = Json::array({Json{{"min", {0, 0}}, {"max", {0.15, 0.3}}}});
  j["time"] = {{"end", 0.15}};
  j["solver"] = {{"pcisph_splash", {{"error_term", "density"}}}, {"pcisph", Json::object()}};
  const Scenario sc = scenario_from(j);
  State<2> a = build_state<2>(sc), b = build_state<2>(sc);
  auto classic = test_util::make_solver<2>("pcisph", sc, a);
  auto splash = test_util::make_solver<2>("pcisph_splash", sc, b);
  const TimeStepRule rule = time_rule(sc);
  for (int k = 0; k < 150; ++k) {
    const StepResult ra = classic->step(a, rule, nullptr);
    const StepResult rb = splash->step(b, rule, nullptr);
    ASSERT_EQ(ra.pressure.iterations, rb.pressure.iterations) << "step " << k;
    ASSERT_EQ(ra.dt, rb.dt);
  }
  ASSERT_EQ(a.fluid.size(), b.fluid.size());
  for (Index i = 0; i < a.fluid.size(); ++i) {
    ASSERT_EQ(a.fluid.x[i], b.fluid.x[i]) << i;
    ASSERT_EQ(a.fluid.v[i], b.fluid.v[i]) << i;
    ASSERT_EQ(a.fluid.p[i], b.fluid.p[i]) << i;
  }
}

// The max term never gives a smaller error than either branch, and the recorded fraction of
// particles whose error came from e_div is a fraction.
TEST(PcisphSplash, MaxTermRecordsBranchFraction) {
  Json j = base_2d();
  j["fluid"] = Json::array({Json{{"min", {0, 0.1}}, {"max", {0.2, 0.3}}, {"velocity", {0, -1}}}});
  j["time"] = {{"end", 0.1}};
  set_threads(2);
  RunSpec spec = prepare_run(scenario_from(j), "pcisph_splash", 2);
  const Json r = run_simulation(spec);
  ASSERT_TRUE(r["series"].contains("divergence_fraction"));
  double sum = 0;
  for (auto& f : r["series"]["divergence_fraction"]) {
    EXPECT_GE(f.get<double>(), 0.0);
    EXPECT_LE(f.get<double>(), 1.0);
    sum += f.get<double>();
  }
  EXPECT_GT(sum, 0.0) << "a falling block compresses on impact: e_div must win somewhere";
}

// The density pass's divergence term [NLL24 eq. 18] for a linear velocity field v = A x in a
// 3D block against the walls: equal to a brute-force sum over every fluid and boundary particle
// within h (v_b = 0), and, at an interior particle, to the continuity equation's
// d rho / dt = -rho0 tr(A) (to the lattice sums' accuracy). Its density is compute_density's to rounding.
TEST(DensityPass, DivergenceOfALinearFieldMatchesBruteForceAndContinuity) {
  const Json j = Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "t", "dimension": 3,
    "container": {"min": [0, 0, 0], "max": [0.3, 0.3, 0.3]},
    "fluid": [{"min": [0, 0, 0], "max": [0.3, 0.2, 0.3]}],
    "spacing": 0.02, "time": {"end": 0.1}
  })");
  for (const char* kernel : {"cubic_spline", "wendland_c2"}) {
    Json jk = j;
    jk["physics"] = {{"kernel", kernel}};
    State<3> s = build_state<3>(scenario_from(jk));
    s.update_neighbours();
    Eigen::Matrix3f A;
    A << 0.3f, 0.05f, -0.02f, 0.01f, -0.1f, 0.04f, -0.03f, 0.02f, 0.2f;
    const Index n = s.fluid.size();
    const size_t count = static_cast<size_t>(n);
    std::vector<Vec<3>> v(count);
    for (Index i = 0; i < n; ++i) v[size_t(i)] = A * s.fluid.x[i];
    std::vector<Real> rho(count), div(count), rho_plain(count);
    compute_density_and_divergence(s, s.fluid.x.data(), v.data(), rho.data(), div.data());
    compute_density(s, s.fluid.x.data(), rho_plain.data());
    // The same sum; not bit for bit (g++ contracts multiply-adds differently in each mode).
    for (size_t i = 0; i < count; ++i) ASSERT_NEAR(rho[i], rho_plain[i], 1e-6 * rho_plain[i]) << kernel << " " << i;
    // The most interior particle (farthest from the block's faces) and one at the floor.
    const Vec<3> centre(0.15f, 0.1f, 0.15f);
    Index inner = 0, floor = 0;
    for (Index i = 0; i < n; ++i) {
      if ((s.fluid.x[i] - centre).norm() < (s.fluid.x[inner] - centre).norm()) inner = i;
      if ((s.fluid.x[i] - Vec<3>(0.15f, 0, 0.15f)).norm() < (s.fluid.x[floor] - Vec<3>(0.15f, 0, 0.15f)).norm()) floor = i;
    }
    // The project's oracle, BruteForceSearch, over the fluid and over the boundary.
    BruteForceSearch<3> fluid_oracle(s.h), wall_oracle(s.h);
    fluid_oracle.build(s.fluid.x.data(), n);
    wall_oracle.build(s.boundary.x.data(), s.boundary.size());
    for (Index i : {inner, floor}) {
      const Vec<3> xi = s.fluid.x[i];
      NeighbourList near, walls;
      fluid_oracle.query(&xi, 1, false, near);
      wall_oracle.query(&xi, 1, false, walls);
      double brute = 0;
      for (Index k : near.row(0)) {
        const Vec<3> xij = xi - s.fluid.x[k];
        brute += double(s.mass) * (v[size_t(i)] - v[size_t(k)]).cast<double>().dot(s.kernel.gradW(xij, xij.norm()).cast<double>());
      }
      for (Index b : walls.row(0)) {
        const Vec<3> xib = xi - s.boundary.x[b];
        brute += double(s.boundary.psi[b]) * v[size_t(i)].cast<double>().dot(s.kernel.gradW(xib, xib.norm()).cast<double>());
      }
      EXPECT_NEAR(div[size_t(i)], brute, 1e-4 * std::abs(brute) + 1e-3) << kernel << " particle " << i;
    }
    const double continuity = -double(s.rho0) * double(A.trace());
    // The lattice's sum of x_ij (x) gradW_ij at h = 2 dx is not exactly -(rho0/m) I: measured
    // +2.0% (cubic spline) and -5.0% (Wendland C2) here. 6% still fails a wrong sign, a lost
    // factor or a dropped term (each off by 100% or more); the brute force above is the exact check.
    EXPECT_NEAR(div[size_t(inner)], continuity, 0.06 * std::abs(continuity)) << kernel << " " << div[size_t(inner)];
    ASSERT_GT(s.fb.count(floor), 0) << "the floor particle must see the wall";
  }
}

TEST(Pcisph, DeltaFromPrototype) {
  // delta = 1 / (beta sum), beta = 2 (dt m / rho0)^2: halving dt quadruples delta.
  const double g = 1.234e9, m = 0.1, rho0 = 1000;
  EXPECT_NEAR(pcisph_delta(g, 0.0005, m, rho0) / pcisph_delta(g, 0.001, m, rho0), 4.0, 1e-9);
  EXPECT_NEAR(pcisph_delta(g, 0.001, m, rho0), 1.0 / (2 * std::pow(0.001 * m / rho0, 2) * g), 1e-3);
}

// The implicit solvers' diagonal [IISPH a_ii, DFSPH alpha]: the density rate that one particle's
// unit pr = p/rho^2 causes at itself through the shared pressure force (walls mirrored) equals
// -D_i, computed as the product of the two passes (pressure_force, density_rate_at) and
// compared with pressure_diagonal's closed form, at an interior, a wall and a surface particle.
template <int D>
void check_diagonal(const Json& j) {
  State<D> s = build_state<D>(scenario_from(j));
  s.update_neighbours();
  StepGradients<D> grad;
  compute_density_and_gradients(s, grad);
  const Index n = s.fluid.size();
  const size_t count = static_cast<size_t>(n);
  std::vector<Real> diag(count), pr(count, Real(0));
  std::vector<Vec<D>> a(count);
  pressure_diagonal(s, grad, diag.data());
  // Interior: the most neighbours; wall: the most boundary neighbours; surface: the fewest.
  Index inner = 0, wall = 0, top = 0;
  for (Index i = 0; i < n; ++i) {
    if (s.ff.count(i) + s.fb.count(i) > s.ff.count(inner) + s.fb.count(inner) && s.fb.count(i) == 0) inner = i;
    if (s.fb.count(i) > s.fb.count(wall)) wall = i;
    if (s.ff.count(i) + s.fb.count(i) < s.ff.count(top) + s.fb.count(top)) top = i;
  }
  ASSERT_GT(s.fb.count(wall), 0);
  for (Index i : {inner, wall, top}) {
    std::fill(pr.begin(), pr.end(), Real(0));
    pr[size_t(i)] = 1;
    pressure_force(s, grad, pr.data(), a.data(), [](Index) {});
    const double product = density_rate_at(s, grad, a.data(), i);
    EXPECT_NEAR(-product, diag[size_t(i)], 1e-4 * diag[size_t(i)]) << "D=" << D << " particle " << i;
    EXPECT_GT(diag[size_t(i)], 0.0);
  }
  // The rate of a linear field u = A x is the kernel-evaluating divergence pass's, to rounding.
  std::vector<Vec<D>> u(count);
  for (Index i = 0; i < n; ++i) u[size_t(i)] = Real(0.3) * s.fluid.x[i] + Real(0.1) * Vec<D>::Ones() * s.fluid.x[i][0];
  std::vector<Real> rho(count), div(count);
  compute_density_and_divergence(s, s.fluid.x.data(), u.data(), rho.data(), div.data());
  for (Index i = 0; i < n; ++i)
    ASSERT_NEAR(density_rate_at(s, grad, u.data(), i), div[size_t(i)], 1e-4 * std::abs(div[size_t(i)]) + 1e-3) << i;
}

TEST(ImplicitPasses, DiagonalIsTheProductOfForceAndRate) {
  Json j2 = base_2d();
  check_diagonal<2>(j2);
  const Json j3 = Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "t", "dimension": 3,
    "container": {"min": [0, 0, 0], "max": [0.24, 0.3, 0.24]},
    "fluid": [{"min": [0, 0, 0], "max": [0.24, 0.16, 0.24]}],
    "spacing": 0.02, "time": {"end": 0.1}
  })");
  check_diagonal<3>(j3);
}

// IISPH's relaxed Jacobi solves the step's pressure equation: on a block falling onto the
// floor, a tolerance far below the default takes more iterations and meets it; the residual of
// the last iteration is what the report says, and p >= 0.
TEST(Iisph, JacobiConvergesToATightTolerance) {
  Json j = base_2d();
  j["fluid"] = Json::array({Json{{"min", {0, 0}}, {"max", {0.2, 0.3}}, {"velocity", {0, -1}}}});
  j["time"] = {{"end", 0.02}, {"dt", 0.001}};
  const Scenario loose = scenario_from(j);
  j["solver"] = {{"iisph", {{"max_density_error", 1e-5}, {"max_iterations", 2000}}}};
  const Scenario tight = scenario_from(j);
  State<2> a = build_state<2>(loose), b = build_state<2>(tight);
  auto sa = test_util::make_solver<2>("iisph", loose, a);
  auto sb = test_util::make_solver<2>("iisph", tight, b);
  const TimeStepRule rule = time_rule(loose);
  int more = 0;
  for (int k = 0; k < 20; ++k) {
    const StepResult ra = sa->step(a, rule, nullptr);
    const StepResult rb = sb->step(b, rule, nullptr);
    ASSERT_FALSE(rb.pressure.max_iterations_hit) << "step " << k;
    EXPECT_LE(rb.pressure.solver_error, 1e-5);
    EXPECT_LE(ra.pressure.solver_error, 1e-3);
    more += rb.pressure.iterations > ra.pressure.iterations;
    for (Real p : b.fluid.p) ASSERT_GE(p, 0.0f);
  }
  EXPECT_GT(more, 10) << "the tight tolerance must bind";
}

// DFSPH: the divergence solve's iterations are within their bounds, its residual within its
// tolerance whenever it stopped before its maximum, and its counted stops equal those steps;
// switching it off (the ablation) records no divergence solve.
TEST(Dfsph, DivergenceSolveWithinBoundsAndSwitchable) {
  Json j = base_2d();
  j["fluid"] = Json::array({Json{{"min", {0, 0.1}}, {"max", {0.2, 0.3}}, {"velocity", {0, -1}}}});
  j["time"] = {{"end", 0.15}, {"dt_max", 0.002}};
  j["solver"] = {{"dfsph", {{"divergence_min_iterations", 2}, {"divergence_max_iterations", 6}, {"max_divergence_error", 0.0002}}}};
  set_threads(2);
  const Json r = run_simulation(prepare_run(scenario_from(j), "dfsph", 2));
  ASSERT_EQ(r["status"], "ok");
  const Json& s = r["series"];
  ASSERT_TRUE(s.contains("divergence_iterations"));
  int hits = 0, below = 0;
  for (size_t k = 0; k < s["t"].size(); ++k) {
    const int it = s["divergence_iterations"][k].get<int>();
    EXPECT_GE(it, 2);
    EXPECT_LE(it, 6);
    const bool hit = it == 6 && s["divergence_error"][k].get<double>() > 0.0002;
    hits += hit;
    if (!hit) {
      ++below;
      EXPECT_LE(s["divergence_error"][k].get<double>(), 0.0002);
    }
  }
  EXPECT_GT(below, 0);
  EXPECT_EQ(r["summary"]["divergence_max_iterations_hit"].get<int>(), hits);
  j["solver"] = {{"dfsph", {{"divergence_solve", "off"}}}};
  const Json off = run_simulation(prepare_run(scenario_from(j), "dfsph", 2));
  ASSERT_EQ(off["status"], "ok");
  EXPECT_FALSE(off["series"].contains("divergence_iterations"));
  EXPECT_FALSE(off["summary"].contains("divergence_iterations_avg"));
}

// stop_rule = max binds: every step of an iterative solver that stopped before max_iterations
// has its largest predicted compression within the tolerance (the solver's residual is then
// the largest), and the mean rule's steps need no more iterations than the max rule's.
TEST_P(EverySolver, MaxStopRuleBindsTheLargestCompression) {
  const SolverInfo* info = builtin_registry().find(GetParam());
  const bool iterative = std::any_of(info->params.begin(), info->params.end(), [](auto& p) { return p.name == "stop_rule"; });
  if (!iterative) GTEST_SKIP() << GetParam() << " has no stop rule";
  Json j = base_2d();
  j["fluid"] = Json::array({Json{{"min", {0, 0}}, {"max", {0.15, 0.3}}}});
  j["time"] = {{"end", 0.2}, {"dt_max", 0.002}};
  set_threads(2);
  double it_mean = 0, it_max = 0;
  for (const char* rule : {"mean", "max"}) {
    j["solver"] = {{GetParam(), {{"stop_rule", rule}, {"max_density_error", 0.002}, {"max_iterations", 200}}}};
    const Json r = run_simulation(prepare_run(scenario_from(j), GetParam(), 2));
    ASSERT_EQ(r["status"], "ok") << rule;
    const Json& s = r["series"];
    for (size_t k = 0; k < s["t"].size(); ++k)
      if (s["iterations"][k].get<int>() < 200) {
        EXPECT_LE(s["solver_error"][k].get<double>(), 0.002) << rule << " step " << k;
      }
    (std::string(rule) == "max" ? it_max : it_mean) = r["summary"]["iterations_avg"].get<double>();
  }
  EXPECT_GT(it_max, it_mean) << "the largest compression is a stricter rule than the mean";
}
