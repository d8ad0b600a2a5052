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
// threads axis.
Matrix load_matrix(const std::string& path, int threads_override);

// A matrix expands to at most this many cells (bad input beyond: a typo such as repeats 10000 on
// a product of long axes would otherwise take hours to expand and days to run).
inline constexpr long long max_matrix_cells = 10000;

// load_matrix on a parsed document: `path` names the matrix in errors and anchors its relative
// scenario paths; `load_scenario_file` reads each scenario (load_json_file; the fuzz target
// serves them from memory).
Matrix parse_matrix(const Json& doc, const std::string& path, int threads_override,
                    const std::function<Json(const std::string&)>& load_scenario_file);

// "I/N" with 1 <= I <= N: cells with index % N == I - 1. Throws InputError.
std::pair<int, int> parse_shard(const std::string& text);

struct MatrixOptions {
  std::string out_dir;
  bool resume = false;
  int shard = 1, shards = 1;
  bool progress = true;
  const std::atomic<int>* stop = nullptr;
};

// Runs the matrix's cells of this shard (skipping those with a valid result when resuming) and
// keeps matrix.json current. Returns the process exit status: 0 all cells of the shard ran (ok or
// diverged), 1 some failed, 128 + signal when interrupted.
int run_matrix(const Matrix& m, const MatrixOptions& o);

// The index as it stands on disk (cells' status from their result files).
Json matrix_index(const Matrix& m, const std::string& out_dir, bool interrupted,
                  const std::vector<std::pair<std::string, std::string>>& failures);

}  // namespace sph
