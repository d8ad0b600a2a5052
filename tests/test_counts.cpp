// count_particles (common/setup.hpp) against build_state: the arithmetic counts of fluid and
// boundary particles equal the built ones on random scenes (2D and 3D, several fluid boxes that
// may overlap, obstacles that overlap each other and the fluid, with faces on the lattice's
// half-spacings where the dx/2 clearance is decided by rounding, jitter, spacing or a target
// count) and on the bundled scenarios at several sizes; and the memory estimate grows with them.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "benchmarks/memory.hpp"
#include "common/input_error.hpp"
#include "common/json_reader.hpp"
#include "common/scenario.hpp"
#include "common/setup.hpp"

#ifndef SPHBENCH_SOURCE_DIR
#define SPHBENCH_SOURCE_DIR "."
#endif

namespace sph {
namespace {

template <int D>
ParticleCounts built(const Scenario& sc) {
  const State<D> s = build_state<D>(sc);
  return {s.fluid.size(), s.boundary.size()};
}

ParticleCounts built_counts(const Scenario& sc) { return sc.dimension == 2 ? built<2>(sc) : built<3>(sc); }

// A random valid scene in a container of random size; `dx` sets the lattice that obstacle faces
// snap to (multiples of dx / 2, the ties of the clearance rule), or random faces when snap is off.
Json random_scene(std::mt19937_64& rng, int D, bool snap) {
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto pick = [&](int n) { return int(std::uniform_int_distribution<int>(0, n - 1)(rng)); };
  std::vector<double> lo(static_cast<size_t>(D)), hi(static_cast<size_t>(D));
  for (int d = 0; d < D; ++d) lo[size_t(d)] = uni(-1, 1), hi[size_t(d)] = lo[size_t(d)] + uni(0.3, 1.5);
  const double dx = uni(0.02, 0.06) * (D == 2 ? 0.5 : 1.0);
  auto box_in = [&](double min_frac) {
    Json b = Json::object();
    std::vector<double> a(static_cast<size_t>(D)), c(static_cast<size_t>(D));
    for (int d = 0; d < D; ++d) {
      const double L = hi[size_t(d)] - lo[size_t(d)];
      double x0 = lo[size_t(d)] + uni(0, 1 - min_frac) * L, x1 = x0 + uni(min_frac, 1) * (lo[size_t(d)] + L - x0);
      if (pick(4) == 0) x0 = lo[size_t(d)];  // on a wall
      if (pick(4) == 0) x1 = hi[size_t(d)];
      if (snap) {
        x0 = lo[size_t(d)] + std::round((x0 - lo[size_t(d)]) / (dx / 2)) * (dx / 2);
        x1 = lo[size_t(d)] + std::round((x1 - lo[size_t(d)]) / (dx / 2)) * (dx / 2);
        x1 = std::min(x1, hi[size_t(d)]);
        if (x1 <= x0) x1 = std::min(hi[size_t(d)], x0 + dx), x0 = x1 - dx;
      }
      a[size_t(d)] = x0, c[size_t(d)] = x1;
    }
    b["min"] = a;
    b["max"] = c;
    return b;
  };
  Json doc = {{"schema", "sphbench.scenario/1"}, {"name", "random"}, {"dimension", D}};
  doc["container"] = {{"min", lo}, {"max", hi}};
  Json fluid = Json::array();
  const int nf = 1 + pick(3);
  for (int k = 0; k < nf; ++k) fluid.push_back(box_in(0.2));
  doc["fluid"] = fluid;
  Json obstacles = Json::array();
  const int no = pick(5);
  for (int k = 0; k < no; ++k) obstacles.push_back(box_in(0.05));
  if (no) doc["obstacles"] = obstacles;
  // A fluid lattice of at most a few ten thousand points (the build is the oracle).
  double volume = 0;
  for (auto& f : fluid) {
    double v = 1;
    for (int d = 0; d < D; ++d) v *= f["max"][size_t(d)].get<double>() - f["min"][size_t(d)].get<double>();
    volume += v;
  }
  if (pick(2) == 0) doc["particles"] = 200 + pick(D == 2 ? 6000 : 12000);
  else doc["spacing"] = std::max(dx, std::pow(volume / 20000.0, 1.0 / D));
  if (pick(2) == 0) doc["jitter"] = uni(0, 0.5), doc["seed"] = pick(1000);
  doc["time"] = {{"end", 0.01}};
  return doc;
}

TEST(Counts, EqualTheBuiltStateOnRandomScenes) {
  std::mt19937_64 rng(20261215);
  int compared = 0, with_obstacles = 0, emptied = 0;
  for (int k = 0; k < 240; ++k) {
    const int D = 2 + k % 2;
    const Json doc = random_scene(rng, D, k % 3 != 0);
    Scenario sc;
    try {
      sc = parse_scenario(doc, "random.json");
    } catch (const InputError&) {
      continue;  // e.g. a thin box whose lattice would exceed the limit: not this test's subject
    }
    std::string count_error, build_error;
    ParticleCounts c, b;
    try {
      c = count_particles(sc);
    } catch (const InputError& e) {
      count_error = e.what();
    }
    try {
      b = built_counts(sc);
    } catch (const InputError& e) {
      build_error = e.what();
    }
    ASSERT_EQ(count_error, build_error) << doc.dump();
    if (!build_error.empty()) {
      ++emptied;
      continue;
    }
    ASSERT_EQ(c.fluid, b.fluid) << doc.dump();
    ASSERT_EQ(c.boundary, b.boundary) << doc.dump();
    ++compared;
    with_obstacles += !sc.obstacles.empty();
  }
  EXPECT_GT(compared, 150);
  EXPECT_GT(with_obstacles, 80);
  std::printf("compared %d scenes (%d with obstacles), %d emptied by obstacles\n", compared, with_obstacles, emptied);
}

TEST(Counts, EqualTheBuiltStateOnBundledScenarios) {
  const std::string dir = std::string(SPHBENCH_SOURCE_DIR) + "/scenarios/";
  for (const char* name : {"splash_2d.json", "splash_3d.json", "dam_break_2d.json", "dam_break_3d.json", "hydrostatic_2d.json",
                           "hydrostatic_3d.json", "dam_break_mm_2d.json", "dam_break_mm_3d.json", "dam_break_splish_3d.json"}) {
    for (long long n : {500LL, 3001LL, 20000LL}) {
      SCOPED_TRACE(std::string(name) + " particles " + std::to_string(n));
      const Scenario sc = load_scenario(dir + name, {"particles=" + std::to_string(n)});
      const ParticleCounts c = count_particles(sc), b = built_counts(sc);
      EXPECT_EQ(c.fluid, b.fluid);
      EXPECT_EQ(c.boundary, b.boundary);
      const MemoryEstimate e = estimate_memory(sc);
      EXPECT_EQ(e.fluid, c.fluid);
      EXPECT_GT(e.bytes, e.fixed + e.per_fluid * double(c.fluid));
    }
  }
}

TEST(Counts, TenToTheEightCountedWithoutBuilding) {
  // 10^8 particles would take tens of GB to build; counting takes no memory per particle.
  const Scenario sc = load_scenario(std::string(SPHBENCH_SOURCE_DIR) + "/scenarios/splash_3d.json", {"particles=100000000"});
  const ParticleCounts c = count_particles(sc);
  EXPECT_NEAR(double(c.fluid), 1e8, 0.05e8);
  EXPECT_GT(c.boundary, 0);
  const MemoryEstimate e = estimate_memory(sc);
  EXPECT_GT(e.bytes, 1e8 * 300);  // hundreds of bytes per 3D particle
}

}  // namespace
}  // namespace sph
