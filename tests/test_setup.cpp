// Setup: prototype mass (rest density on the rest lattice), lattice filling, boundary sampling
// and Akinci volumes, density next to a flat wall, and build_state from an inline scenario
// (counts, jitter, obstacles, errors).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "common/input_error.hpp"
#include "common/json_reader.hpp"
#include "common/scenario.hpp"
#include "common/setup.hpp"
#include "common/sph_passes.hpp"

namespace sph {
namespace {

constexpr KernelType kernel_types[] = {KernelType::cubic_spline, KernelType::wendland_c2};

template <int D>
Box<D> make_box(std::initializer_list<double> lo, std::initializer_list<double> hi) {
  Box<D> b;
  int d = 0;
  for (double v : lo) b.min[d++] = Real(v);
  d = 0;
  for (double v : hi) b.max[d++] = Real(v);
  return b;
}

// A state with the given fluid and boundary positions, constants as build_state sets them
// (h = 2 dx, prototype mass), neighbour lists and densities computed.
template <int D>
State<D> make_state(KernelType t, Real dx, const std::vector<Vec<D>>& fluid, const std::vector<Vec<D>>& boundary) {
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

// Smallest distance from p to the faces of box (positive inside).
template <int D>
Real depth_inside(const Box<D>& b, const Vec<D>& p) {
  return std::min((p - b.min).minCoeff(), (b.max - p).minCoeff());
}

template <class T>
class SetupTest : public ::testing::Test {
 public:
  static constexpr int D = T::value;
};
using Dimensions = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;
TYPED_TEST_SUITE(SetupTest, Dimensions);

TYPED_TEST(SetupTest, PrototypeNeighbourCount) {
  constexpr int D = TestFixture::D;
  // Lattice offsets k with |k|^2 <= 4, self excluded (pairs at exactly h included, as the search
  // includes them): 12 in 2D, 6 + 12 + 8 + 6 = 32 in 3D.
  const auto nb = prototype_neighbours<D>(Real(0.05), Real(0.1));
  EXPECT_EQ(nb.size(), D == 2 ? 12u : 32u);
  for (auto& x : nb) {
    EXPECT_GT(x.norm(), Real(0));
    EXPECT_LE(x.squaredNorm(), Real(0.1) * Real(0.1));
  }
}

TYPED_TEST(SetupTest, PrototypeMassGivesRestDensityInTheLattice) {
  constexpr int D = TestFixture::D;
  const Real dx = Real(0.025);
  // Negative coordinates and an origin that is not a lattice point.
  const Box<D> box =
      D == 2 ? make_box<D>({-0.5, -0.3}, {0.5, 0.7}) : make_box<D>({-0.2, -0.13, -0.2}, {0.2, 0.27, 0.2});
  for (auto t : kernel_types) {
    const State<D> s = make_state<D>(t, dx, fill_box<D>(box, dx), {});
    // The mass is rho0 / sum_j W over the prototype lattice (in double here).
    double sum = s.kernel.W0();
    for (auto& x : prototype_neighbours<D>(dx, s.h)) sum += s.kernel.W(x.norm());
    EXPECT_NEAR(s.mass, s.rho0 / sum, 1e-6 * s.mass);
    // And m ~ rho0 dx^D, to the lattice partition-of-unity error (a few percent at most at
    // h = 2 dx, see test_kernel.cpp).
    EXPECT_NEAR(s.mass / (s.rho0 * std::pow(dx, D)), 1.0, 0.05) << kernel_name(t);
    // Interior particles (the whole support inside the lattice) have rho0. The float sum of
    // ~10-30 terms and the rounding of lattice coordinates (1e-6 of dx) give ~1e-6; 1e-5 leaves
    // room for that, while a mass off by the lattice error would be off by 1e-3 or more.
    int interior = 0;
    for (Index i = 0; i < s.fluid.size(); ++i) {
      if (depth_inside(box, s.fluid.x[i]) <= s.h + dx) continue;
      ++interior;
      EXPECT_NEAR(s.fluid.rho[i], s.rho0, 1e-5 * s.rho0)
          << kernel_name(t) << " particle at " << s.fluid.x[i].transpose();
    }
    EXPECT_GE(interior, 1000);
    // The lattice's corner particle has its own weight W0 dx^D (0.3-0.45 of the lattice sum)
    // but only a quarter (2D) / an eighth (3D) of the rest: clearly under-dense (0.6-0.75 rho0).
    Real lowest = s.rho0;
    for (Index i = 0; i < s.fluid.size(); ++i) lowest = std::min(lowest, s.fluid.rho[i]);
    EXPECT_LT(lowest, Real(0.85) * s.rho0) << kernel_name(t);
  }
}

TYPED_TEST(SetupTest, FillBoxCountsAndSpacing) {
  constexpr int D = TestFixture::D;
  const Real dx = Real(0.1);
  struct Case {
    Box<D> box;
    std::vector<long long> n;
  };
  std::vector<Case> cases;
  if constexpr (D == 2) {
    cases.push_back({make_box<D>({0, 0}, {1, 0.5}), {10, 5}});
    cases.push_back({make_box<D>({0, 0}, {1.05, 0.3}), {10, 3}});    // 0.3/0.1 is 2.9999.. in floating point
    cases.push_back({make_box<D>({-1, 2}, {-0.96, 2.19}), {1, 1}});  // thinner than dx: one point
  } else {
    cases.push_back({make_box<D>({-1, 0, 0.2}, {1, 0.5, 0.5}), {20, 5, 3}});
    cases.push_back({make_box<D>({0, 0, 0}, {0.35, 0.04, 0.7}), {3, 1, 7}});
  }
  for (auto& c : cases) {
    const auto pts = fill_box<D>(c.box, dx);
    long long expected = 1;
    for (auto k : c.n) expected *= k;
    ASSERT_EQ((long long)pts.size(), expected) << c.box.min.transpose() << " / " << c.box.max.transpose();
    for (int d = 0; d < D; ++d) {
      Real lo = pts[0][d], hi = pts[0][d];
      for (auto& p : pts) lo = std::min(lo, p[d]), hi = std::max(hi, p[d]);
      // n points at spacing dx, centred in the box (equal margins, up to float rounding).
      EXPECT_NEAR(hi - lo, Real(c.n[size_t(d)] - 1) * dx, 1e-5);
      EXPECT_NEAR(lo - c.box.min[d], c.box.max[d] - hi, 1e-5) << "axis " << d;
      // Never overhanging: a whole particle (dx/2 around the point) fits, unless the box is
      // thinner than dx.
      if (c.box.size()[d] >= dx) {
        EXPECT_GE(lo - c.box.min[d], dx / 2 - Real(1e-5));
      }
      // Distinct coordinates along the axis are exactly the lattice values.
      std::vector<Real> coords;
      for (auto& p : pts) coords.push_back(p[d]);
      std::sort(coords.begin(), coords.end());
      coords.erase(std::unique(coords.begin(), coords.end(), [](Real a, Real b) { return std::abs(a - b) < 1e-6; }),
                   coords.end());
      ASSERT_EQ((long long)coords.size(), c.n[size_t(d)]);
      for (size_t k = 1; k < coords.size(); ++k) EXPECT_NEAR(coords[k] - coords[k - 1], dx, 1e-5);
    }
  }
}

TYPED_TEST(SetupTest, ContainerAndObstacleSampling) {
  constexpr int D = TestFixture::D;
  const Real dx = Real(0.1);
  // A box of 1.03: 10 boundary spacings, stretched to 0.103 to fit the walls exactly.
  const Box<D> box = D == 2 ? make_box<D>({-0.5, 0}, {0.53, 0.8}) : make_box<D>({-0.5, 0, 0}, {0.53, 0.8, 0.6});
  const auto b = sample_container<D>(box, dx, boundary_layers);
  long long outer = 1, inner = 1;
  const long long n[3] = {10, 8, 6};
  for (int d = 0; d < D; ++d) outer *= n[d] + 2 * boundary_layers, inner *= n[d];
  EXPECT_EQ((long long)b.size(), outer - inner);
  for (auto& p : b) {
    // Outside the box, on the first or second layer: dx/2 or 3dx/2 (stretched) behind a face.
    const Real out = box.outside_by(p);
    EXPECT_GT(out, Real(0));
    bool on_layer = false;
    for (int d = 0; d < D; ++d) {
      const Real s = box.size()[d] / Real(n[d]);
      for (Real k : {Real(0.5), Real(1.5)}) on_layer |= std::abs(out - k * s) < Real(1e-5);
    }
    EXPECT_TRUE(on_layer) << p.transpose() << " outside by " << out;
  }
  // Obstacle shells: 10 x 8 (x 6) lattice, its outer two layers.
  const Box<D> ob = D == 2 ? make_box<D>({0, 0}, {1, 0.8}) : make_box<D>({0, 0, 0}, {1, 0.8, 0.6});
  const auto o = sample_obstacle<D>(ob, dx, boundary_layers);
  long long all = 1, core = 1;
  for (int d = 0; d < D; ++d) all *= n[d], core *= n[d] - 2 * boundary_layers;
  EXPECT_EQ((long long)o.size(), all - core);
  for (auto& p : o) {
    EXPECT_TRUE(ob.contains(p));
    EXPECT_LT(depth_inside(ob, p), Real(2) * dx);  // within the two outer layers
  }
  // A thin obstacle is all shell.
  const Box<D> thin = D == 2 ? make_box<D>({0, 0}, {0.6, 0.3}) : make_box<D>({0, 0, 0}, {0.6, 0.3, 0.4});
  long long thin_all = 6 * 3 * (D == 3 ? 4 : 1);
  EXPECT_EQ((long long)sample_obstacle<D>(thin, dx, boundary_layers).size(), thin_all);
}

TYPED_TEST(SetupTest, BoundaryVolumes) {
  constexpr int D = TestFixture::D;
  const Real dx = D == 2 ? Real(0.05) : Real(0.1);
  const Box<D> box = D == 2 ? make_box<D>({0, 0}, {1, 1}) : make_box<D>({0, 0, 0}, {1, 1, 1});
  for (auto t : kernel_types) {
    const auto bx = sample_container<D>(box, dx, boundary_layers);
    const State<D> s = make_state<D>(t, dx, {}, bx);
    ASSERT_EQ(s.boundary.size(), Index(bx.size()));
    ASSERT_EQ(s.boundary.volume.size(), bx.size());
    ASSERT_EQ(s.boundary.psi.size(), bx.size());
    const double cell = std::pow(double(dx), D);
    double face = 0, edge = 0, corner = 0;
    for (Index b = 0; b < s.boundary.size(); ++b) {
      const Real V = s.boundary.volume[size_t(b)];
      EXPECT_GT(V, Real(0));
      EXPECT_NEAR(s.boundary.psi[size_t(b)], s.rho0 * V, 1e-6 * s.rho0 * V);
      // How many axes is this particle outside the box on (1: face, 2: edge, D: corner)?
      const Vec<D>& p = s.boundary.x[size_t(b)];
      int axes_out = 0;
      bool far_from_edges = true;
      for (int d = 0; d < D; ++d) {
        const bool out = p[d] < box.min[d] || p[d] > box.max[d];
        axes_out += out;
        if (!out) far_from_edges &= std::min(p[d] - box.min[d], box.max[d] - p[d]) > s.h + dx;
      }
      if (axes_out == 1 && far_from_edges) {
        // At h = 2 dx only the rows at 0 and +-1 dx carry weight (W(2 dx) = 0). A flat wall's
        // particle has its own row and one of the two others: sum W is well below the full
        // lattice's ~1/dx^D but above half of it, so V_b lies between 1 and 3 dx^D (a full
        // lattice would give m/rho0 ~ dx^D, a lone particle 1/W0 = 1.8-3.1 dx^D). The exact value
        // is checked against a brute-force sum below.
        EXPECT_GT(V, 1.0 * cell) << kernel_name(t) << " at " << p.transpose();
        EXPECT_LT(V, 3.0 * cell) << kernel_name(t) << " at " << p.transpose();
        face = std::max(face, double(V));
      }
      if (axes_out == 2) edge = std::max(edge, double(V));
      if (axes_out == D) corner = std::max(corner, double(V));
      // V_b = 1 / (W0 + sum_k W_bk), checked by brute force over the boundary for some.
      if (b % 37 == 0) {
        double sum = 0;
        for (auto& q : bx) sum += s.kernel.W((p - q).norm());  // includes k = b: W0
        EXPECT_NEAR(V, 1.0 / sum, 1e-5 / sum) << kernel_name(t) << " b=" << b;
      }
    }
    ASSERT_GT(face, 0.0);
    // Fewer neighbours at an edge and at the outer corner: larger volumes.
    EXPECT_GT(edge, face) << kernel_name(t);
    EXPECT_GE(corner, edge) << kernel_name(t);
  }
}

TYPED_TEST(SetupTest, DensityNextToAFlatWall) {
  constexpr int D = TestFixture::D;
  const Real dx = Real(0.05);
  const Box<D> container = D == 2 ? make_box<D>({0, 0}, {1.5, 1}) : make_box<D>({0, 0, 0}, {0.9, 0.6, 0.9});
  Box<D> fluid_box = container;
  fluid_box.max[1] = Real(0.5);
  for (auto t : kernel_types) {
    const State<D> s =
        make_state<D>(t, dx, fill_box<D>(fluid_box, dx), sample_container<D>(container, dx, boundary_layers));
    int tested = 0, interior = 0;
    for (Index i = 0; i < s.fluid.size(); ++i) {
      const Vec<D>& x = s.fluid.x[i];
      bool away_from_sides = true;  // from every wall but the floor, by more than h
      for (int d = 0; d < D; ++d)
        if (d != 1) away_from_sides &= std::min(x[d] - container.min[d], container.max[d] - x[d]) > s.h + dx;
      if (!away_from_sides) continue;
      if (x[1] < dx) {
        // The first row above the floor. setup.hpp documents ~3% for two boundary layers with
        // Akinci volumes and the cubic spline (the volumes are those of the two-layer slab alone,
        // so the wall's share is not exactly the missing fluid's; Wendland C2 is closer); 4%
        // fails for one layer (6-7%) or layers on the surface (40%).
        ++tested;
        EXPECT_NEAR(s.fluid.rho[i] / s.rho0, 1.0, 0.04) << kernel_name(t) << " particle at " << x.transpose();
        EXPECT_GT(s.fb.count(i), 0);
      } else if (x[1] > s.h + dx && x[1] < fluid_box.max[1] - s.h - dx) {
        ++interior;  // no wall within h: the rest density of the lattice
        EXPECT_NEAR(s.fluid.rho[i], s.rho0, 1e-5 * s.rho0);
      }
    }
    EXPECT_GT(tested, D == 2 ? 20 : 100);
    EXPECT_GT(interior, 0);
  }
  // Without the boundary the same first-row particle would lack the half of its support below
  // the floor: the test above is about the wall's contribution.
  const State<D> bare = make_state<D>(KernelType::cubic_spline, dx, fill_box<D>(fluid_box, dx), {});
  Real first_row = 0;
  for (Index i = 0; i < bare.fluid.size(); ++i)
    if (bare.fluid.x[i][1] < dx) first_row = std::max(first_row, bare.fluid.rho[i]);
  EXPECT_LT(first_row, Real(0.9) * bare.rho0);
}

// An inline scenario in the unit container, one fluid box [fluid_min, fluid_max], `sizing` (the
// spacing or particles key) and extra top-level keys (each starting with a comma).
std::string scenario_json(int D, const std::string& extra, const std::string& fluid_min, const std::string& fluid_max,
                          const std::string& sizing) {
  const std::string c = D == 2 ? "{\"min\": [0, 0], \"max\": [1, 1]}" : "{\"min\": [0, 0, 0], \"max\": [1, 1, 1]}";
  return "{\"schema\": \"sphbench.scenario/1\", \"name\": \"inline\", \"dimension\": " + std::to_string(D) +
         ", \"container\": " + c + ", \"fluid\": [{\"min\": " + fluid_min + ", \"max\": " + fluid_max + "}], " +
         sizing + ", \"time\": {\"end\": 0.1}" + extra + "}";
}
std::string origin(int D) { return D == 2 ? "[0, 0]" : "[0, 0, 0]"; }

template <int D>
State<D> state_from(const std::string& text) {
  const Scenario sc = parse_scenario(parse_json_text(text, "inline.json"), "inline.json");
  return build_state<D>(sc);
}

TEST(Setup, BuildStateFromInlineScenario2D) {
  const State<2> s = state_from<2>(scenario_json(2, "", origin(2), "[0.5, 0.4]", "\"spacing\": 0.05"));
  EXPECT_EQ(s.fluid.size(), 10 * 8);
  EXPECT_EQ(s.boundary.size(), 24 * 24 - 20 * 20);  // 2 layers around a 20 x 20 lattice
  EXPECT_FLOAT_EQ(s.dx, 0.05f);
  EXPECT_FLOAT_EQ(s.h, 0.1f);
  EXPECT_EQ(s.mass, prototype_mass<2>(s.kernel, s.dx, s.rho0));
  EXPECT_EQ(s.prototype_neighbours, 12);
  // Ids are a permutation of creation order (the arrays are reordered by cell).
  std::vector<Index> ids = s.fluid.id;
  std::sort(ids.begin(), ids.end());
  for (Index i = 0; i < Index(ids.size()); ++i) EXPECT_EQ(ids[size_t(i)], i);
  // Neighbour lists are built: one row per fluid particle, the corner particle sees walls.
  EXPECT_EQ(s.ff.rows(), s.fluid.size());
  EXPECT_EQ(s.fb.rows(), s.fluid.size());
  EXPECT_GT(s.fb.total(), 0u);
  for (Index i = 0; i < s.fluid.size(); ++i) EXPECT_TRUE(s.container.contains(s.fluid.x[i]));

  // A target count instead of a spacing: 80 particles resolve to dx = 0.05 again.
  const State<2> n = state_from<2>(scenario_json(2, "", origin(2), "[0.5, 0.4]", "\"particles\": 80"));
  EXPECT_EQ(n.fluid.size(), 80);
  EXPECT_NEAR(n.dx, 0.05f, 1e-6f);
}

TEST(Setup, BuildStateFromInlineScenario3D) {
  const State<3> s = state_from<3>(scenario_json(3, "", origin(3), "[0.5, 0.4, 0.3]", "\"spacing\": 0.1"));
  EXPECT_EQ(s.fluid.size(), 5 * 4 * 3);
  EXPECT_EQ(s.boundary.size(), 14 * 14 * 14 - 10 * 10 * 10);
  EXPECT_EQ(s.prototype_neighbours, 32);
  // The wendland kernel is passed through.
  const State<3> w =
      state_from<3>(scenario_json(3, ", \"physics\": {\"kernel\": \"wendland_c2\", \"rest_density\": 500}", origin(3),
                                  "[0.5, 0.4, 0.3]", "\"spacing\": 0.1"));
  EXPECT_EQ(w.kernel.type, KernelType::wendland_c2);
  EXPECT_EQ(w.rho0, 500);
  EXPECT_EQ(w.mass, prototype_mass<3>(w.kernel, w.dx, w.rho0));
}

// Positions by particle id.
template <int D>
std::map<Index, Vec<D>> by_id(const State<D>& s) {
  std::map<Index, Vec<D>> m;
  for (Index i = 0; i < s.fluid.size(); ++i) m[s.fluid.id[i]] = s.fluid.x[i];
  return m;
}

TEST(Setup, JitterIsSeededAndBounded) {
  // Fluid [0.2, 0.7]^2 away from the walls, so that the clamp to the container never acts.
  auto with = [](const std::string& extra) {
    return scenario_json(2, extra, "[0.2, 0.2]", "[0.7, 0.7]", "\"spacing\": 0.05");
  };
  const auto lattice = by_id(state_from<2>(with("")));
  const auto a = by_id(state_from<2>(with(", \"jitter\": 0.3, \"seed\": 5")));
  const auto a2 = by_id(state_from<2>(with(", \"jitter\": 0.3, \"seed\": 5")));
  const auto b = by_id(state_from<2>(with(", \"jitter\": 0.3, \"seed\": 6")));
  ASSERT_EQ(lattice.size(), 100u);
  ASSERT_EQ(a.size(), lattice.size());
  ASSERT_EQ(b.size(), lattice.size());
  double max_shift = 0;
  int differ = 0;
  for (auto& [id, x0] : lattice) {
    EXPECT_EQ(a.at(id), a2.at(id)) << "same seed, particle " << id;  // bit for bit
    differ += a.at(id) != b.at(id);
    const Vec<2> shift = a.at(id) - x0;
    // Each axis moves by at most jitter * dx = 0.015 (plus float rounding).
    EXPECT_LE(shift.cwiseAbs().maxCoeff(), 0.3f * 0.05f * 1.0001f) << "particle " << id;
    max_shift = std::max(max_shift, double(shift.cwiseAbs().maxCoeff()));
  }
  EXPECT_GT(differ, 90);              // another seed moves (almost) every particle differently
  EXPECT_GT(max_shift, 0.5 * 0.015);  // uniform in [-1, 1) jitter dx: 100 draws reach past half
}

TEST(Setup, ObstaclesRemoveFluid) {
  // Fluid fills the 2D container (20 x 20 at dx = 0.05); the obstacle [0.4, 0.6] x [0, 0.3]
  // removes the lattice points closer than dx/2 to it: x in {0.425 .. 0.575} (4 columns), y in
  // {0.025 .. 0.275} (6 rows). The columns at 0.375 and 0.625 are exactly dx/2 away and stay.
  const std::string obstacle = ", \"obstacles\": [{\"min\": [0.4, 0], \"max\": [0.6, 0.3]}]";
  const State<2> s = state_from<2>(scenario_json(2, obstacle, origin(2), "[1, 1]", "\"spacing\": 0.05"));
  EXPECT_EQ(s.fluid.size(), 400 - 24);
  Box<2> ob = make_box<2>({0.4, 0}, {0.6, 0.3});
  for (Index i = 0; i < s.fluid.size(); ++i)
    EXPECT_GE(ob.outside_by(s.fluid.x[i]), 0.5f * s.dx * 0.99f) << s.fluid.x[i].transpose();
  // The obstacle is sampled too: its 4 x 6 lattice is all shell (two layers).
  EXPECT_EQ(s.boundary.size(), 24 * 24 - 20 * 20 + 24);

  // 3D: a central block removes a 4 x 4 x 4 cube of the 10^3 lattice at dx = 0.1.
  const std::string ob3 = ", \"obstacles\": [{\"min\": [0.3, 0.3, 0.3], \"max\": [0.7, 0.7, 0.7]}]";
  const State<3> s3 = state_from<3>(scenario_json(3, ob3, origin(3), "[1, 1, 1]", "\"spacing\": 0.1"));
  EXPECT_EQ(s3.fluid.size(), 1000 - 64);
}

TEST(Setup, ObstacleCoveringAllFluidThrows) {
  const std::string obstacle = ", \"obstacles\": [{\"min\": [0.1, 0.1], \"max\": [0.9, 0.9]}]";
  const std::string text = scenario_json(2, obstacle, "[0.2, 0.2]", "[0.8, 0.8]", "\"spacing\": 0.05");
  const Scenario sc = parse_scenario(parse_json_text(text, "inline.json"), "inline.json");
  try {
    build_state<2>(sc);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/obstacles");
    EXPECT_EQ(e.file(), "inline.json");
    EXPECT_NE(std::string(e.what()).find("inline.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace sph
