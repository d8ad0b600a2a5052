// Step rejection (Solver::step): which failed solves are repeated at half the step, which are
// kept, and that rejections do not compound from step to step. A scripted solver reports what
// a real one would (the predicted largest compression as a function of dt, a diverging or a
// slowly converging iteration), on a real state; the speed limit of position_divergence ends a
// run whose particles were thrown out.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "common/metrics.hpp"
#include "common/scenario.hpp"
#include "common/setup.hpp"
#include "solvers/solver.hpp"

using namespace sph;

namespace {

State<2> tank() {
  const Json j = Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "rejection", "dimension": 2,
    "container": {"min": [0, 0], "max": [0.4, 0.6]},
    "fluid": [{"min": [0, 0], "max": [0.4, 0.3]}],
    "spacing": 0.04,
    "time": {"end": 1}
  })");
  return build_state<2>(parse_scenario(j, "inline.json"));
}

// Reports what `script(dt, call, start)` says (start: the start-of-step state's largest
// compression) and applies no pressure force but `kick` on particle `kicked` (none: -1); records
// each solve's dt.
class ScriptedSolver final : public Solver<2> {
 public:
  using Script = std::function<PressureReport(Real, int, double)>;
  explicit ScriptedSolver(Script script) : m_script(std::move(script)) {}
  Json parameters() const override { return Json::object(); }
  std::string name() const override { return "scripted"; }
  std::vector<Real> solves;
  Index kicked = -1;
  Vec<2> kick = Vec<2>::Zero();

 protected:
  void solve_pressure(State<2>& s, Real dt, PressureReport& report) override {
    for (auto& a : m_a_pressure) a.setZero();
    if (kicked >= 0) m_a_pressure[size_t(kicked)] = kick;
    report = m_script(dt, int(solves.size()), density_errors(s).max);
    solves.push_back(dt);
  }

 private:
  Script m_script;
};

TimeStepRule rule() {
  TimeStepRule r;
  r.cfl = Real(0.25);
  r.dt_max = Real(0.004);
  r.max_rejections = 6;
  r.reject_compression = 0.05;
  r.adapt_iterations = false;  // rejection alone; IterationAdaptation turns it on
  return r;
}

PressureReport predicts(double compression, int iterations = 3) {
  PressureReport p;
  p.iterations = iterations;
  p.compression_max = compression;
  return p;
}

}  // namespace

// A step whose own motion carries the largest compression above the bound is repeated at half
// the step until it does not: here the step adds 30 * dt of compression to the state's.
TEST(StepRejection, StepThatAddsCompressionIsHalved) {
  State<2> s = tank();
  ScriptedSolver solver([&](Real dt, int, double start) { return predicts(start + 30.0 * double(dt)); });
  const StepResult r = solver.step(s, rule(), nullptr);
  // 0.004 (adds 0.12) -> 0.002 (0.06) -> 0.001 (0.03 <= 0.05 - start: start is tiny at rest).
  ASSERT_EQ(solver.solves.size(), 3u);
  EXPECT_FLOAT_EQ(solver.solves[0], Real(0.004));
  EXPECT_FLOAT_EQ(solver.solves[1], Real(0.002));
  EXPECT_FLOAT_EQ(solver.solves[2], Real(0.001));
  EXPECT_EQ(r.pressure.rejections, 2);
  EXPECT_EQ(r.pressure.rejected_iterations, 6);
  EXPECT_FLOAT_EQ(r.dt, Real(0.001));
  EXPECT_FLOAT_EQ(Real(solver.dt_cap()), Real(0.001));  // the next steps start from the accepted step
}

// A compression the state already has is not undone by a shorter step: the solve is kept. From
// a state within the bound, a step that carries the compression over it is halved.
TEST(StepRejection, CompressionTheStateHasIsKept) {
  const auto compressed = [] {
    State<2> s = tank();
    for (auto& x : s.fluid.x) x *= Real(0.97);  // about 6% compressed
    return s;
  };
  {
    State<2> s = compressed();
    double seen = 0;
    ScriptedSolver solver([&](Real, int, double start) {
      seen = start;
      return predicts(start + 0.005);  // the step adds 0.005
    });
    const StepResult res = solver.step(s, rule(), nullptr);
    ASSERT_GT(seen, 0.05);  // the state is over the bound: the excess exceeds what the step adds
    EXPECT_EQ(solver.solves.size(), 1u);
    EXPECT_EQ(res.pressure.rejections, 0);
    EXPECT_FLOAT_EQ(res.dt, Real(0.004));
  }
  double start = 0;
  {
    State<2> s = compressed();
    ScriptedSolver peek([&](Real, int, double st) {
      start = st;
      return predicts(0.0);
    });
    peek.step(s, rule(), nullptr);
  }
  for (double below : {0.001, -0.001}) {  // the state just within the bound, or just over it
    State<2> s = compressed();
    TimeStepRule r = rule();
    r.reject_compression = start + below;
    // The step adds 0.0016 at the first try, half of it at half the step.
    ScriptedSolver solver([&](Real dt, int, double st) { return predicts(st + 0.0016 * double(dt) / 0.004); });
    const StepResult res = solver.step(s, r, nullptr);
    EXPECT_EQ(res.pressure.rejections, below > 0 ? 1 : 0) << below;
  }
}

// A diverging iteration (its error grew up to max_iterations) is repeated; a slowly
// converging one that stops at max_iterations is kept.
TEST(StepRejection, DivergingIterationIsRepeatedSlowOneKept) {
  for (bool diverging : {true, false}) {
    State<2> s = tank();
    ScriptedSolver solver([&](Real, int call, double) {
      PressureReport p = predicts(0.0, 100);
      p.max_iterations_hit = call == 0;
      p.iteration_diverged = diverging && call == 0;
      return p;
    });
    const StepResult r = solver.step(s, rule(), nullptr);
    EXPECT_EQ(solver.solves.size(), diverging ? 2u : 1u) << diverging;
    EXPECT_EQ(r.pressure.rejections, diverging ? 1 : 0) << diverging;
    EXPECT_EQ(r.pressure.max_iterations_hit, !diverging) << diverging;
  }
}

// Rejections stop at max_rejections (the last try is kept), and no try of this step or of the
// next ones falls below the uncapped step over 2^max_rejections: a solve that fails at every
// dt does not drive dt to zero over the steps.
TEST(StepRejection, RejectionsDoNotCompound) {
  State<2> s = tank();
  ScriptedSolver solver([&](Real, int, double) {
    PressureReport p = predicts(0.0, 100);
    p.max_iterations_hit = p.iteration_diverged = true;
    return p;
  });
  TimeStepRule r = rule();
  double smallest = 1e30;
  for (int k = 0; k < 5; ++k) {
    const double free_dt = double(solver.uncapped_dt(s, r, s.gravity.norm()));
    const size_t before = solver.solves.size();
    const StepResult res = solver.step(s, r, nullptr);
    ASSERT_FALSE(res.diverged) << res.reason;
    // The first step halves six times; the next ones start at the cap it left, 2^-6 of the
    // uncapped step, and may not go below it.
    EXPECT_EQ(solver.solves.size() - before, k == 0 ? size_t(r.max_rejections) + 1 : 1u) << "step " << k;
    EXPECT_EQ(res.pressure.rejections, k == 0 ? r.max_rejections : 0);
    smallest = std::min(smallest, double(res.dt));
    EXPECT_GE(solver.dt_cap() * (1 + 1e-6), std::ldexp(free_dt, -r.max_rejections)) << "step " << k;
  }
  // Five steps of six halvings each would reach 2^-30 of dt_max if they compounded; each stops
  // at 2^-6 of it (the state barely moves: dt_max binds).
  EXPECT_NEAR(smallest, std::ldexp(double(r.dt_max), -r.max_rejections), 1e-9);
}

// The CFL step solves (v_max + a_max dt) dt = cfl dx: at rest it is sqrt(cfl dx / a_max)
// (Monaghan's force criterion's form), fast it tends to cfl dx / v_max, and it never lets the
// fastest particle move more than cfl dx under the largest acceleration.
TEST(TimeStep, CflStepSeesTheAcceleration) {
  const double cfl = 0.25, dx = 0.01, g = 9.81;
  EXPECT_NEAR(cfl_step(cfl, dx, 0.0, g), std::sqrt(cfl * dx / g), 1e-12);
  EXPECT_NEAR(cfl_step(cfl, dx, 100.0, g), cfl * dx / 100.0, 1e-4 * cfl * dx / 100.0);
  for (double v : {0.0, 0.1, 1.0, 10.0})
    for (double a : {0.0, 1.0, 9.81, 1000.0}) {
      if (v == 0 && a == 0) continue;
      const double dt = cfl_step(cfl, dx, v, a);
      EXPECT_NEAR((v + a * dt) * dt, cfl * dx, 1e-9 * cfl * dx) << v << " " << a;
    }
  EXPECT_TRUE(std::isinf(cfl_step(cfl, dx, 0.0, 0.0)));
}

// A tank at rest with a huge dt_max takes the step gravity and dx set, not dt_max.
TEST(TimeStep, FluidAtRestIsNotStepFreeOfGravity) {
  State<2> s = tank();
  ScriptedSolver solver([&](Real, int, double) { return predicts(0.0); });
  TimeStepRule r = rule();
  r.dt_max = Real(0.5);
  const StepResult res = solver.step(s, r, nullptr);
  const double expected = std::sqrt(double(r.cfl) * double(s.dx) / 9.81);
  EXPECT_NEAR(double(res.dt), expected, 1e-5 * expected);
  EXPECT_LT(double(res.dt), 0.1 * double(r.dt_max));
}

// Iteration adaptation: above iterations_high the next step is 0.9 of this one, below
// iterations_low it grows by 1.1 up to the CFL step, in between it is held; the carried cap
// never goes below min_step_fraction of the uncapped step.
TEST(TimeStep, IterationAdaptation) {
  State<2> s = tank();
  s.gravity.setZero();  // the scripted solver applies no pressure: without gravity nothing moves
  int iterations = 3;
  ScriptedSolver solver([&](Real, int, double) { return predicts(0.0, iterations); });
  TimeStepRule r = rule();
  r.max_rejections = 0;
  r.adapt_iterations = true;
  // The first step is first_step_fraction of the bound (dt_max: nothing moves or accelerates);
  // below iterations_low the step grows by 1.1 per step up to the bound.
  const double dt0 = double(solver.step(s, r, nullptr).dt);
  EXPECT_NEAR(dt0, r.first_step_fraction * double(r.dt_max), 1e-6 * dt0);
  const double dt1 = double(solver.step(s, r, nullptr).dt);
  EXPECT_NEAR(dt1, 1.1 * dt0, 1e-5 * dt0);
  double dt = dt1;
  for (int k = 0; k < 60; ++k) dt = double(solver.step(s, r, nullptr).dt);
  EXPECT_NEAR(dt, double(r.dt_max), 1e-6);
  // Above iterations_high: the next step is 0.9 of this one.
  iterations = 20;
  const double a = double(solver.step(s, r, nullptr).dt);
  const double b = double(solver.step(s, r, nullptr).dt);
  EXPECT_NEAR(a, double(r.dt_max), 1e-6);
  EXPECT_NEAR(b, 0.9 * a, 1e-5 * a);
  iterations = 7;  // in the band: held (the step after a 20-iteration one is 0.9 of it)
  const double c = double(solver.step(s, r, nullptr).dt);
  const double d = double(solver.step(s, r, nullptr).dt);
  EXPECT_NEAR(c, 0.9 * b, 1e-5 * a);
  EXPECT_NEAR(d, c, 1e-5 * a);
  // A solve at max_iterations every step: 0.9 per step, down to the floor and no further.
  iterations = 100;
  for (int k = 0; k < 80; ++k) dt = double(solver.step(s, r, nullptr).dt);
  EXPECT_NEAR(dt, r.min_step_fraction * double(r.dt_max), 1e-3 * r.min_step_fraction * double(r.dt_max));
  // Off: the uncapped step every time, whatever the iterations.
  r.adapt_iterations = false;
  ScriptedSolver plain([&](Real, int, double) { return predicts(0.0, 100); });
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(double(plain.step(s, r, nullptr).dt), double(r.dt_max), 1e-9);
}

// Without step rejection (max_rejections 0) every solve is kept as it is.
TEST(StepRejection, OffKeepsEverySolve) {
  State<2> s = tank();
  ScriptedSolver solver([&](Real, int, double) { return predicts(0.5); });
  TimeStepRule r = rule();
  r.max_rejections = 0;
  const StepResult res = solver.step(s, r, nullptr);
  EXPECT_EQ(solver.solves.size(), 1u);
  EXPECT_EQ(res.pressure.rejections, 0);
}

// A particle thrown faster than the scene's speed limit ends the run as diverged, naming it.
TEST(StepRejection, ParticleAboveTheSpeedLimitDiverges) {
  State<2> s = tank();
  ASSERT_TRUE(std::isfinite(double(s.speed_limit)));
  EXPECT_NEAR(double(s.speed_limit), speed_limit_factor * std::sqrt(2 * 9.81 * 0.6), 1e-4);
  ScriptedSolver solver([&](Real, int, double) { return predicts(0.0); });
  s.fluid.v[3] = Vec<2>(Real(0), s.speed_limit * Real(1.01));
  const StepResult r = solver.step(s, rule(), nullptr);
  EXPECT_TRUE(r.diverged);
  EXPECT_NE(r.reason.find("faster than"), std::string::npos) << r.reason;
  EXPECT_TRUE(solver.solves.empty());
}

// A step whose solve met its tolerance but whose integration would throw a particle past the
// speed limit (what position_divergence ends the run for at the next step) is repeated at half
// the step; without rejection the same step is taken and the run ends at the next one.
TEST(StepRejection, StepThatWouldThrowAParticleIsHalved) {
  // Pushes particle 3 upward with a fixed acceleration K: at dt_max its speed after the step is
  // 1.5 times the speed limit, at half of it 0.75 times (less gravity's share).
  const auto converged = [](Real, int, double) { return predicts(0.0); };
  const TimeStepRule r = rule();
  State<2> s = tank();
  const Real K = Real(1.5) * s.speed_limit / r.dt_max;
  ScriptedSolver kick(converged);
  kick.kicked = 3;
  kick.kick = Vec<2>(Real(0), K);
  const StepResult res = kick.step(s, r, nullptr);
  ASSERT_EQ(kick.solves.size(), 2u);
  EXPECT_NEAR(double(kick.solves[0]), double(r.dt_max), 1e-9);
  EXPECT_NEAR(double(kick.solves[1]), 0.5 * double(r.dt_max), 1e-9);
  EXPECT_EQ(res.pressure.rejections, 1);
  EXPECT_FALSE(res.diverged);
  EXPECT_LT(double(s.fluid.v[3].norm()), double(s.speed_limit));

  TimeStepRule off = rule();
  off.max_rejections = 0;
  State<2> t = tank();
  ScriptedSolver taken(converged);
  taken.kicked = 3;
  taken.kick = Vec<2>(Real(0), K);
  EXPECT_EQ(taken.step(t, off, nullptr).pressure.rejections, 0);
  EXPECT_GT(double(t.fluid.v[3].norm()), double(t.speed_limit));
  EXPECT_TRUE(taken.step(t, off, nullptr).diverged);
}
