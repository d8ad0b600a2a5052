#include "benchmarks/memory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "common/input_error.hpp"
#include "common/setup.hpp"

namespace sph {

namespace {

// Bytes of the program itself (code, libraries, the OpenMP threads' stacks as touched, the JSON
// documents): the measured peak RSS of a whole 1,632-particle 2D run is 5.9 MB; rounded up.
constexpr double fixed_bytes = 8.0 * 1024 * 1024;
// The allocator's share beyond the arrays themselves (glibc's per-thread arenas keep what the
// threads' query buffers freed, vectors grow past their size): the arrays above plus the fixed
// part came to 0.99 of the measured peak RSS at the least (IISPH, 3D dam break) and 1.24 at the
// most, over thirteen runs of 6e4 to 1.6e6 fluid particles and four solvers (docs/cluster.md);
// with this factor the estimate is 1.09 to 1.35 times the measured peak.
constexpr double allocator_factor = 1.1;

template <int D>
MemoryEstimate estimate_dim(const Scenario& sc) {
  MemoryEstimate e;
  const ParticleCounts c = count_particles<D>(sc);
  e.fluid = c.fluid;
  e.boundary = c.boundary;
  const Real dx = Real(sc.resolved_spacing());
  e.neighbours = int(prototype_neighbours<D>(dx, 2 * dx).size());
  const double R = sizeof(Real), I = sizeof(Index), V = D * R, nf = e.neighbours;
  const double n = double(e.fluid), nb = double(e.boundary);
  // Fluid-boundary pairs: a boundary particle next to the fluid has about half a prototype's
  // neighbours in the fluid (the rest is wall); walls the fluid never touches have none.
  const double fb_pairs = std::min(n, nb) * nf / 2;
  const double fb = n > 0 ? fb_pairs / n : 0;
  // Verlet lists (neighbours.skin): the builds' candidates within h (1 + skin), (1 + skin)^D
  // times the pairs, beside the kept lists, their filter scratch and the build's positions.
  const double skin = sc.neighbour_skin, verlet = skin > 0 ? 1 : 0;
  const double grow = std::pow(1 + skin, D), nc = nf * grow, fbc = fb * grow;
  e.per_fluid = 2 * V + 2 * R + I   // x, v, rho, p, id
                + I + 8             // grid: sorted slot, build key
                + 2 * I             // ff and fb offsets
                + 3 * nc * I        // ff (or its candidates) indices, their query buffer, a reallocated copy
                + 2 * fbc * I       // fb (or its candidates) indices and their query buffer
                + verlet * ((nf + fb + nc) * I + 2 * I + V)  // kept ff, fb, the filter scratch, their offsets, x at the build
                + 3 * V + R         // a_other, a_pressure, pass scratch; the gradients' boundary sum
                + nf * R            // the step's dW/dr / r per fluid pair
                + fb * R            // ... and per fluid-boundary pair
                + fb * 2 * (I + R)  // the walls' transpose of fb: fluid index and weight (fill, copy)
                + 2 * V + 6 * R;    // the solver's own arrays (generic, see memory.hpp)
  // Boundary: x, volume, psi, sorted slot, and the boundary grid's query buffer, which first
  // holds the boundary-boundary lists (at most nf per particle).
  // The walls' pressure field adds an offset, the hydrostatic term, pr_b, the body and the
  // active list per boundary particle (common/walls.hpp).
  e.per_boundary = V + 2 * R + I + nc * I + 3 * I + 2 * R + I;
  // Grid cells of size h (1 + skin) over the container, at most 4 n + 4096 (neighbour_search.cpp).
  double cells = 1;
  for (int d = 0; d < D; ++d) cells *= std::floor((sc.container.max[d] - sc.container.min[d]) / (2 * double(dx) * (1 + skin))) + 3;
  cells = std::min(cells, 4 * n + 4096);
  e.grid = 2 * I * cells;
  e.fixed = fixed_bytes;
  e.bytes = e.fixed + allocator_factor * (e.per_fluid * n + e.per_boundary * nb + e.grid);
  return e;
}

double read_number_file(const std::string& path, bool* found) {
  std::ifstream in(path);
  std::string text;
  *found = false;
  if (!(in >> text) || text == "max") return std::numeric_limits<double>::infinity();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end) return std::numeric_limits<double>::infinity();
  *found = true;
  // cgroup v1 writes "no limit" as the largest page-aligned 63-bit number.
  return v >= 0x1p62 ? std::numeric_limits<double>::infinity() : v;
}

void take(MemoryLimit& l, double bytes, const std::string& source) {
  if (bytes < l.bytes) l.bytes = bytes, l.source = source;
}

// A positive integer from the environment, or 0.
long long env_count(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return 0;
  char* end = nullptr;
  const long long x = std::strtoll(v, &end, 10);
  return (*end == 0 && x > 0) ? x : 0;
}

void cgroup_limits(MemoryLimit& l) {
  std::ifstream in("/proc/self/cgroup");
  std::string line;
  while (std::getline(in, line)) {
    // "hierarchy:controllers:path"; v2 is "0::path".
    const size_t a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string controllers = line.substr(a + 1, b - a - 1);
    std::string path = line.substr(b + 1);
    std::string root, file;
    if (controllers.empty()) {
      root = "/sys/fs/cgroup", file = "memory.max";
    } else {
      bool memory = false;
      std::stringstream ss(controllers);
      for (std::string c; std::getline(ss, c, ',');) memory |= c == "memory";
      if (!memory) continue;
      root = "/sys/fs/cgroup/memory", file = "memory.limit_in_bytes";
    }
    // The limit that binds may be an ancestor's.
    while (true) {
      bool found = false;
      const std::string f = root + (path == "/" ? "" : path) + "/" + file;
      const double v = read_number_file(f, &found);
      if (found) take(l, v, f);
      if (path.empty() || path == "/") break;
      const size_t slash = path.rfind('/');
      path = slash == 0 || slash == std::string::npos ? "/" : path.substr(0, slash);
    }
  }
}

}  // namespace

MemoryEstimate estimate_memory(const Scenario& sc) {
  return sc.dimension == 2 ? estimate_dim<2>(sc) : estimate_dim<3>(sc);
}

MemoryLimit memory_limit() {
  MemoryLimit l;
  if (const char* cap = std::getenv("SPHBENCH_MEMORY_LIMIT"); cap && *cap) {
    char* end = nullptr;
    const double v = std::strtod(cap, &end);
    std::string unit(end);
    if (!unit.empty() && (unit.back() == 'B' || unit.back() == 'b')) unit.pop_back();
    if (unit.size() > 1 && unit.back() == 'i') unit.pop_back();
    double scale = -1;
    if (unit.empty()) scale = 1;
    else if (unit == "K" || unit == "k") scale = 0x1p10;
    else if (unit == "M" || unit == "m") scale = 0x1p20;
    else if (unit == "G" || unit == "g") scale = 0x1p30;
    else if (unit == "T" || unit == "t") scale = 0x1p40;
    if (end == cap || scale < 0 || !(v > 0) || !std::isfinite(v))
      throw InputError("SPHBENCH_MEMORY_LIMIT", "", std::string("expected a size in bytes such as 4G, 512M or 1000000, got '") + cap + "'");
    take(l, v * scale, "SPHBENCH_MEMORY_LIMIT");
  }
  {
    std::ifstream in("/proc/meminfo");
    std::string key;
    double kb = 0;
    std::string unit;
    while (in >> key >> kb) {
      std::getline(in, unit);
      if (key == "MemAvailable:") {
        take(l, kb * 1024, "MemAvailable in /proc/meminfo");
        break;
      }
    }
  }
  if (const long long mb = env_count("SLURM_MEM_PER_NODE")) {
    take(l, double(mb) * 0x1p20, "the Slurm job's memory, SLURM_MEM_PER_NODE=" + std::to_string(mb) + " MB");
  } else if (const long long per_cpu = env_count("SLURM_MEM_PER_CPU")) {
    long long cpus = env_count("SLURM_CPUS_ON_NODE");
    if (!cpus) cpus = env_count("SLURM_CPUS_PER_TASK");
    if (!cpus) cpus = 1;
    take(l, double(per_cpu) * double(cpus) * 0x1p20,
         "the Slurm job's memory, SLURM_MEM_PER_CPU=" + std::to_string(per_cpu) + " MB x " + std::to_string(cpus) + " CPUs");
  }
  cgroup_limits(l);
  return l;
}

std::string format_bytes(double bytes) {
  char buf[64];
  if (!std::isfinite(bytes)) return "unlimited";
  if (bytes >= 0x1p30) std::snprintf(buf, sizeof buf, "%.1f GiB", bytes / 0x1p30);
  else std::snprintf(buf, sizeof buf, "%.1f MiB", bytes / 0x1p20);
  return buf;
}

void check_memory(const Scenario& sc, const MemoryEstimate& e, const MemoryLimit& limit, const std::string& cell) {
  if (e.bytes <= limit.bytes) return;
  const std::string key = sc.particles ? "/particles" : "/spacing";
  throw InputError(sc.file, key, std::string("expected a run that fits in memory: ") + (cell.empty() ? "it" : "the cell " + cell) +
                                     " needs an estimated " + format_bytes(e.bytes) + " (" + std::to_string(e.fluid) +
                                     " fluid and " + std::to_string(e.boundary) + " boundary particles) but the limit is " +
                                     format_bytes(limit.bytes) + " (" + limit.source + ")");
}

}  // namespace sph
