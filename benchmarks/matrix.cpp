#include "benchmarks/matrix.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>

#include "common/result_io.hpp"

namespace sph {

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> known_tables = {"table1", "table2"};
const std::vector<std::string> known_plots = {"figure3", "figure4", "snapshots", "ablation"};

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum((unsigned char)c) || c == '.' || c == '_' || c == '-' || c == '=') ? c : '_';
  return out;
}

std::string value_text(const Json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// FNV-1a, for ids that would be too long to read.
std::string short_hash(const std::string& s) {
  unsigned long long h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", h);
  return std::string(buf, 8);
}

struct Axis {
  std::string name;
  std::vector<Json> values;
};

}  // namespace

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&]() -> std::pair<int, int> {
    throw InputError("--shard", "", "expected I/N with integers 1 <= I <= N (for example 2/4), got '" + text + "'");
  };
  if (slash == std::string::npos) return bad();
  try {
    size_t a = 0, b = 0;
    const std::string si = text.substr(0, slash), sn = text.substr(slash + 1);
    const int i = std::stoi(si, &a), n = std::stoi(sn, &b);
    if (a != si.size() || b != sn.size() || n < 1 || i < 1 || i > n) return bad();
    return {i, n};
  } catch (const std::logic_error&) {
    return bad();
  }
}

Matrix load_matrix(const std::string& path, int threads_override) {
  return parse_matrix(load_json_file(path), path, threads_override, load_json_file);
}

Matrix parse_matrix(const Json& doc, const std::string& path, int threads_override,
                    const std::function<Json(const std::string&)>& load_scenario_file) {
  JsonReader reader(doc, path);
  auto r = reader.root();
  Matrix m;
  m.file = path;
  const std::string schema = r.string("schema");
  if (schema != matrix_schema) r.fail("schema", std::string("expected \"") + matrix_schema + "\", got \"" + schema + "\"");
  m.name = r.string("name");
  if (m.name.empty()) r.fail("name", "expected a non-empty name");
  m.description = r.string_or("description", "");
  const Json& scen = r.raw("scenarios");
  if (!scen.is_array() || scen.empty()) r.fail("scenarios", "expected a non-empty array of scenario paths");
  std::vector<std::string> scenario_files;
  for (size_t k = 0; k < scen.size(); ++k) {
    if (!scen[k].is_string() || scen[k].get<std::string>().empty())
      throw InputError(path, "/scenarios/" + std::to_string(k), "expected a scenario path, got " + describe(scen[k]));
    fs::path p = scen[k].get<std::string>();
    if (p.is_relative()) p = fs::path(path).parent_path() / p;
    scenario_files.push_back(p.lexically_normal().string());
  }

  auto axes = r.object("axes");
  std::vector<Axis> list;
  std::vector<int> dims = {2, 3};
  std::vector<int> repeats = {0};
  for (const std::string& key : axes.keys()) {
    const Json& v = axes.raw(key);
    if (key == "repeats") {
      if (v.is_number_integer()) {
        const long long n = axes.integer("repeats", 1, 10000);
        repeats.clear();
        for (int k = 0; k < n; ++k) repeats.push_back(k);
        continue;
      }
    }
    if (!v.is_array()) axes.fail(key, "expected a non-empty array of values" + std::string(key == "repeats" ? " or a count" : "") + ", got " + describe(v));
    if (v.empty()) axes.fail(key, "expected a non-empty array of values, got an empty axis");
    for (size_t a = 0; a < v.size(); ++a)
      for (size_t b = a + 1; b < v.size(); ++b)
        if (v[a] == v[b]) axes.fail(key, "expected distinct values, got " + describe(v[a]) + " twice");
    auto each_int = [&](long long lo, long long hi) {
      std::vector<int> out;
      for (auto& e : v) {
        if (!e.is_number_integer() || e.get<long long>() < lo || e.get<long long>() > hi)
          axes.fail(key, "expected integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + describe(e));
        out.push_back(int(e.get<long long>()));
      }
      return out;
    };
    if (key == "dimension") {
      dims = each_int(2, 3);
    } else if (key == "repeats") {
      repeats = each_int(0, 1000000);
    } else if (key == "solver") {
      for (auto& e : v) {
        if (!e.is_string()) axes.fail(key, "expected solver names, got " + describe(e));
        if (!builtin_registry().find(e.get<std::string>()))
          axes.fail(key, "unknown solver '" + e.get<std::string>() + "', expected one of " + builtin_registry().names());
      }
      list.push_back({key, std::vector<Json>(v.begin(), v.end())});
    } else if (key == "particles") {
      each_int(1, max_particles);
      list.push_back({key, std::vector<Json>(v.begin(), v.end())});
    } else if (key == "threads") {
      each_int(1, 1024);
      if (threads_override <= 0) list.push_back({key, std::vector<Json>(v.begin(), v.end())});
    } else {
      if (key.find('.') == std::string::npos && key != "spacing" && key != "jitter" && key != "seed")
        axes.fail(key, "unknown axis '" + key + "', expected solver, particles, dimension, threads, repeats or a dotted parameter path such as time.end");
      list.push_back({key, std::vector<Json>(v.begin(), v.end())});
    }
  }
  m.axes = doc.at("axes");
  if (auto rep = r.optional_object("report")) {
    auto names = [&](const char* key, const std::vector<std::string>& known) {
      if (!rep->has(key)) return;
      const Json& a = rep->raw(key);
      if (!a.is_array()) rep->fail(key, "expected an array of names");
      for (auto& e : a) {
        std::string all;
        for (auto& k : known) all += (all.empty() ? "" : " | ") + k;
        if (!e.is_string() || std::find(known.begin(), known.end(), e.get<std::string>()) == known.end())
          rep->fail(key, "expected names among " + all + ", got " + describe(e));
      }
    };
    names("tables", known_tables);
    names("plots", known_plots);
    m.report = doc.at("report");
  }
  reader.finish();

  // Expansion: scenarios in file order, then axes in file order (the last varies fastest),
  // then repeats.
  std::map<std::string, int> seen;
  // Cells per scenario (of a kept dimension): the product of the axes, where a solver-specific
  // axis multiplies only its solver's cells, times the repeats. Saturates above the limit.
  const double limit = double(max_matrix_cells);
  double per_scenario = double(repeats.size());
  {
    double generic = 1, specific_all = 1;
    const Axis* solver_axis = nullptr;
    for (auto& ax : list) {
      if (ax.name == "solver") solver_axis = &ax;
      else if (ax.name.rfind("solver.", 0) == 0) specific_all *= double(ax.values.size());
      else generic *= double(ax.values.size());
    }
    double specific = specific_all;
    if (solver_axis) {
      specific = 0;
      for (auto& sv : solver_axis->values) {
        double p = 1;
        for (auto& ax : list)
          if (ax.name.rfind("solver.", 0) == 0 && ax.name != "solver" &&
              ax.name.substr(7, ax.name.find('.', 7) - 7) == sv.get<std::string>())
            p *= double(ax.values.size());
        specific += p;
      }
    }
    per_scenario *= std::min(generic, 2 * limit) * std::min(specific, 2 * limit);
  }
  for (size_t f = 0; f < scenario_files.size(); ++f) {
    const std::string& file = scenario_files[f];
    Json base;
    try {
      base = load_scenario_file(file);
    } catch (const InputError& e) {
      throw InputError(path, "/scenarios/" + std::to_string(f), "cannot load scenario: " + std::string(e.what()));
    }
    if (!base.is_object() || !base.contains("dimension") || !base["dimension"].is_number_integer())
      parse_scenario(base, file);  // throws the scenario's own error
    if (std::find(dims.begin(), dims.end(), base["dimension"].get<int>()) == dims.end()) continue;
    if (double(m.cells.size()) + per_scenario > limit)
      throw InputError(path, "/axes", "expected at most " + std::to_string(max_matrix_cells) + " cells, got at least " +
                                          std::to_string((long long)(double(m.cells.size()) + per_scenario)) +
                                          " (the scenarios times the axes' product times the repeats)");
    std::vector<size_t> k(list.size(), 0);
    while (true) {
      // The solver of this combination decides which solver-specific axes apply.
      std::string solver;
      for (size_t a = 0; a < list.size(); ++a)
        if (list[a].name == "solver") solver = list[a].values[k[a]].get<std::string>();
      bool duplicate_of_first = false;
      Json params = Json::object();
      Json doc_cell = base;
      int threads = threads_override > 0 ? threads_override : omp_get_max_threads();
      for (size_t a = 0; a < list.size(); ++a) {
        const Axis& ax = list[a];
        const Json& val = ax.values[k[a]];
        if (ax.name.rfind("solver.", 0) == 0 && ax.name != "solver") {
          const std::string target = ax.name.substr(7, ax.name.find('.', 7) - 7);
          const std::string chosen = solver.empty() ? "" : solver;
          if (!chosen.empty() && target != chosen) {
            if (k[a] != 0) duplicate_of_first = true;
            continue;
          }
        }
        params[ax.name] = val;
        if (ax.name == "solver") continue;
        if (ax.name == "threads") {
          threads = val.get<int>();
          continue;
        }
        set_dotted(doc_cell, ax.name, val, path);
      }
      if (!duplicate_of_first)
        for (int rep : repeats) {
          Json d = doc_cell;
          const long long seed = (d.contains("seed") && d["seed"].is_number_integer() ? d["seed"].get<long long>() : 0) + rep;
          d["seed"] = seed;
          RunSpec spec;
          try {
            spec = prepare_run(parse_scenario(d, file), solver, threads);
          } catch (const InputError& e) {
            // Name the matrix and the cell too: the value at fault may come from an axis.
            if (params.empty() && rep == 0) throw;
            std::string cell = params.dump();
            if (cell.size() > 200) cell = cell.substr(0, 197) + "...";
            throw InputError(path, "/axes", "the cell " + cell + (rep ? " repeat " + std::to_string(rep) : "") +
                                                " is bad input: " + e.what());
          }
          MatrixCell c;
          c.scenario_file = file;
          c.repeat = rep;
          c.parameters = params;
          c.parameters["solver"] = spec.solver;
          std::string id = spec.scenario.name + "-" + spec.solver;
          for (auto it = params.begin(); it != params.end(); ++it) {
            if (it.key() == "solver" || it.key() == "threads") continue;
            std::string key = it.key();
            const std::string prefix = "solver." + spec.solver + ".";
            if (key.rfind(prefix, 0) == 0) key = key.substr(prefix.size());
            id += "-" + key + "=" + value_text(it.value());
          }
          id += "-t" + std::to_string(threads) + "-r" + std::to_string(rep);
          id = sanitize(id);
          if (id.size() > 120) id = id.substr(0, 111) + "-" + short_hash(id);
          if (seen.count(id)) throw InputError(path, "/axes", "two cells share the id '" + id + "' (a scenario listed twice?)");
          seen[id] = 1;
          c.id = id;
          c.index = int(m.cells.size());
          c.spec = std::move(spec);
          m.cells.push_back(std::move(c));
        }
      // Advance the odometer: the last axis varies fastest.
      bool done = true;
      for (size_t a = list.size(); a-- > 0;) {
        if (++k[a] < list[a].values.size()) {
          done = false;
          break;
        }
        k[a] = 0;
      }
      if (done) break;
    }
  }
  if (m.cells.empty()) throw InputError(path, "/axes/dimension", "expected at least one cell: no scenario has a dimension on this axis");
  return m;
}

namespace {

// Status of a cell's result on disk: "missing" unless the file is a whole, readable result.
std::string result_status(const std::string& file, std::string* reason) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return "missing";
  try {
    const Json r = load_json_file(file);
    if (!r.is_object() || r.value("schema", "") != result_schema || !r.contains("status")) return "missing";
    if (reason && r.contains("reason")) *reason = r["reason"].get<std::string>();
    return r["status"].get<std::string>();
  } catch (const InputError&) {
    return "missing";
  }
}

}  // namespace

Json matrix_index(const Matrix& m, const std::string& out_dir, bool interrupted,
                  const std::vector<std::pair<std::string, std::string>>& failures) {
  Json idx;
  idx["schema"] = matrix_index_schema;
  idx["name"] = m.name;
  idx["description"] = m.description;
  idx["matrix_file"] = m.file;
  idx["context"] = run_context(m.cells.empty() ? 1 : m.cells.front().spec.threads);
  idx["axes"] = m.axes;
  if (!m.report.empty()) idx["report"] = m.report;
  Json cells = Json::array();
  bool complete = true;
  for (auto& c : m.cells) {
    Json j;
    j["id"] = c.id;
    j["index"] = c.index;
    j["scenario"] = c.spec.scenario.name;
    j["scenario_file"] = c.scenario_file;
    j["solver"] = c.spec.solver;
    j["dimension"] = c.spec.scenario.dimension;
    j["repeat"] = c.repeat;
    j["seed"] = c.spec.scenario.seed;
    j["threads"] = c.spec.threads;
    j["parameters"] = c.parameters;
    j["file"] = c.id + ".json";
    std::string reason;
    std::string status = result_status((fs::path(out_dir) / (c.id + ".json")).string(), &reason);
    if (status == "missing")
      for (auto& [id, why] : failures)
        if (id == c.id) status = "failed", reason = why;
    j["status"] = status;
    if (!reason.empty() && status != "ok") j["reason"] = reason;
    complete &= status != "missing" && status != "failed";
    cells.push_back(j);
  }
  idx["cells"] = cells;
  idx["complete"] = complete;
  idx["interrupted"] = interrupted;
  return idx;
}

int run_matrix(const Matrix& m, const MatrixOptions& o) {
  const std::string index_path = (fs::path(o.out_dir) / "matrix.json").string();
  check_writable(index_path, "--out-dir");
  std::vector<const MatrixCell*> todo;
  for (auto& c : m.cells) {
    if (c.index % o.shards != o.shard - 1) continue;
    if (o.resume) {
      const std::string st = result_status((fs::path(o.out_dir) / (c.id + ".json")).string(), nullptr);
      if (st == "ok" || st == "diverged") continue;
    }
    todo.push_back(&c);
  }
  // Temporary files of a run that was killed (SIGKILL) before its rename: never whole results.
  std::error_code ec;
  for (auto& e : fs::directory_iterator(o.out_dir, ec))
    if (e.path().filename().string().find(".json.tmp.") != std::string::npos) fs::remove(e.path(), ec);
  std::vector<std::pair<std::string, std::string>> failures;
  fs::create_directories(o.out_dir, ec);
  write_json_atomic(index_path, matrix_index(m, o.out_dir, false, failures));
  std::fprintf(stderr, "matrix %s: %zu cells, %zu to run in shard %d/%d%s\n", m.name.c_str(), m.cells.size(), todo.size(),
               o.shard, o.shards, o.resume ? " (resuming)" : "");
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  int ran = 0, failed = 0, diverged = 0;
  for (size_t k = 0; k < todo.size(); ++k) {
    const MatrixCell& c = *todo[k];
    RunSpec spec = c.spec;
    spec.out = (fs::path(o.out_dir) / (c.id + ".json")).string();
    spec.progress = o.progress;
    spec.stop = o.stop;
    char label[512];
    std::snprintf(label, sizeof label, "cell %zu/%zu %s:", k + 1, todo.size(), c.id.c_str());
    spec.progress_label = label;
    if (k > 0) {
      const double per_cell = std::chrono::duration<double>(Clock::now() - t0).count() / double(k);
      char sfx[64];
      std::snprintf(sfx, sizeof sfx, " (matrix ~%.0f s left)", per_cell * double(todo.size() - k));
      spec.progress_suffix = sfx;
    }
    try {
      Json result = run_simulation(spec);
      result["cell"] = {{"id", c.id}, {"index", c.index}, {"repeat", c.repeat}, {"parameters", c.parameters},
                        {"matrix", m.name}};
      write_json_atomic(spec.out, result);
      ++ran;
      diverged += result["status"] == "diverged";
    } catch (const Interrupted& i) {
      write_json_atomic(index_path, matrix_index(m, o.out_dir, true, failures));
      std::fprintf(stderr, "\nmatrix %s: interrupted by signal %d during cell %s (abandoned, not written); %d cells "
                   "finished; rerun with --resume to complete\n", m.name.c_str(), i.signal, c.id.c_str(), ran);
      return 128 + i.signal;
    } catch (const InputError& e) {
      failures.push_back({c.id, e.what()});
      ++failed;
    } catch (const std::exception& e) {
      failures.push_back({c.id, std::string("internal error: ") + e.what()});
      ++failed;
    }
    write_json_atomic(index_path, matrix_index(m, o.out_dir, false, failures));
  }
  std::printf("matrix %s: %d cells run (%d diverged, %d failed) in %.1f s\n", m.name.c_str(), ran, diverged, failed,
              std::chrono::duration<double>(Clock::now() - t0).count());
  std::printf("index: %s\n", index_path.c_str());
  return failed ? 1 : 0;
}

}  // namespace sph
