#pragma once
// Scenario matrices (sphbench.matrix/1): the cartesian product of a matrix's axes over its
// scenarios, one cell per point with a deterministic id, one result per cell written atomically,
// and the index matrix.json (sphbench.matrix_index/1) derived from the result files on disk.
//
// Axes: `solver` (names), `particles` (target counts), `dimension` (keeps the scenarios of these
// dimensions), `threads`, `repeats` (a count N -> repeats 0..N-1, or a list of indices; repeat r
// runs with seed = scenario seed + r), and any scenario or solver parameter by dotted path
// (`time.end`, `solver.pcisph_splash.error_term`). An axis `solver.<name>.<param>` applies only to
// cells whose solver is <name>; other solvers get one cell, without it.
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "benchmarks/driver.hpp"

namespace sph {

inline constexpr const char* matrix_schema = "sphbench.matrix/1";
inline constexpr const char* matrix_index_schema = "sphbench.matrix_index/1";

struct MatrixCell {
  std::string id;
  int index = 0;
  std::string scenario_file;
  int repeat = 0;
  Json parameters = Json::object();  // axis -> value, for every axis applied to this cell
  RunSpec spec;                      // fully resolved and checked
};

struct Matrix {
  std::string file, name, description;
  Json axes = Json::object();
  Json report = Json::object();
  std::vector<MatrixCell> cells;
};

// Loads, expands and checks every cell (scenario, overrides, solver parameters). Throws
// InputError naming the matrix or scenario file and the key. threads_override > 0 replaces the
// threads axis; default_threads > 0 is the thread count of cells without a threads axis
// (otherwise all hardware threads; `sphbench matrix` passes SLURM_CPUS_PER_TASK). A cell's id
// names its threads, so every process that reads one out-dir must resolve them alike.
Matrix load_matrix(const std::string& path, int threads_override, int default_threads = 0);

// A matrix expands to at most this many cells (bad input beyond: a typo such as repeats 10000 on
// a product of long axes would otherwise take hours to expand and days to run).
inline constexpr long long max_matrix_cells = 10000;

// load_matrix on a parsed document: `path` names the matrix in errors and anchors its relative
// scenario paths; `load_scenario_file` reads each scenario (load_json_file; the fuzz target
// serves them from memory).
Matrix parse_matrix(const Json& doc, const std::string& path, int threads_override,
                    const std::function<Json(const std::string&)>& load_scenario_file, int default_threads = 0);

// "I/N" with 1 <= I <= N: cells with index % N == I - 1. "slurm": this Slurm array task's
// share, I = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1 of N = SLURM_ARRAY_TASK_COUNT (a
// contiguous array with step 1, e.g. sbatch --array=1-4 or 0-3). Throws InputError, also when
// "slurm" is used outside an array task.
std::pair<int, int> parse_shard(const std::string& text);

struct MatrixOptions {
  std::string out_dir;
  bool resume = false;
  bool finalise = false;  // run nothing: clean up, write the index, report what is missing
  int shard = 1, shards = 1;
  bool progress = true;
  const std::atomic<int>* stop = nullptr;
};

// Runs the matrix's cells of this shard (skipping those with a valid result when resuming) and
// keeps matrix.json current. Returns the process exit status: 0 all cells of the shard ran (ok or
// diverged), 1 some failed, 128 + signal when interrupted. Throws InputError before writing
// anything when a cell's memory estimate exceeds the memory available (benchmarks/memory.hpp).
// With o.finalise: runs nothing, writes the index and returns 0 when every cell has a whole
// result, 1 otherwise (printing the indices of the cells still to run).
//
// Many processes may run shards into one out-dir at once (a Slurm array on a shared file
// system). The files are the truth: a cell's result <id>.json (written atomically, temporary
// <id>.json.tmp.<host>.<pid>, then rename), its failure <id>.failed (one line, the reason;
// removed once the cell has a result), and the index matrix.json derived from them, rewritten
// atomically under an exclusive lock on .matrix.lock after every cell, so that the last index
// written is never older than the last result. A killed process leaves at most a temporary
// file: a start removes those whose writer is gone (same host, process not alive) or that are
// over an hour old, never a live writer's.
int run_matrix(const Matrix& m, const MatrixOptions& o);

// The index as it stands on disk (cells' status from their result and failure files).
Json matrix_index(const Matrix& m, const std::string& out_dir, bool interrupted);

}  // namespace sph
