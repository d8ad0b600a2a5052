// Verlet lists (neighbours.skin, common/state.hpp): with a skin the lists are rebuilt only after
// some particle moved half the skin, and in between keep the candidates within the support.
// Held here against the brute-force oracle at every step of flows that move (a 3D and a 2D dam
// break), against the same runs without a skin (the same physics to rounding; at a fixed step,
// since an adaptive step's discrete choices, the iteration band, can go either way on a
// rounding difference and then the runs sample different times), and for the probes, which
// query the grid of the last build at the current positions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "benchmarks/driver.hpp"
#include "common/metrics.hpp"
#include "common/setup.hpp"
#include "solvers/registry.hpp"
#include "tests/test_helpers.hpp"

using namespace sph;

namespace {

Scenario dam_break(int dimension, double skin) {
  Json j = dimension == 3 ? Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "verlet", "dimension": 3,
    "container": {"min": [0, 0, 0], "max": [0.6, 0.4, 0.2]},
    "fluid": [{"min": [0, 0, 0], "max": [0.2, 0.3, 0.2]}],
    "spacing": 0.025, "time": {"end": 1.0, "dt": 0.0005}
  })")
                          : Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "verlet", "dimension": 2,
    "container": {"min": [0, 0], "max": [1.0, 0.6]},
    "fluid": [{"min": [0, 0], "max": [0.3, 0.5]}],
    "spacing": 0.0125, "time": {"end": 1.0, "dt": 0.0002}
  })");
  j["neighbours"] = {{"skin", skin}};
  return parse_scenario(j, "inline.json");
}


// The state's lists against brute force at its current positions: equal as sets.
template <int D>
void expect_lists_exact(const State<D>& s, int step) {
  BruteForceSearch<D> ff(s.h), fb(s.h);
  NeighbourList ff_ref, fb_ref;
  ff.build(s.fluid.x.data(), s.fluid.size());
  ff.query(s.fluid.x.data(), s.fluid.size(), true, ff_ref);
  fb.build(s.boundary.x.data(), s.boundary.size());
  fb.query(s.fluid.x.data(), s.fluid.size(), false, fb_ref);
  ASSERT_EQ(test_util::sorted_rows(s.ff), test_util::sorted_rows(ff_ref)) << "fluid pairs at step " << step;
  ASSERT_EQ(test_util::sorted_rows(s.fb), test_util::sorted_rows(fb_ref)) << "boundary pairs at step " << step;
}

template <int D>
void run_and_check(const std::string& solver, int steps, bool compare_flow) {
  const Scenario sc = dam_break(D, 0.2), plain = dam_break(D, 0.0);
  State<D> s = build_state<D>(sc), r = build_state<D>(plain);
  ASSERT_GT(s.skin, Real(0));
  auto a = test_util::make_solver<D>(solver, sc, s);
  auto b = test_util::make_solver<D>(solver, plain, r);
  const TimeStepRule rule = time_rule(sc);
  const long long builds0 = s.neighbour_builds;
  for (int k = 0; k < steps; ++k) {
    ASSERT_FALSE(a->step(s, rule, nullptr).diverged);
    ASSERT_FALSE(b->step(r, rule, nullptr).diverged);
    s.update_neighbours();  // the lists of the next step, at the positions just integrated
    expect_lists_exact(s, k);
    // A probe inside the moving fluid reads the same through the last build's grid as through a
    // fresh one (the same terms; the sum's order may differ).
    Vec<D> probe = Vec<D>::Constant(Real(0.05));
    State<D> fresh = s;
    fresh.skin = 0;
    fresh.init_boundary();
    fresh.update_neighbours();
    EXPECT_NEAR(probe_pressure(s, probe), probe_pressure(fresh, probe), 1e-5 * std::abs(probe_pressure(fresh, probe)) + 1e-6)
        << "step " << k;
  }
  // The skin saved builds: the run moves (a dam break), but most updates kept the lists.
  const long long builds = s.neighbour_builds - builds0;
  EXPECT_GT(builds, 0) << "the fluid moved more than half the skin in " << steps << " steps";
  EXPECT_LT(builds, steps / 2) << "updates that rebuilt the lists";
  EXPECT_EQ(s.t, r.t);
  if (!compare_flow) return;
  // The same flow as without a skin, to rounding: positions by particle id.
  std::vector<Vec<D>> xs(size_t(s.fluid.size())), xr(size_t(r.fluid.size()));
  for (Index i = 0; i < s.fluid.size(); ++i) xs[size_t(s.fluid.id[i])] = s.fluid.x[i];
  for (Index i = 0; i < r.fluid.size(); ++i) xr[size_t(r.fluid.id[i])] = r.fluid.x[i];
  double largest = 0;
  for (size_t i = 0; i < xs.size(); ++i) largest = std::max(largest, double((xs[i] - xr[i]).norm()));
  EXPECT_LT(largest, 1e-4 * double(s.dx)) << "the skin changed the flow beyond rounding";
}

}  // namespace

// WCSPH's step is explicit: a rounding difference stays one. An iterative solver's discrete
// choices (its stop, DFSPH's per-particle warm-start and divergence masks) turn one into a
// different but equally converged solve (measured without a skin: one particle moved by 1e-7 m
// at the start puts dfsph's positions 1.4% of dx apart after 60 steps here; the skin, 1.3%), so
// for it only the lists are held.
TEST(VerletLists, ThreeDimensionalDamBreakMatchesBruteForceEveryStep) {
  run_and_check<3>("wcsph", 60, true);
  run_and_check<3>("dfsph", 60, false);
}
TEST(VerletLists, TwoDimensionalDamBreakMatchesBruteForceEveryStep) { run_and_check<2>("wcsph", 150, true); }

// A particle moved by more than half the skin forces a build; the lists then still hold exactly
// the pairs within the support.
TEST(VerletLists, ATeleportedParticleForcesABuild) {
  State<2> s = build_state<2>(dam_break(2, 0.2));
  const long long before = s.neighbour_builds;
  s.update_neighbours();
  EXPECT_EQ(s.neighbour_builds, before) << "nothing moved: the lists are kept";
  s.fluid.x[0] += Vec<2>(Real(0.6) * s.skin, 0);
  s.update_neighbours();
  EXPECT_EQ(s.neighbour_builds, before + 1);
  expect_lists_exact(s, 0);
  // A non-finite position is never kept in the lists: the build refuses it.
  s.fluid.x[1][1] = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_THROW(s.update_neighbours(), std::exception);
}
