#pragma once
// Memory known before it is spent: a run's estimated peak resident memory from its exact
// particle counts (common/setup.hpp count_particles, nothing built), and the memory this process
// may use (the machine's MemAvailable, a Slurm job's memory, a cgroup's limit). `sphbench run`,
// every matrix cell and `sphbench check` refuse a run whose estimate exceeds the limit, before
// allocating anything.
//
// The estimate: bytes per fluid particle from the arrays a step holds at its peak (Real and
// Index sizes, dimension D, the prototype's neighbour count nf):
//   state          x, v, rho, p, id; the grid's sorted slots and its build key (long long)
//   lists          ff and fb: offsets + nf (resp. the fluid-boundary pairs) indices, the
//                  per-thread query buffers that hold a copy of them, and a list reallocated
//                  while the old one is alive (a step whose pair count grew)
//   solver         the shared a_other, a_pressure, pass scratch and the step's gradients
//                  (nf Reals and one vector), plus a generic figure for the solver's own arrays:
//                  two vectors and six Reals, the most any registered solver keeps (DFSPH: two
//                  vectors and four Reals; PCISPH: two and three; IISPH: one and four)
//   grid cells     cell starts and the counting sort's fill, per cell of the fluid's grid
//                  (at most the container's cells of size h, at most 4 n + 4096)
// per boundary particle x, volume, psi, sorted slot, and the boundary grid's query buffer; plus
// a fixed part (program, libraries, threads); the arrays' sum times an allocator factor of 1.1.
// Calibrated against measured peak RSS (docs/cluster.md gives the figures and the error).
#include <limits>
#include <string>

#include "common/scenario.hpp"

namespace sph {

struct MemoryEstimate {
  long long fluid = 0, boundary = 0;  // exact counts (count_particles)
  int neighbours = 0;                 // nf, the prototype particle's neighbours
  double per_fluid = 0;               // bytes per fluid particle
  double per_boundary = 0;            // bytes per boundary particle
  double grid = 0;                    // bytes of grid cells
  double fixed = 0;                   // bytes independent of the scene
  double bytes = 0;                   // the estimated peak resident memory
};

// Throws the scenario's InputError when no fluid particle remains.
MemoryEstimate estimate_memory(const Scenario& sc);

struct MemoryLimit {
  double bytes = std::numeric_limits<double>::infinity();
  std::string source;  // which limit binds, e.g. "MemAvailable in /proc/meminfo"
};

// The smallest of: SPHBENCH_MEMORY_LIMIT (bytes, or with a K/M/G/T suffix: a user's cap),
// MemAvailable (/proc/meminfo), a Slurm job's memory (SLURM_MEM_PER_NODE, or SLURM_MEM_PER_CPU
// times SLURM_CPUS_ON_NODE, else SLURM_CPUS_PER_TASK, else 1; in MB), and the memory limit of this
// process's cgroup and its ancestors (v2 memory.max, v1 memory.limit_in_bytes). Infinite when
// none is known. Throws InputError for a malformed SPHBENCH_MEMORY_LIMIT.
MemoryLimit memory_limit();

// Throws InputError naming the scenario file, its particles (or spacing) key, the estimate and
// the limit when e.bytes > limit.bytes. `cell` names a matrix cell ("" for a run).
void check_memory(const Scenario& sc, const MemoryEstimate& e, const MemoryLimit& limit, const std::string& cell = "");

// "1.5 GiB", "320.0 MiB".
std::string format_bytes(double bytes);

}  // namespace sph
