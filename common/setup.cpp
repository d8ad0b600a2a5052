#include "common/setup.hpp"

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

}  // namespace

template <int D>
std::vector<Vec<D>> fill_box(const Box<D>& box, Real dx) {
  const auto n = fluid_counts(box, dx);
  std::vector<Vec<D>> out;
  Vec<D> start;
  for (int d = 0; d < D; ++d) start[d] = box.min[d] + (box.size()[d] - Real(n[d]) * dx) / 2 + dx / 2;
  for_lattice<D>(Eigen::Matrix<long long, D, 1>::Zero(), n, [&](const auto& k) {
    out.push_back(start + k.template cast<Real>() * dx);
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
      for (auto& o : obstacles) blocked |= o.outside_by(p) < Real(0.5) * s.dx * Real(0.999);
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
  for (auto& o : obstacles)
    for (auto& p : sample_obstacle<D>(o, s.dx, boundary_layers)) {
      s.boundary.x.push_back(p);
      if (lattice) s.boundary.volume.push_back(boundary_cell_volume<D>(o, s.dx));
    }
  s.init_boundary();
  s.update_neighbours();
  return s;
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
  template State<D> build_state<D>(const Scenario&);
SPH_INSTANTIATE(2)
SPH_INSTANTIATE(3)
#undef SPH_INSTANTIATE

}  // namespace sph
