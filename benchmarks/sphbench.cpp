// sphbench: runs SPH pressure solvers on scenario files and writes versioned JSON results.
//   sphbench run SCENARIO [--solver S] [--set key=value]... [--threads T] [--out FILE]
//   sphbench matrix MATRIX [--out-dir DIR] [--resume | --finalise] [--shard I/N | --shard slurm] [--threads T]
//   sphbench list
//   sphbench check FILE [--solver S] [--set key=value]...
// Bad input: one line on standard error, exit status 2, nothing written.
#include <omp.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <csignal>

#include "benchmarks/driver.hpp"
#include "benchmarks/matrix.hpp"
#include "benchmarks/memory.hpp"
#include "common/setup.hpp"
#include "common/result_io.hpp"

#ifndef SPHBENCH_SOURCE_DIR
#define SPHBENCH_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;
using namespace sph;

namespace {

std::atomic<int> g_stop{0};
extern "C" void on_signal(int sig) { g_stop.store(sig); }

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

// Threads of a Slurm task (SLURM_CPUS_PER_TASK, set by sbatch --cpus-per-task), or 0.
int slurm_cpus_per_task() {
  const char* v = std::getenv("SLURM_CPUS_PER_TASK");
  if (!v || !*v) return 0;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  if (*end || n < 1 || n > 1024)
    throw InputError("SLURM_CPUS_PER_TASK", "", std::string("expected an integer in [1, 1024], got '") + v + "'");
  return int(n);
}

// Particle counts above which `check` does not build the state (its initial dt and density
// error need it): building 10^6 particles takes about a second and 0.5 GB.
constexpr long long check_build_limit = 1'000'000;

std::string default_out(const RunSpec& spec) {
  return "results/runs/" + spec.scenario.name + "-" + spec.solver + ".json";
}

int cmd_run(const std::string& file, const std::string& solver, const std::vector<std::string>& sets, int threads,
            std::string out, bool quiet) {
  Scenario sc = load_scenario(file, sets);
  RunSpec spec = prepare_run(std::move(sc), solver, threads);
  spec.out = out.empty() ? default_out(spec) : out;
  check_memory(spec.scenario, estimate_memory(spec.scenario), memory_limit());
  check_writable(spec.out, "--out");
  spec.progress = !quiet;
  spec.progress_label = spec.scenario.name + " [" + spec.solver + "]";
  spec.stop = &g_stop;
  Json result;
  try {
    result = run_simulation(spec);
  } catch (const Interrupted& i) {
    std::fprintf(stderr, "\nsphbench: interrupted by signal %d; no result written\n", i.signal);
    return 128 + i.signal;
  }
  write_json_atomic(spec.out, result);
  const Json& sum = result["summary"];
  const std::string status = result["status"].get<std::string>() +
                             (result["warnings"].empty() ? "" : " (" + std::to_string(result["warnings"].size()) + " warning)");
  std::printf("%s %s: status %s, %lld steps, sim_time %.4g s, %.1f fps, density_error_avg %.5f, iterations_avg %.2f\n",
              spec.scenario.name.c_str(), spec.solver.c_str(), status.c_str(),
              sum["steps"].get<long long>(), sum["sim_time"].get<double>(), sum["fps"].get<double>(),
              sum["density_error_avg"].get<double>(), sum["iterations_avg"].get<double>());
  if (result["status"] != "ok")
    std::printf("  reason: %s (at t = %.4g s)\n", result["reason"].get<std::string>().c_str(), result["failed_at"].get<double>());
  for (auto& w : result["warnings"]) std::printf("  warning: %s\n", w["message"].get<std::string>().c_str());
  std::printf("result: %s\n", spec.out.c_str());
  return 0;
}

int cmd_matrix(const std::string& file, const std::string& out_dir, bool resume, bool finalise, const std::string& shard,
               int threads, bool threads_given, bool quiet) {
  if (resume && finalise) throw InputError("--finalise", "", "expected --finalise (run nothing) or --resume (run what is missing), got both");
  if (finalise && !shard.empty()) throw InputError("--finalise", "", "expected no --shard: --finalise writes the index of the whole matrix");
  const auto [i, n] = shard.empty() ? std::pair<int, int>{1, 1} : parse_shard(shard);
  if (threads_given && (threads < 1 || threads > 1024))
    throw InputError("--threads", "", "expected an integer in [1, 1024], got " + std::to_string(threads));
  const Matrix m = load_matrix(file, threads_given ? threads : 0, slurm_cpus_per_task());
  MatrixOptions o;
  o.out_dir = out_dir.empty() ? "results/matrix/" + m.name : out_dir;
  o.resume = resume;
  o.finalise = finalise;
  o.shard = i;
  o.shards = n;
  o.progress = !quiet;
  o.stop = &g_stop;
  return run_matrix(m, o);
}

int cmd_list() {
  std::printf("solvers:\n");
  for (auto& s : builtin_registry().all()) {
    std::printf("  %s: %s\n", s.name.c_str(), s.description.c_str());
    for (auto& p : s.params) {
      std::string def = p.default_value.is_null() ? "auto" : p.default_value.dump();
      std::string choices;
      for (auto& c : p.choices) choices += (choices.empty() ? " (" : " | ") + c;
      if (!choices.empty()) choices += ")";
      std::printf("    %-20s default %-10s %s%s\n", p.name.c_str(), def.c_str(), p.doc.c_str(), choices.c_str());
    }
  }
  std::printf("bundled scenarios (%s/scenarios):\n", SPHBENCH_SOURCE_DIR);
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto& e : fs::directory_iterator(fs::path(SPHBENCH_SOURCE_DIR) / "scenarios", ec))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (auto& f : files) {
    try {
      Scenario sc = load_scenario(f.string());
      std::printf("  %-28s %dD  %s\n", f.filename().c_str(), sc.dimension, sc.description.c_str());
    } catch (const InputError& e) {
      std::printf("  %-28s (invalid: %s)\n", f.filename().c_str(), e.what());
    }
  }
  return 0;
}

int cmd_check(const std::string& file, const std::string& solver, const std::vector<std::string>& sets) {
  const Json doc = load_json_file(file);
  const std::string schema = doc.is_object() && doc.contains("schema") && doc["schema"].is_string() ? doc["schema"].get<std::string>() : "";
  if (schema.rfind("sphbench.matrix/", 0) == 0) {
    const Matrix m = load_matrix(file, 0, slurm_cpus_per_task());
    std::printf("%s: valid %s, %zu cells\n", file.c_str(), matrix_schema, m.cells.size());
    const MatrixCell* largest = nullptr;
    double largest_bytes = 0;
    for (auto& c : m.cells) {
      const MemoryEstimate e = estimate_memory(c.spec.scenario);
      if (e.bytes > largest_bytes) largest_bytes = e.bytes, largest = &c;
      std::printf("  %3d %s: %s, %s, %lld fluid + %lld boundary particles, ~%s, threads %d, seed %llu\n", c.index, c.id.c_str(),
                  c.scenario_file.c_str(), c.spec.solver.c_str(), e.fluid, e.boundary, format_bytes(e.bytes).c_str(),
                  c.spec.threads, c.spec.scenario.seed);
    }
    // The largest cell sizes a task's memory (scripts/slurm_submit.sh reads this line).
    const MemoryLimit limit = memory_limit();
    std::printf("memory: largest cell %s needs an estimated %s (%.0f bytes); the limit here is %s (%s)%s\n", largest->id.c_str(),
                format_bytes(largest_bytes).c_str(), largest_bytes, format_bytes(limit.bytes).c_str(),
                limit.source.empty() ? "none known" : limit.source.c_str(),
                largest_bytes > limit.bytes ? ": too large to run here" : "");
    if (!m.report.empty()) std::printf("report: %s\n", m.report.dump().c_str());
    return 0;
  }
  if (schema.rfind("sphbench.scenario/", 0) != 0)
    throw InputError(file, "/schema", std::string("expected \"") + scenario_schema + "\" (a scenario file), got " +
                                          (doc.is_object() && doc.contains("schema") ? describe(doc["schema"]) : std::string("none")));
  Scenario sc = load_scenario(file, sets);
  std::vector<std::string> solvers;
  if (!solver.empty()) solvers = {solver};
  else
    for (auto& s : builtin_registry().all()) solvers.push_back(s.name);
  // Counted, not built: the memory check comes before any allocation.
  const MemoryEstimate mem = estimate_memory(sc);
  const MemoryLimit limit = memory_limit();
  check_memory(sc, mem, limit);
  const bool build = mem.fluid + mem.boundary <= check_build_limit;
  Json out;
  out["file"] = file;
  out["name"] = sc.name;
  out["dimension"] = sc.dimension;
  out["fluid_particles"] = mem.fluid;
  out["boundary_particles"] = mem.boundary;
  out["memory"] = {{"estimated_peak_bytes", mem.bytes}, {"bytes_per_fluid_particle", mem.per_fluid},
                   {"bytes_per_boundary_particle", mem.per_boundary}, {"grid_bytes", mem.grid}, {"fixed_bytes", mem.fixed},
                   {"prototype_neighbours", mem.neighbours}, {"limit_bytes", std::isfinite(limit.bytes) ? Json(limit.bytes) : Json(nullptr)},
                   {"limit_source", limit.source}};
  Json per = Json::object();
  for (auto& name : solvers) {
    RunSpec spec = prepare_run(sc, name, omp_get_max_threads());
    if (build) {
      per[name] = describe_run(spec);
      // The arithmetic counts are the built ones (count_particles' contract).
      SPH_CHECK(per[name]["fluid_particles"].get<long long>() == mem.fluid &&
                    per[name]["boundary_particles"].get<long long>() == mem.boundary,
                "counted " + std::to_string(mem.fluid) + " fluid and " + std::to_string(mem.boundary) + " boundary particles, built " +
                    per[name]["fluid_particles"].dump() + " and " + per[name]["boundary_particles"].dump());
    } else {
      per[name] = {{"parameters", spec.parameters}};
    }
  }
  out["solvers"] = per;
  const double dx = sc.resolved_spacing();
  std::printf("%s: valid %s, %dD\n", file.c_str(), scenario_schema, sc.dimension);
  if (build)
    std::printf("  spacing %.6g m, support radius %.6g m, particle mass %.6g kg\n", per.begin().value()["spacing"].get<double>(),
                per.begin().value()["support_radius"].get<double>(), per.begin().value()["particle_mass"].get<double>());
  else
    std::printf("  spacing %.6g m, support radius %.6g m\n", dx, 2 * dx);
  std::printf("  fluid particles %lld, boundary particles %lld, end time %.4g s\n", mem.fluid, mem.boundary, sc.t_end);
  std::printf("  memory: estimated peak %s (%.0f B per fluid particle at %d neighbours, %.0f B per boundary particle); limit %s (%s)\n",
              format_bytes(mem.bytes).c_str(), mem.per_fluid, mem.neighbours, mem.per_boundary, format_bytes(limit.bytes).c_str(),
              limit.source.empty() ? "none known" : limit.source.c_str());
  for (auto it = per.begin(); it != per.end(); ++it) {
    if (build)
      std::printf("  %s: initial dt %.4g s (~%lld steps at that dt), parameters %s\n", it.key().c_str(),
                  it.value()["initial_dt"].get<double>(), it.value()["estimated_steps_at_initial_dt"].get<long long>(),
                  it.value()["parameters"].dump().c_str());
    else
      std::printf("  %s: parameters %s\n", it.key().c_str(), it.value()["parameters"].dump().c_str());
  }
  if (!build)
    std::printf("  (not built above %lld particles: no mass, initial dt or initial density error)\n", check_build_limit);
  std::printf("resolved: %s\n", out.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sphbench: a research harness for SPH pressure solvers (WCSPH, PCISPH, improved-splash PCISPH, IISPH, DFSPH).\n"
               "Runs scenario files and writes versioned JSON results (sphbench.result/1)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("sphbench ") + "0.1.0");

  std::string file, solver, out;
  std::vector<std::string> sets;
  int threads = omp_get_max_threads();
  bool quiet = false;

  auto* run = app.add_subcommand("run", "Run one scenario with one solver and write its result JSON");
  run->add_option("SCENARIO", file, "scenario file (sphbench.scenario/1)")->required();
  run->add_option("--solver", solver, "solver name (default: the first in the scenario's solver block, else wcsph); see `sphbench list`");
  run->add_option("--set", sets, "override a scenario value by dotted path, e.g. --set time.end=0.5 --set solver.wcsph.c=40 "
                                 "(value parsed as JSON, else a string; repeatable)");
  run->add_option("--threads", threads, "OpenMP threads (default: SLURM_CPUS_PER_TASK when set, else all hardware threads)");
  run->add_option("--out", out, "result file (default results/runs/<scenario>-<solver>.json)");
  run->add_flag("--quiet", quiet, "no progress line on standard error");

  std::string out_dir, shard;
  bool resume = false, finalise = false;
  auto* matrix = app.add_subcommand("matrix", "Run every cell of a scenario matrix: one result per cell and an index matrix.json");
  matrix->add_option("MATRIX", file, "matrix file (sphbench.matrix/1)")->required();
  matrix->add_option("--out-dir", out_dir, "folder for the cells' results and matrix.json (default results/matrix/<matrix name>)");
  matrix->add_flag("--resume", resume, "run only the cells without a whole result in the folder");
  matrix->add_flag("--finalise", finalise, "run nothing: remove stale temporary files, write matrix.json from the results on disk, "
                                           "list the cells still to run (exit 1 while any is missing or failed)");
  matrix->add_option("--shard", shard, "run slice I of N (I/N, 1 <= I <= N): cells whose index % N == I - 1; `slurm`: this "
                                       "Slurm array task's slice (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1 of "
                                       "SLURM_ARRAY_TASK_COUNT)");
  matrix->add_option("--threads", threads, "OpenMP threads for every cell, replacing the matrix's threads axis (default: "
                                           "SLURM_CPUS_PER_TASK when set, else all hardware threads, for cells without one)");
  matrix->add_flag("--quiet", quiet, "no progress line on standard error");

  auto* list = app.add_subcommand("list", "List solvers with their parameters and defaults, and the bundled scenarios");

  auto* check = app.add_subcommand("check", "Validate a scenario or matrix file and print what it resolves to (spacing, counts, dt; a matrix's cells)");
  check->add_option("FILE", file, "scenario file (sphbench.scenario/1) or matrix file (sphbench.matrix/1)")->required();
  check->add_option("--solver", solver, "describe only this solver (default: every registered solver)");
  check->add_option("--set", sets, "override a scenario value by dotted path, as for run");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "sphbench: %s (see sphbench --help)\n", e.what());
    return 2;
  }
  try {
    for (auto* sub : {run, check})
      if (*sub && sub->count("--solver") && solver.empty()) throw InputError("--solver", "", "expected a solver name, got an empty one");
    if (*run && run->count("--out") && out.empty()) throw InputError("--out", "", "expected a file path, got an empty one");
    install_signal_handlers();
    if (*run) {
      if (!run->count("--threads") && slurm_cpus_per_task() > 0) threads = slurm_cpus_per_task();
      return cmd_run(file, solver, sets, threads, out, quiet);
    }
    if (*matrix) {
      if (matrix->count("--out-dir") && out_dir.empty()) throw InputError("--out-dir", "", "expected a folder, got an empty one");
      if (matrix->count("--shard") && shard.empty()) throw InputError("--shard", "", "expected I/N, got an empty value");
      return cmd_matrix(file, out_dir, resume, finalise, shard, threads, matrix->count("--threads") > 0, quiet);
    }
    if (*list) return cmd_list();
    if (*check) return cmd_check(file, solver, sets);
  } catch (const InputError& e) {
    std::fprintf(stderr, "sphbench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sphbench: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
