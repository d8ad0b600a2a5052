#include "common/setup.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "common/input_error.hpp"

namespace sph {

template <int D>
Box<D> to_box(const BoxSpec& b) {
  Box<D> box;
  box.min = to_vec<D>(b.min);
  box.max = to_vec<D>(b.max);
  return box;
}

template <int D>
Vec<D> to_vec(const std::vector<double>& v) {
  Vec<D> out;
  for (int d = 0; d < D; ++d) out[d] = Real(v[size_t(d)]);
  return out;
}

template <int D>
std::vector<Vec<D>> prototype_neighbours(Real dx, Real h) {
  std::vector<Vec<D>> out;
  const int n = int(std::ceil(h / dx)) + 1;
  Eigen::Matrix<int, D, 1> k = Eigen::Matrix<int, D, 1>::Constant(-n);
  while (true) {
    const Vec<D> x = k.template cast<Real>() * dx;
    if (!k.isZero() && x.squaredNorm() <= h * h) out.push_back(x);
    int d = 0;
    for (; d < D; ++d) {
      if (++k[d] <= n) break;
      k[d] = -n;
    }
    if (d == D) break;
  }
  return out;
}

template <int D>
Real prototype_mass(const Kernel<D>& K, Real dx, Real rho0) {
  double sum = K.W0();
  for (auto& x : prototype_neighbours<D>(dx, K.h)) sum += K.W(x.norm());
  return Real(double(rho0) / sum);
}

namespace {

// Iterates the integer lattice [lo, hi) per axis.
template <int D, class F>
void for_lattice(const Eigen::Matrix<long long, D, 1>& lo, const Eigen::Matrix<long long, D, 1>& hi, F&& f) {
  for (int d = 0; d < D; ++d)
    if (lo[d] >= hi[d]) return;
  Eigen::Matrix<long long, D, 1> k = lo;
  while (true) {
    f(k);
    int d = 0;
    for (; d < D; ++d) {
      if (++k[d] < hi[d]) break;
      k[d] = lo[d];
    }
    if (d == D) break;
  }
}

// Per-axis lattice counts: whole spacings for fluid (never overhanging the box); the nearest
// whole number for walls, whose spacing is then stretched to fit them exactly.
template <int D>
Eigen::Matrix<long long, D, 1> fluid_counts(const Box<D>& box, Real dx) {
  Eigen::Matrix<long long, D, 1> n;
  for (int d = 0; d < D; ++d) n[d] = lattice_points(double(box.size()[d]), double(dx));
  return n;
}

template <int D>
Eigen::Matrix<long long, D, 1> counts(const Box<D>& box, Real dx) {
  Eigen::Matrix<long long, D, 1> n;
  for (int d = 0; d < D; ++d) n[d] = std::max<long long>(1, std::llround(double(box.size()[d]) / double(dx)));
  return n;
}

// The first point of a fluid box's lattice (centred in the box) and the point of index k: the
// expressions that fill_box and count_particles share, so that both see the same floats.
template <int D>
Vec<D> lattice_start(const Box<D>& box, const Eigen::Matrix<long long, D, 1>& n, Real dx) {
  Vec<D> start;
  for (int d = 0; d < D; ++d) start[d] = box.min[d] + (box.size()[d] - Real(n[d]) * dx) / 2 + dx / 2;
  return start;
}

template <int D>
Vec<D> lattice_point(const Vec<D>& start, const Eigen::Matrix<long long, D, 1>& k, Real dx) {
  return start + k.template cast<Real>() * dx;
}

// A fluid lattice point closer than this to an obstacle (max norm, Box::outside_by) is removed.
inline Real obstacle_clearance(Real dx) { return Real(0.5) * dx * Real(0.999); }

}  // namespace

template <int D>
std::vector<Vec<D>> fill_box(const Box<D>& box, Real dx) {
  const auto n = fluid_counts(box, dx);
  std::vector<Vec<D>> out;
  const Vec<D> start = lattice_start<D>(box, n, dx);
  for_lattice<D>(Eigen::Matrix<long long, D, 1>::Zero(), n, [&](const auto& k) {
    out.push_back(lattice_point<D>(start, k, dx));
  });
  return out;
}

template <int D>
std::vector<Vec<D>> sample_container(const Box<D>& box, Real dx, int layers) {
  const auto n = counts(box, dx);
  Vec<D> s;  // per-axis spacing that fits the walls exactly
  for (int d = 0; d < D; ++d) s[d] = box.size()[d] / Real(n[d]);
  std::vector<Vec<D>> out;
  const auto L = Eigen::Matrix<long long, D, 1>::Constant(layers);
  for_lattice<D>(-L, n + L, [&](const auto& k) {
    bool outside = false;
    for (int d = 0; d < D; ++d) outside |= k[d] < 0 || k[d] >= n[d];
    if (!outside) return;
    Vec<D> x;
    for (int d = 0; d < D; ++d) x[d] = box.min[d] + (Real(k[d]) + Real(0.5)) * s[d];
    out.push_back(x);
  });
  return out;
}

template <int D>
Real boundary_cell_volume(const Box<D>& box, Real dx) {
  const auto n = counts(box, dx);
  Real v = 1;
  for (int d = 0; d < D; ++d) v *= box.size()[d] / Real(n[d]);
  return v;
}

template <int D>
std::vector<Vec<D>> sample_obstacle(const Box<D>& box, Real dx, int layers) {
  const auto n = counts(box, dx);
  Vec<D> s;
  for (int d = 0; d < D; ++d) s[d] = box.size()[d] / Real(n[d]);
  std::vector<Vec<D>> out;
  for_lattice<D>(Eigen::Matrix<long long, D, 1>::Zero(), n, [&](const auto& k) {
    bool shell = false;
    for (int d = 0; d < D; ++d) shell |= k[d] < layers || k[d] >= n[d] - layers;
    if (!shell) return;
    Vec<D> x;
    for (int d = 0; d < D; ++d) x[d] = box.min[d] + (Real(k[d]) + Real(0.5)) * s[d];
    out.push_back(x);
  });
  return out;
}

double scene_speed_scale(const Scenario& sc) {
  double g2 = 0, v0 = 0, diag2 = 0;
  for (double g : sc.gravity) g2 += g * g;
  const double g = std::sqrt(g2);
  double height = 0;  // the container's extent along gravity
  for (size_t d = 0; d < sc.container.min.size(); ++d) {
    const double extent = sc.container.max[d] - sc.container.min[d];
    diag2 += extent * extent;
    if (g > 0 && d < sc.gravity.size()) height += std::abs(sc.gravity[d]) / g * extent;
  }
  for (auto& f : sc.fluid) {
    double v2 = 0;
    for (double c : f.velocity) v2 += c * c;
    v0 = std::max(v0, std::sqrt(v2));
  }
  const double scale = std::sqrt(v0 * v0 + 2 * g * height);
  return scale > 0 ? scale : std::sqrt(diag2) / std::max(sc.t_end, 1e-9);
}

template <int D>
State<D> build_state(const Scenario& sc) {
  SPH_CHECK(sc.dimension == D, "scenario dimension does not match the template");
  State<D> s;
  s.dx = Real(sc.resolved_spacing());
  s.h = 2 * s.dx;
  s.kernel = Kernel<D>(sc.kernel, s.h);
  s.rho0 = Real(sc.rest_density);
  s.viscosity = Real(sc.viscosity);
  s.gravity = to_vec<D>(sc.gravity);
  s.container = to_box<D>(sc.container);
  s.mass = prototype_mass<D>(s.kernel, s.dx, s.rho0);
  s.prototype_neighbours = Index(prototype_neighbours<D>(s.dx, s.h).size());

  std::vector<Box<D>> obstacles;
  for (auto& o : sc.obstacles) obstacles.push_back(to_box<D>(o));

  // Fluid: lattice per box, particles closer than dx/2 to an obstacle removed, then jitter.
  std::mt19937_64 rng(sc.seed);
  auto uniform = [&]() { return double(rng() >> 11) * 0x1.0p-53 * 2.0 - 1.0; };  // [-1, 1)
  std::vector<Vec<D>> x, v;
  for (auto& f : sc.fluid) {
    const Vec<D> vel = to_vec<D>(f.velocity);
    for (auto& p : fill_box<D>(to_box<D>(f), s.dx)) {
      bool blocked = false;
      for (auto& o : obstacles) blocked |= o.outside_by(p) < obstacle_clearance(s.dx);
      if (blocked) continue;
      x.push_back(p);
      v.push_back(vel);
    }
  }
  if (x.empty()) {
    const std::string where = sc.obstacles.empty() ? "/fluid" : "/obstacles";
    throw InputError(sc.file, where, "expected fluid particles to remain, but the obstacles cover all the fluid");
  }
  if (sc.jitter > 0)
    for (auto& p : x) {
      for (int d = 0; d < D; ++d) p[d] += Real(sc.jitter * uniform()) * s.dx;
      p = p.cwiseMax(s.container.min).cwiseMin(s.container.max);
    }
  s.fluid.resize(Index(x.size()));
  for (Index i = 0; i < s.fluid.size(); ++i) {
    s.fluid.x[i] = x[i];
    s.fluid.v[i] = v[i];
    s.fluid.rho[i] = s.rho0;
    s.fluid.id[i] = i;
  }

  s.boundary.x = sample_container<D>(s.container, s.dx, boundary_layers);
  const bool lattice = sc.boundary_volume == "lattice";
  if (lattice) s.boundary.volume.assign(s.boundary.x.size(), boundary_cell_volume<D>(s.container, s.dx));
  s.boundary.body.assign(s.boundary.x.size(), 0);
  for (size_t k = 0; k < obstacles.size(); ++k)
    for (auto& p : sample_obstacle<D>(obstacles[k], s.dx, boundary_layers)) {
      s.boundary.x.push_back(p);
      s.boundary.body.push_back(Index(k + 1));
      if (lattice) s.boundary.volume.push_back(boundary_cell_volume<D>(obstacles[k], s.dx));
    }
  s.boundary.bodies = Index(obstacles.size() + 1);
  s.wall_pressure = sc.boundary_pressure == "mirror" ? WallPressureMode::mirror : WallPressureMode::extrapolate;
  s.no_slip = sc.boundary_slip == "no_slip";
  s.pressure_gradient = sc.pressure_gradient == "corrected"    ? PressureGradient::corrected
                        : sc.pressure_gradient == "normalised" ? PressureGradient::normalised
                                                               : PressureGradient::standard;
  s.skin = Real(sc.neighbour_skin) * s.h;
  s.init_boundary();
  s.update_neighbours();
  s.speed_limit = Real(speed_limit_factor * scene_speed_scale(sc));
  return s;
}

template <int D>
ParticleCounts count_particles(const Scenario& sc) {
  SPH_CHECK(sc.dimension == D, "scenario dimension does not match the template");
  using Idx = Eigen::Matrix<long long, D, 1>;
  const Real dx = Real(sc.resolved_spacing());
  const Real clearance = obstacle_clearance(dx);
  std::vector<Box<D>> obstacles;
  for (auto& o : sc.obstacles) obstacles.push_back(to_box<D>(o));
  ParticleCounts c;
  for (auto& f : sc.fluid) {
    const Box<D> box = to_box<D>(f);
    const Idx n = fluid_counts(box, dx);
    const Vec<D> start = lattice_start<D>(box, n, dx);
    long long all = 1;
    for (int d = 0; d < D; ++d) all *= n[d];
    // Obstacle k blocks the points whose index lies in [lo[k][d], hi[k][d]) on every axis d
    // (Box::outside_by is a max norm). Along one axis the coordinate only grows with the index,
    // so each bound is the first index past a threshold: a binary search on the same floats.
    auto coordinate = [&](int d, long long j) {
      Idx k = Idx::Zero();
      k[d] = j;
      return lattice_point<D>(start, k, dx)[d];
    };
    auto first_index = [&](int d, auto&& past) {  // the first j in [0, n[d]] with past(x_j)
      long long a = 0, b = n[d];
      while (a < b) {
        const long long mid = a + (b - a) / 2;
        if (past(coordinate(d, mid))) b = mid;
        else a = mid + 1;
      }
      return a;
    };
    std::vector<Idx> lo, hi;
    for (auto& o : obstacles) {
      Idx a = Idx::Zero(), b = Idx::Zero();
      bool empty = false;
      for (int d = 0; d < D && !empty; ++d) {
        a[d] = first_index(d, [&](Real x) { return o.min[d] - x < clearance; });
        b[d] = first_index(d, [&](Real x) { return !(x - o.max[d] < clearance); });
        empty = a[d] >= b[d];
      }
      if (!empty) lo.push_back(a), hi.push_back(b);
    }
    long long blocked = 0;
    if (!lo.empty()) {
      // Rows along the longest axis; the other axes walk the obstacles' bounding range only.
      int row = 0;
      for (int d = 1; d < D; ++d)
        if (n[d] > n[row]) row = d;
      Idx from = Idx::Zero(), to = Idx::Zero();
      for (int d = 0; d < D; ++d) {
        from[d] = n[d], to[d] = 0;
        for (size_t k = 0; k < lo.size(); ++k) from[d] = std::min(from[d], lo[k][d]), to[d] = std::max(to[d], hi[k][d]);
      }
      from[row] = 0, to[row] = 1;
      std::vector<std::pair<long long, long long>> spans;
      for_lattice<D>(from, to, [&](const Idx& r) {
        spans.clear();
        for (size_t k = 0; k < lo.size(); ++k) {
          bool in = true;
          for (int d = 0; d < D; ++d) in &= d == row || (r[d] >= lo[k][d] && r[d] < hi[k][d]);
          if (in) spans.push_back({lo[k][row], hi[k][row]});
        }
        std::sort(spans.begin(), spans.end());
        long long end = 0;
        for (auto& [s0, s1] : spans) {
          const long long a = std::max(s0, end);
          if (s1 > a) blocked += s1 - a;
          end = std::max(end, s1);
        }
      });
    }
    c.fluid += all - blocked;
  }
  if (c.fluid == 0) {
    const std::string where = sc.obstacles.empty() ? "/fluid" : "/obstacles";
    throw InputError(sc.file, where, "expected fluid particles to remain, but the obstacles cover all the fluid");
  }
  const auto L = boundary_layers;
  {
    const Idx n = counts(to_box<D>(sc.container), dx);
    long long outer = 1, inner = 1;
    for (int d = 0; d < D; ++d) outer *= n[d] + 2 * L, inner *= n[d];
    c.boundary += outer - inner;
  }
  for (auto& o : obstacles) {
    const Idx n = counts(o, dx);
    long long all = 1, core = 1;
    for (int d = 0; d < D; ++d) all *= n[d], core *= std::max<long long>(0, n[d] - 2 * L);
    c.boundary += all - core;
  }
  return c;
}

ParticleCounts count_particles(const Scenario& sc) {
  return sc.dimension == 2 ? count_particles<2>(sc) : count_particles<3>(sc);
}

#define SPH_INSTANTIATE(D)                                                   \
  template Box<D> to_box<D>(const BoxSpec&);                                 \
  template Vec<D> to_vec<D>(const std::vector<double>&);                     \
  template std::vector<Vec<D>> prototype_neighbours<D>(Real, Real);          \
  template Real prototype_mass<D>(const Kernel<D>&, Real, Real);             \
  template std::vector<Vec<D>> fill_box<D>(const Box<D>&, Real);             \
  template std::vector<Vec<D>> sample_container<D>(const Box<D>&, Real, int); \
  template std::vector<Vec<D>> sample_obstacle<D>(const Box<D>&, Real, int);  \
  template Real boundary_cell_volume<D>(const Box<D>&, Real);                 \
  template State<D> build_state<D>(const Scenario&);                         \
  template ParticleCounts count_particles<D>(const Scenario&);
SPH_INSTANTIATE(2)
SPH_INSTANTIATE(3)
#undef SPH_INSTANTIATE

}  // namespace sph
