#include "benchmarks/driver.hpp"

#include <omp.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>

#include "common/metrics.hpp"
#include "common/result_io.hpp"
#include "common/setup.hpp"
#include "common/sph_passes.hpp"
#include "common/vtk.hpp"

namespace sph {

namespace {

constexpr size_t max_series_points = 2000;
// The sensors' and gauges' series keep every measured step up to this many points (impact
// peaks last a few steps); beyond it, block means of consecutive steps (their stride is
// written beside them). The summary's sensor maxima are taken over every step.
constexpr size_t max_sensor_points = 20000;

// Per-step records of a run, turned into the summary, the windows and the series.
struct StepRow {
  double t_start = 0, dt = 0;
  int iterations = 0;
  double solver_error = 0;
  bool max_hit = false;
  double divergence_fraction = -1;
  int divergence_iterations = -1;  // dfsph's divergence solve (<0: none)
  int rejections = 0, rejected_iterations = 0;  // step rejection: failed solves of this step
  double divergence_error = 0;
  bool divergence_max_hit = false;
  PhaseSeconds seconds;
  bool measured = false;
  StepMetrics m;
  std::vector<double> wall_force;  // measured steps: the fluid's force per body, flattened (StepResult)
};

template <int D>
class Recorder final : public StepObserver<D> {
 public:
  Recorder(std::vector<Vec<D>> probes, std::optional<FrontGauge> front, std::vector<SensorPoint<D>> sensors,
           std::vector<Vec<D>> gauges, std::vector<bool> depth)
      : m_probes(std::move(probes)), m_front(front), m_sensors(std::move(sensors)), m_gauges(std::move(gauges)),
        m_depth(std::move(depth)) {}
  void observe(const State<D>& s, const DensityErrors& e) override {
    m_pending = measure_state(s, m_probes, e, m_front ? &*m_front : nullptr);
    for (auto& p : m_sensors) m_pending.sensor_pressure.push_back(sensor_pressure(s, p));
    for (size_t k = 0; k < m_gauges.size(); ++k)
      m_pending.gauge_height.push_back(m_depth[k] ? gauge_depth(s, m_gauges[k]) : gauge_height(s, m_gauges[k]));
    m_has_pending = true;
  }
  void add(const StepResult& r, double t_start) {
    StepRow row;
    row.t_start = t_start;
    row.dt = r.dt;
    row.iterations = r.pressure.iterations;
    row.solver_error = r.pressure.solver_error;
    row.max_hit = r.pressure.max_iterations_hit;
    row.divergence_fraction = r.pressure.divergence_fraction;
    row.divergence_iterations = r.pressure.divergence_iterations;
    row.rejections = r.pressure.rejections;
    row.rejected_iterations = r.pressure.rejected_iterations;
    row.divergence_error = r.pressure.divergence_error;
    row.divergence_max_hit = r.pressure.divergence_max_iterations_hit;
    row.seconds = r.seconds;
    if (m_has_pending) {
      row.measured = true;
      row.wall_force = r.wall_force;
      row.m = std::move(m_pending);
      m_has_pending = false;
    }
    rows.push_back(std::move(row));
  }
  std::vector<StepRow> rows;

 private:
  std::vector<Vec<D>> m_probes;
  std::optional<FrontGauge> m_front;
  std::vector<SensorPoint<D>> m_sensors;
  std::vector<Vec<D>> m_gauges;
  std::vector<bool> m_depth;  // per gauge: kind "depth" (gauge_depth), else the highest point
  StepMetrics m_pending;
  bool m_has_pending = false;
};

double safe_div(double a, double b) { return b > 0 ? a / b : 0.0; }

// The mechanical-energy check of a closed container with static walls, where kinetic plus
// potential energy can only fall (viscosity dissipates, the walls do no work; a WCSPH fluid
// that starts at rest density stores elastic energy only by taking it from these two). The
// reference is the initial mechanical energy above the container's lowest point along gravity,
// E0 = KE(0) + M |g| (height of the centre of mass). A rise of a fraction f of E0 is the energy
// of the whole fluid moving at sqrt(f) sqrt(2 E0 / M): for a tank at rest of depth H,
// sqrt(f g H), so f = 1% is the whole tank moving at a tenth of the shallow-water wave speed
// sqrt(g H). Healthy runs rise far less than that (measured on the bundled scenes, every solver
// at its defaults, docs/physics_notes.md); a solve that injects energy crosses it.
constexpr double energy_rise_warning = 0.01;

struct EnergyCheck {
  double rise = 0;      // largest E(t) - E(0) over the measured steps [J] (>= 0)
  double fraction = 0;  // rise / E0 (0 when E0 is 0)
  double reference = 0; // E0 [J]
};

// floor_potential: the potential energy the fluid would have at the container's lowest point.
EnergyCheck energy_check(const std::vector<StepRow>& rows, double floor_potential) {
  EnergyCheck c;
  const StepRow* first = nullptr;
  for (auto& r : rows) {
    if (!r.measured) continue;
    const double e = r.m.kinetic_energy + r.m.potential_energy;
    if (!first) {
      first = &r;
      c.reference = e - floor_potential;
      continue;
    }
    c.rise = std::max(c.rise, e - (first->m.kinetic_energy + first->m.potential_energy));
  }
  c.fraction = c.reference > 0 ? c.rise / c.reference : 0.0;
  return c;
}

Json summarise(const std::vector<StepRow>& rows, double sim_time, double wall) {
  PhaseSeconds total;
  double de_avg = 0, de_max = 0, de_abs = 0, de_signed = 0, de_interior = 0, interior_share = 0, de_peak = 0,
         splash_max = 0, it_sum = 0, err_sum = 0;
  int it_max = 0, hits = 0, div_steps = 0, div_hits = 0, rejections = 0, rejected_iterations = 0;
  double div_sum = 0;
  size_t measured = 0;
  for (auto& r : rows) {
    total += r.seconds;
    it_sum += r.iterations;
    err_sum += r.solver_error;
    it_max = std::max(it_max, r.iterations);
    hits += r.max_hit ? 1 : 0;
    rejections += r.rejections;
    rejected_iterations += r.rejected_iterations;
    if (r.divergence_iterations >= 0) {
      ++div_steps;
      div_sum += r.divergence_iterations;
      div_hits += r.divergence_max_hit ? 1 : 0;
    }
    if (!r.measured) continue;
    ++measured;
    de_avg += r.m.density.avg;
    de_max += r.m.density.max;
    de_abs += r.m.density.abs;
    de_signed += r.m.density.signed_;
    de_interior += r.m.interior.error;
    interior_share += r.m.interior.fraction;
    de_peak = std::max(de_peak, r.m.density.max);
    splash_max = std::max(splash_max, r.m.splash_fraction);
  }
  const double nm = double(std::max<size_t>(measured, 1));
  const double steps = double(rows.size());
  const double solver_wall = total.solver();
  Json s;
  s["steps"] = rows.size();
  s["measured_steps"] = measured;
  s["sim_time"] = sim_time;
  s["wall_s"] = wall;
  s["fps"] = safe_div(steps, solver_wall);
  s["realtime_factor"] = safe_div(sim_time, solver_wall);
  s["dt_avg"] = safe_div(sim_time, steps);
  s["density_error_avg"] = de_avg / nm;
  s["density_error_max"] = de_max / nm;
  s["density_error_abs"] = de_abs / nm;
  s["density_error_signed"] = de_signed / nm;
  s["density_error_interior"] = de_interior / nm;  // common/metrics.hpp interior_density_error
  s["interior_fraction"] = interior_share / nm;
  s["density_error_max_peak"] = de_peak;
  s["iterations_avg"] = safe_div(it_sum, steps);
  s["iterations_max"] = it_max;
  s["max_iterations_hit"] = hits;
  s["solver_error_avg"] = safe_div(err_sum, steps);
  s["rejected_solves"] = rejections;
  s["rejected_iterations"] = rejected_iterations;
  if (div_steps > 0) {  // a solver with a divergence solve (dfsph)
    s["divergence_iterations_avg"] = safe_div(div_sum, div_steps);
    s["divergence_max_iterations_hit"] = div_hits;
  }
  s["splash_fraction_max"] = splash_max;
  s["phase_seconds"] = {{"neighbour_search", total.neighbour_search}, {"non_pressure", total.non_pressure},
                        {"pressure_solve", total.pressure_solve}, {"integrate", total.integrate},
                        {"measure", total.measure}};
  return s;
}

Json windows(const std::vector<StepRow>& rows, double t_end, int samples) {
  Json out = Json::array();
  for (int w = 0; w < samples; ++w) {
    const double a = t_end * w / samples, b = t_end * (w + 1) / samples;
    double wall = 0, de = 0, dm = 0, it = 0, splash = 0, di = 0;
    size_t n = 0, nm = 0;
    for (auto& r : rows) {
      const int k = std::min(samples - 1, int(std::floor(r.t_start / t_end * samples)));
      if (k != w) continue;
      ++n;
      wall += r.seconds.solver();
      it += r.iterations;
      if (r.measured) {
        ++nm;
        de += r.m.density.avg;
        di += r.m.interior.error;
        dm = std::max(dm, r.m.density.max);
        splash = std::max(splash, r.m.splash_fraction);
      }
    }
    Json j;
    j["window"] = w + 1;
    j["t_start"] = a;
    j["t_end"] = b;
    j["steps"] = n;
    j["measured_steps"] = nm;  // 0: the window's density error and splash are not measured
    j["fps"] = safe_div(double(n), wall);
    j["density_error_avg"] = nm ? de / double(nm) : 0.0;
    j["density_error_max"] = dm;
    j["density_error_interior"] = nm ? di / double(nm) : 0.0;
    j["iterations_avg"] = n ? it / double(n) : 0.0;
    j["splash_fraction_max"] = splash;
    out.push_back(j);
  }
  return out;
}

// The flattened per-body forces of one row as a list of vectors [[fx, fy(, fz)], ...].
// The summary's tail: the last fifth of the run (the validation's averaging window).
constexpr double tail_fraction = 0.2;
// The tail's standard errors: batch means over this many equal-time batches of the tail. They
// hold while a batch (a fiftieth of the run: 40 ms of a 2 s tank) outlasts the signal's
// correlation time: the incompressible solvers' floor pressure decorrelates within 5-28 steps,
// 3-17 ms, on the bundled tanks at 20 and 40 rows (integrated autocorrelation of the series).
constexpr int tail_batches = 10;

// Standard error of a dt-weighted mean from its batches' means (each batch's time weight w):
// sqrt(sum w (m - M)^2 / ((B - 1) sum w) / B) over the B batches that hold a step; 0 below two.
double batch_standard_error(const std::vector<double>& sum, const std::vector<double>& weight) {
  double tw = 0, tm = 0;
  int b = 0;
  for (size_t k = 0; k < sum.size(); ++k)
    if (weight[k] > 0) tw += weight[k], tm += sum[k], ++b;
  if (b < 2) return 0.0;
  const double mean = tm / tw;
  double var = 0;
  for (size_t k = 0; k < sum.size(); ++k)
    if (weight[k] > 0) var += weight[k] * (sum[k] / weight[k] - mean) * (sum[k] / weight[k] - mean);
  return std::sqrt(var / ((b - 1) * tw) / b);
}

Json body_vectors(const std::vector<double>& f, int dim) {
  Json out = Json::array();
  for (size_t k = 0; k + size_t(dim) <= f.size(); k += size_t(dim))
    out.push_back(std::vector<double>(f.begin() + long(k), f.begin() + long(k) + dim));
  return out;
}

Json series(const std::vector<StepRow>& rows, size_t probes, int dim) {
  std::vector<const StepRow*> m;
  for (auto& r : rows)
    if (r.measured) m.push_back(&r);
  const size_t stride = std::max<size_t>(1, (m.size() + max_series_points - 1) / max_series_points);
  Json s;
  const char* keys[] = {"t", "dt", "iterations", "solver_error", "density_error_avg", "density_error_abs",
                        "density_error_signed", "density_error_max", "density_error_interior", "splash_fraction",
                        "kinetic_energy",
                        "potential_energy", "v_max", "step_wall_s"};
  for (auto k : keys) s[k] = Json::array();
  s["probe_pressure"] = Json::array();
  s["wall_force"] = Json::array();
  s["rejections"] = Json::array();
  bool has_div = false, has_front = false;
  bool has_div_solve = false;
  for (auto* r : m) has_div |= r->divergence_fraction >= 0;
  for (auto* r : m) has_div_solve |= r->divergence_iterations >= 0;
  for (auto* r : m) has_front |= r->m.has_front;
  if (has_div) s["divergence_fraction"] = Json::array();
  if (has_div_solve) s["divergence_iterations"] = Json::array(), s["divergence_error"] = Json::array();
  if (has_front) s["front_x"] = Json::array(), s["column_height"] = Json::array();
  for (size_t k = 0; k < m.size(); k += stride) {
    const StepRow& r = *m[k];
    s["t"].push_back(r.t_start);
    s["dt"].push_back(r.dt);
    s["iterations"].push_back(r.iterations);
    s["solver_error"].push_back(r.solver_error);
    s["density_error_avg"].push_back(r.m.density.avg);
    s["density_error_abs"].push_back(r.m.density.abs);
    s["density_error_signed"].push_back(r.m.density.signed_);
    s["density_error_interior"].push_back(r.m.interior.error);
    s["density_error_max"].push_back(r.m.density.max);
    s["splash_fraction"].push_back(r.m.splash_fraction);
    s["kinetic_energy"].push_back(r.m.kinetic_energy);
    s["potential_energy"].push_back(r.m.potential_energy);
    s["v_max"].push_back(r.m.v_max);
    s["step_wall_s"].push_back(r.seconds.solver());
    s["probe_pressure"].push_back(r.m.probe_pressure);
    s["wall_force"].push_back(body_vectors(r.wall_force, dim));
    s["rejections"].push_back(r.rejections);
    if (has_div) s["divergence_fraction"].push_back(r.divergence_fraction);
    if (has_div_solve) s["divergence_iterations"].push_back(r.divergence_iterations), s["divergence_error"].push_back(r.divergence_error);
    if (has_front) s["front_x"].push_back(r.m.front_x), s["column_height"].push_back(r.m.column_height);
  }
  s["stride"] = stride;
  (void)probes;
  return s;
}

// series.sensors or series.gauges: {t, stride, <name>: [...]} over every measured step, block
// means of `stride` consecutive steps beyond max_sensor_points (see there). `pick` gives a row's
// values (the sensors' pressures or the gauges' heights).
template <class Pick>
Json named_series(const std::vector<StepRow>& rows, const std::vector<std::string>& names, Pick pick) {
  std::vector<const StepRow*> m;
  for (auto& r : rows)
    if (r.measured && pick(r).size() == names.size()) m.push_back(&r);
  const size_t stride = std::max<size_t>(1, (m.size() + max_sensor_points - 1) / max_sensor_points);
  Json s;
  s["t"] = Json::array();
  s["stride"] = stride;
  for (auto& n : names) s[n] = Json::array();
  for (size_t k = 0; k < m.size(); k += stride) {
    const size_t end = std::min(m.size(), k + stride);
    double t = 0;
    std::vector<double> v(names.size(), 0.0);
    for (size_t j = k; j < end; ++j) {
      t += m[j]->t_start;
      for (size_t c = 0; c < names.size(); ++c) v[c] += pick(*m[j])[c];
    }
    const double n = double(end - k);
    s["t"].push_back(t / n);
    for (size_t c = 0; c < names.size(); ++c) s[names[c]].push_back(v[c] / n);
  }
  return s;
}

// summary.sensors or summary.gauges: {<name>: {max, t_max}} over every measured step.
template <class Pick>
Json named_maxima(const std::vector<StepRow>& rows, const std::vector<std::string>& names, Pick pick) {
  Json out = Json::object();
  for (size_t c = 0; c < names.size(); ++c) {
    double best = -std::numeric_limits<double>::infinity(), t_best = 0;
    for (auto& r : rows)
      if (r.measured && pick(r).size() == names.size() && pick(r)[c] > best) best = pick(r)[c], t_best = r.t_start;
    out[names[c]] = {{"max", std::isfinite(best) ? best : 0.0}, {"t_max", t_best}};
  }
  return out;
}

Json data_json(const std::optional<DataRef>& d, bool windows) {
  if (!d) return nullptr;
  Json j = {{"file", d->file}, {"path", d->path}, {"time", d->time}, {"value", d->value}, {"units", d->units}};
  if (windows) {
    j["impact"] = d->impact.empty() ? Json(nullptr) : Json(d->impact);
    j["plateau"] = d->plateau.empty() ? Json(nullptr) : Json(d->plateau);
  }
  return j;
}

}  // namespace

TimeStepRule time_rule(const Scenario& sc) {
  TimeStepRule rule;
  rule.fixed = sc.fixed_dt.has_value();
  rule.dt_fixed = Real(sc.fixed_dt.value_or(0));
  rule.cfl = Real(sc.cfl);
  rule.dt_max = Real(sc.dt_max);
  rule.adapt_iterations = sc.adapt_iterations;
  rule.iterations_low = sc.iterations_low;
  rule.iterations_high = sc.iterations_high;
  rule.max_rejections = sc.max_rejections;
  rule.reject_compression = sc.reject_compression;
  return rule;
}

namespace {

template <int D>
std::unique_ptr<Solver<D>> make_solver(const RunSpec& spec, const State<D>& s) {
  const SolverInfo* info = builtin_registry().find(spec.solver);
  SPH_CHECK(info, "solver resolved but not registered");
  if constexpr (D == 2) return info->make2(spec.parameters, s, spec.scenario);
  else return info->make3(spec.parameters, s, spec.scenario);
}

Json run_block(const RunSpec& spec, const Json& solver_params, long long fluid, long long boundary, double dx,
               double mass, Index proto) {
  const Scenario& sc = spec.scenario;
  Json r;
  r["scenario"] = {{"name", sc.name}, {"file", sc.file}, {"description", sc.description}};
  r["solver"] = spec.solver;
  r["parameters"] = solver_params;
  r["dimension"] = sc.dimension;
  r["spacing"] = dx;
  r["support_radius"] = 2 * dx;
  r["particle_mass"] = mass;
  r["prototype_neighbours"] = proto;
  r["fluid_particles"] = fluid;
  r["boundary_particles"] = boundary;
  r["seed"] = sc.seed;
  r["boundary"] = {{"volume", sc.boundary_volume}, {"pressure", sc.boundary_pressure}, {"slip", sc.boundary_slip}, {"layers", boundary_layers}};
  r["jitter"] = sc.jitter;
  r["neighbours"] = {{"skin", sc.neighbour_skin}};
  r["physics"] = {{"rest_density", sc.rest_density}, {"gravity", sc.gravity}, {"viscosity", sc.viscosity},
                  {"kernel", kernel_name(sc.kernel)}, {"pressure_gradient", sc.pressure_gradient}};
  Json t = {{"end", sc.t_end}, {"cfl", sc.cfl}, {"dt_max", sc.dt_max},
            {"adapt", sc.adapt_iterations ? "iterations" : "none"}, {"iterations_low", sc.iterations_low},
            {"iterations_high", sc.iterations_high}, {"max_rejections", sc.max_rejections},
            {"reject_compression", sc.reject_compression}};
  t["dt"] = sc.fixed_dt ? Json(*sc.fixed_dt) : Json("cfl");
  r["time"] = t;
  r["measure"] = {{"samples", sc.samples}, {"every", sc.every}, {"probes", sc.probes}, {"snapshots", sc.snapshots}};
  if (sc.front) r["measure"]["front"] = {{"axis", sc.front->axis}, {"wall", sc.front->wall}};
  r["measure"]["reference_length"] = sc.reference_length ? Json(*sc.reference_length) : Json(nullptr);
  r["measure"]["sensors"] = Json::array();
  for (auto& p : sc.sensors)
    r["measure"]["sensors"].push_back({{"name", p.name}, {"at", p.at}, {"size", p.size}, {"data", data_json(p.data, true)}});
  r["measure"]["gauges"] = Json::array();
  for (auto& g : sc.gauges)
    r["measure"]["gauges"].push_back({{"name", g.name}, {"at", g.at}, {"kind", g.kind}, {"data", data_json(g.data, false)}});
  // The geometry, so that a reader can relate the measurements to it (e.g. the column width).
  r["container"] = {{"min", sc.container.min}, {"max", sc.container.max}};
  r["obstacles"] = Json::array();
  for (auto& b : sc.obstacles) r["obstacles"].push_back({{"min", b.min}, {"max", b.max}});
  r["fluid"] = Json::array();
  for (auto& b : sc.fluid) r["fluid"].push_back({{"min", b.min}, {"max", b.max}, {"velocity", b.velocity}});
  return r;
}

// The result file's path without its .json.
std::string result_stem(const std::string& out) {
  std::string base = out;
  if (base.size() > 5 && base.substr(base.size() - 5) == ".json") base.resize(base.size() - 5);
  return base;
}

std::string snapshot_path(const std::string& out, double t) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "t%09.5f.vtp", t);
  return result_stem(out) + ".snapshots/" + buf;
}

class Progress {
 public:
  explicit Progress(const RunSpec& spec)
      : m_on(spec.progress), m_label(spec.progress_label), m_suffix(spec.progress_suffix), m_tty(::isatty(2)) {}
  void update(double t, double t_end, long long steps, double solver_wall, double elapsed, bool force = false) {
    if (!m_on) return;
    const double interval = m_tty ? 0.25 : 10.0;
    if (!force && elapsed - m_last < interval) return;
    m_last = elapsed;
    // The final line (force) ends the run: nothing is left, even when it stopped early.
    const double left = force || t <= 0 || t >= t_end ? 0.0 : elapsed * (t_end - t) / t;
    std::fprintf(stderr, "%s%s t = %.3f / %.3f s, step %lld, %.1f fps, %.0f s left%s%s", m_tty ? "\r\033[K" : "",
                 m_label.c_str(), t, t_end, steps, solver_wall > 0 ? steps / solver_wall : 0.0, left, m_suffix.c_str(),
                 m_tty ? "" : "\n");
    std::fflush(stderr);
  }
  void done() {
    if (m_on && m_tty) std::fprintf(stderr, "\n");
  }

 private:
  bool m_on;
  std::string m_label, m_suffix;
  bool m_tty;
  double m_last = -1e9;
};

template <int D>
Json run_dim(const RunSpec& spec) {
  const Scenario& sc = spec.scenario;
  set_threads(spec.threads);
  Json result;
  result["schema"] = result_schema;
  result["context"] = run_context(spec.threads);
  State<D> s = build_state<D>(sc);
  auto solver = make_solver<D>(spec, s);
  result["run"] = run_block(spec, solver->parameters(), s.fluid.size(), s.boundary.size(), s.dx, s.mass,
                            s.prototype_neighbours);
  std::vector<Vec<D>> probes;
  for (auto& p : sc.probes) probes.push_back(to_vec<D>(p));
  std::optional<FrontGauge> front;
  if (sc.front) front = FrontGauge{sc.front->axis, sc.front->wall};
  std::vector<SensorPoint<D>> sensors;
  std::vector<std::string> sensor_names, gauge_names;
  for (auto& p : sc.sensors) sensors.push_back({to_vec<D>(p.at), p.size, p.face_axis}), sensor_names.push_back(p.name);
  std::vector<Vec<D>> gauges;
  std::vector<bool> depth;
  for (auto& g : sc.gauges) gauges.push_back(to_vec<D>(g.at)), gauge_names.push_back(g.name), depth.push_back(g.kind == "depth");
  Recorder<D> rec(probes, front, sensors, gauges, depth);
  const TimeStepRule base_rule = time_rule(sc);
  Progress progress(spec);
  using Clock = std::chrono::steady_clock;
  const long long builds_before = s.neighbour_builds;
  const auto t0 = Clock::now();
  std::string status = "ok", reason;
  double failed_at = 0;
  size_t next_snapshot = 0;
  std::vector<double> snaps = sc.snapshots;
  std::sort(snaps.begin(), snaps.end());
  Json snapshot_files = Json::array();
  double solver_wall = 0;
  std::vector<CollectionEntry> collection;  // the .pvd's entries, rewritten after each snapshot
  // Steps end exactly on the snapshot times and on time.end (TimeStepRule::t_stop); a stop that
  // lies less than stop_merge_fraction of the last step ahead (two stops closer than that) counts
  // as reached, instead of a degenerate step to it.
  double last_dt = 0;
  auto reached = [&](double t_stop) { return s.t >= t_stop - stop_merge_fraction * last_dt; };
  auto write_snapshots = [&] {
    while (next_snapshot < snaps.size() && reached(snaps[next_snapshot])) {
      if (!spec.out.empty()) {
        const std::string path = snapshot_path(spec.out, snaps[next_snapshot]);
        write_file_atomic(path, vtp_snapshot(s));
        const std::string file =
            std::filesystem::path(path).lexically_relative(std::filesystem::path(spec.out).parent_path()).string();
        snapshot_files.push_back({{"time", snaps[next_snapshot]}, {"sim_time", s.t}, {"file", file}});
        collection.push_back({s.t, file});
        write_file_atomic(result_stem(spec.out) + ".pvd", pvd_collection(collection));
      }
      ++next_snapshot;
    }
  };
  write_snapshots();
  while (!reached(sc.t_end)) {
    if (spec.stop && spec.stop->load()) throw Interrupted{spec.stop->load()};
    const double t_start = s.t;
    const bool measured = s.step % sc.every == 0;
    TimeStepRule rule = base_rule;
    rule.t_stop = next_snapshot < snaps.size() ? std::min(snaps[next_snapshot], sc.t_end) : sc.t_end;
    const StepResult r = solver->step(s, rule, measured ? &rec : nullptr);
    if (r.diverged) {
      status = "diverged";
      reason = r.reason;
      failed_at = t_start;
      break;
    }
    rec.add(r, t_start);
    last_dt = r.dt;
    solver_wall += r.seconds.solver();
    write_snapshots();
    progress.update(s.t, sc.t_end, s.step, solver_wall, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  progress.update(s.t, sc.t_end, s.step, solver_wall, wall, true);
  progress.done();
  result["status"] = status;
  if (status != "ok") {
    result["reason"] = reason;
    result["failed_at"] = failed_at;
  }
  result["summary"] = summarise(rec.rows, s.t, wall);
  // The steps that rebuilt the neighbour lists (every step without neighbours.skin).
  result["summary"]["neighbour_builds"] = s.neighbour_builds - builds_before;
  // The lowest point of the container along gravity: max over the box of g . x.
  double g_dot_floor = 0;
  for (int k = 0; k < D; ++k)
    g_dot_floor += std::max(double(s.gravity[k]) * s.container.min[k], double(s.gravity[k]) * s.container.max[k]);
  const EnergyCheck energy = energy_check(rec.rows, -double(s.mass) * double(s.fluid.size()) * g_dot_floor);
  result["summary"]["energy_reference"] = energy.reference;
  result["summary"]["energy_rise_max"] = energy.rise;
  result["summary"]["energy_rise_fraction"] = energy.fraction;
  Json warnings = Json::array();
  if (energy.fraction > energy_rise_warning) {
    std::ostringstream w;
    w << "mechanical energy rose by " << 100 * energy.fraction << "% of its initial value above the floor (limit "
      << 100 * energy_rise_warning << "%) in a closed container with static walls: the solve injected energy";
    warnings.push_back({{"kind", "energy_rise"}, {"message", w.str()}});
  }
  result["warnings"] = warnings;
  result["samples"] = windows(rec.rows, sc.t_end, sc.samples);
  result["series"] = series(rec.rows, probes.size(), D);
  const auto sensor_values = [](const StepRow& r) -> const std::vector<double>& { return r.m.sensor_pressure; };
  const auto gauge_values = [](const StepRow& r) -> const std::vector<double>& { return r.m.gauge_height; };
  if (!sensor_names.empty()) {
    result["series"]["sensors"] = named_series(rec.rows, sensor_names, sensor_values);
    result["summary"]["sensors"] = named_maxima(rec.rows, sensor_names, sensor_values);
  }
  if (!gauge_names.empty()) {
    result["series"]["gauges"] = named_series(rec.rows, gauge_names, gauge_values);
    result["summary"]["gauges"] = named_maxima(rec.rows, gauge_names, gauge_values);
  }
  // The fluid's force on each body, mean over the measured steps, beside the fluid's weight.
  {
    std::vector<double> mean(size_t(s.boundary.bodies) * D, 0.0);
    size_t nm = 0;
    for (auto& r : rec.rows)
      if (r.measured && r.wall_force.size() == mean.size()) {
        ++nm;
        for (size_t k = 0; k < mean.size(); ++k) mean[k] += r.wall_force[k];
      }
    for (auto& v : mean) v /= double(std::max<size_t>(nm, 1));
    Json names = Json::array({"container"});
    for (Index k = 1; k < s.boundary.bodies; ++k) names.push_back("obstacle " + std::to_string(k));
    result["summary"]["wall_force"] = {{"bodies", names}, {"mean", body_vectors(mean, D)}};
    // The last fifth of the run: time averages over every measured step, each weighted by its
    // dt (the series are decimated, and the incompressible solvers' pressure changes from step
    // to step with the iteration count and the step: a decimated or per-step mean aliases; the
    // time average of the wall force is what the fluid's momentum balance fixes).
    // Beside the means: each probe's and each force component's range over the tail, the
    // kinetic energy's time average over the tail and over the window of the same length before
    // it (decaying: below 1), and the largest speed of the last measured step; a digest of the
    // result (series removed) keeps what the tank-at-rest validation reads.
    const double t_from = (1 - tail_fraction) * s.t, t_before = (1 - 2 * tail_fraction) * s.t;
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> tail_force(mean.size(), 0.0), tail_probe(probes.size(), 0.0);
    std::vector<double> force_min(mean.size(), inf), force_max(mean.size(), -inf);
    std::vector<double> probe_min(probes.size(), inf), probe_max(probes.size(), -inf);
    size_t nt = 0;
    double tw = 0, ke = 0, ke_before = 0, tw_before = 0, v_last = 0;
    // Per batch of the tail: the time weight and the dt-weighted sums of each probe and force component.
    std::vector<double> batch_w(tail_batches, 0.0);
    std::vector<std::vector<double>> batch_probe(probes.size(), std::vector<double>(tail_batches, 0.0));
    std::vector<std::vector<double>> batch_force(mean.size(), std::vector<double>(tail_batches, 0.0));
    for (auto& r : rec.rows) {
      if (!r.measured) continue;
      v_last = r.m.v_max;
      if (r.t_start >= t_before && r.t_start < t_from) ke_before += r.dt * r.m.kinetic_energy, tw_before += r.dt;
      if (r.t_start < t_from || r.wall_force.size() != mean.size()) continue;
      ++nt;
      tw += r.dt;
      ke += r.dt * r.m.kinetic_energy;
      const int batch = std::clamp(int((r.t_start - t_from) / (s.t - t_from) * tail_batches), 0, tail_batches - 1);
      batch_w[size_t(batch)] += r.dt;
      for (size_t k = 0; k < mean.size(); ++k) batch_force[k][size_t(batch)] += r.dt * r.wall_force[k];
      for (size_t k = 0; k < probes.size() && k < r.m.probe_pressure.size(); ++k)
        batch_probe[k][size_t(batch)] += r.dt * r.m.probe_pressure[k];
      for (size_t k = 0; k < mean.size(); ++k) {
        tail_force[k] += r.dt * r.wall_force[k];
        force_min[k] = std::min(force_min[k], r.wall_force[k]);
        force_max[k] = std::max(force_max[k], r.wall_force[k]);
      }
      for (size_t k = 0; k < probes.size() && k < r.m.probe_pressure.size(); ++k) {
        tail_probe[k] += r.dt * r.m.probe_pressure[k];
        probe_min[k] = std::min(probe_min[k], r.m.probe_pressure[k]);
        probe_max[k] = std::max(probe_max[k], r.m.probe_pressure[k]);
      }
    }
    for (auto& v : tail_force) v = tw > 0 ? v / tw : 0.0;
    for (auto& v : tail_probe) v = tw > 0 ? v / tw : 0.0;
    for (auto* a : {&force_min, &force_max, &probe_min, &probe_max})
      for (auto& v : *a) v = std::isfinite(v) ? v : 0.0;  // no step in the tail
    std::vector<double> probe_sem(probes.size()), force_sem(mean.size());
    for (size_t k = 0; k < probes.size(); ++k) probe_sem[k] = batch_standard_error(batch_probe[k], batch_w);
    for (size_t k = 0; k < mean.size(); ++k) force_sem[k] = batch_standard_error(batch_force[k], batch_w);
    result["summary"]["tail"] = {{"fraction", tail_fraction},
                                 {"t_from", t_from},
                                 {"measured_steps", nt},
                                 {"probe_pressure_mean", tail_probe},
                                 {"probe_pressure_min", probe_min},
                                 {"probe_pressure_max", probe_max},
                                 {"probe_pressure_sem", probe_sem},
                                 {"batches", tail_batches},
                                 {"wall_force_mean", body_vectors(tail_force, D)},
                                 {"wall_force_min", body_vectors(force_min, D)},
                                 {"wall_force_max", body_vectors(force_max, D)},
                                 {"wall_force_sem", body_vectors(force_sem, D)},
                                 {"kinetic_energy_mean", tw > 0 ? ke / tw : 0.0},
                                 {"kinetic_energy_mean_before", tw_before > 0 ? ke_before / tw_before : 0.0},
                                 {"v_max_last", v_last}};
    result["summary"]["fluid_mass"] = double(s.mass) * double(s.fluid.size());
    result["summary"]["fluid_weight"] = double(s.mass) * double(s.fluid.size()) * double(s.gravity.norm());
  }
  result["snapshots"] = snapshot_files;
  return result;
}

template <int D>
Json describe_dim(const RunSpec& spec) {
  const Scenario& sc = spec.scenario;
  State<D> s = build_state<D>(sc);
  auto solver = make_solver<D>(spec, s);
  Json d = run_block(spec, solver->parameters(), s.fluid.size(), s.boundary.size(), s.dx, s.mass, s.prototype_neighbours);
  const TimeStepRule rule = time_rule(sc);
  const Real dt0 = solver->choose_dt(s, rule);
  d["initial_dt"] = dt0;
  d["estimated_steps_at_initial_dt"] = (long long)std::ceil(sc.t_end / dt0);
  d["initial_density_error_max"] = [&] {
    compute_density(s, s.fluid.x.data(), s.fluid.rho.data());
    return density_errors(s).max;
  }();
  return d;
}

}  // namespace

void set_threads(int threads) {
  if (threads < 1 || threads > 1024) throw InputError("--threads", "", "expected an integer in [1, 1024], got " + std::to_string(threads));
  omp_set_dynamic(0);
  omp_set_num_threads(threads);
}

RunSpec prepare_run(Scenario sc, const std::string& requested_solver, int threads) {
  const Registry& reg = builtin_registry();
  RunSpec spec;
  spec.solver = choose_solver(sc, reg, requested_solver);
  for (auto it = sc.solver_block.begin(); it != sc.solver_block.end(); ++it) resolve_parameters(sc, *reg.find(it.key()));
  spec.parameters = resolve_parameters(sc, *reg.find(spec.solver));
  if (threads < 1 || threads > 1024) throw InputError("--threads", "", "expected an integer in [1, 1024], got " + std::to_string(threads));
  spec.threads = threads;
  spec.scenario = std::move(sc);
  return spec;
}

Json run_simulation(const RunSpec& spec) {
  return spec.scenario.dimension == 2 ? run_dim<2>(spec) : run_dim<3>(spec);
}

Json describe_run(const RunSpec& spec) {
  return spec.scenario.dimension == 2 ? describe_dim<2>(spec) : describe_dim<3>(spec);
}

}  // namespace sph
