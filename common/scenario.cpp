#include "common/scenario.hpp"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include "common/data_file.hpp"
#include "common/setup.hpp"

namespace sph {

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

BoxSpec read_box(const JsonReader::Object& o, int dim, bool with_velocity) {
  BoxSpec b;
  b.min = o.vector("min", dim);
  b.max = o.vector("max", dim);
  for (int d = 0; d < dim; ++d) {
    if (!(b.min[d] < b.max[d]))
      o.fail("max", "expected max > min on every axis, got min[" + std::to_string(d) + "] = " +
                        std::to_string(b.min[d]) + " >= max[" + std::to_string(d) + "] = " + std::to_string(b.max[d]));
    if (!std::isfinite(b.max[d] - b.min[d]))
      o.fail("max", "expected a finite size max - min on every axis, got an overflow on axis " + std::to_string(d));
  }
  if (with_velocity) b.velocity = o.has("velocity") ? o.vector("velocity", dim) : std::vector<double>(size_t(dim), 0.0);
  return b;
}

bool inside(const BoxSpec& inner, const BoxSpec& outer) {
  for (size_t d = 0; d < inner.min.size(); ++d)
    if (inner.min[d] < outer.min[d] || inner.max[d] > outer.max[d]) return false;
  return true;
}

// Points on a face: within a rounding error of the face's coordinate (scenes write wall
// coordinates as decimals; the container's extent sets the scale).
double face_tolerance(const BoxSpec& container) {
  double extent = 0;
  for (size_t d = 0; d < container.min.size(); ++d) extent = std::max(extent, container.max[d] - container.min[d]);
  return 1e-9 * extent;
}

// Checks that a measurement point lies in the fluid's domain: in the container (its faces
// included) and not strictly inside an obstacle. Returns the axis normal to the wall face it
// lies on (a container face or an obstacle's), -1 when on none.
int place_point(const JsonReader::Object& o, const std::string& key, const std::vector<double>& p, const BoxSpec& container,
                const std::vector<BoxSpec>& obstacles) {
  const double tol = face_tolerance(container);
  const size_t n = p.size();
  auto render = [&] {
    std::string r = "[";
    for (size_t d = 0; d < n; ++d) r += (d ? ", " : "") + std::to_string(p[d]);
    return r + "]";
  };
  for (size_t d = 0; d < n; ++d)
    if (p[d] < container.min[d] - tol || p[d] > container.max[d] + tol)
      o.fail(key, "expected a point inside the container (its walls included), got " + render() + ", outside on axis " +
                      std::to_string(d));
  for (size_t k = 0; k < obstacles.size(); ++k) {
    bool strictly = true;
    for (size_t d = 0; d < n; ++d) strictly &= p[d] > obstacles[k].min[d] + tol && p[d] < obstacles[k].max[d] - tol;
    if (strictly)
      o.fail(key, "expected a point in the fluid's domain, got " + render() + " inside obstacle " + std::to_string(k) +
                      " (a point on its faces is allowed)");
  }
  for (size_t d = 0; d < n; ++d)
    if (std::abs(p[d] - container.min[d]) <= tol || std::abs(p[d] - container.max[d]) <= tol) return int(d);
  for (auto& b : obstacles)
    for (size_t d = 0; d < n; ++d) {
      if (std::abs(p[d] - b.min[d]) > tol && std::abs(p[d] - b.max[d]) > tol) continue;
      bool within = true;
      for (size_t e = 0; e < n; ++e) within &= e == d || (p[e] >= b.min[e] - tol && p[e] <= b.max[e] + tol);
      if (within) return int(d);
    }
  return -1;
}

// A series name (sensor or gauge): the report's column and the result's key.
std::string read_name(const JsonReader::Object& o, std::set<std::string>& taken) {
  const std::string name = o.string("name");
  bool ok = !name.empty() && name.size() <= 64;
  for (char c : name) ok &= std::isalnum((unsigned char)c) || c == '_' || c == '-' || c == '.';
  if (!ok) o.fail("name", "expected a name of 1-64 letters, digits, '_', '-' or '.', got \"" + name + "\"");
  if (name == "t" || name == "stride") o.fail("name", "expected a name other than \"t\" and \"stride\" (the series' own keys)");
  if (!taken.insert(name).second) o.fail("name", "expected a name not used by another sensor or gauge, got \"" + name + "\" twice");
  return name;
}

DataRef read_data(const JsonReader::Object& o, const std::string& scene, bool windows) {
  DataRef d;
  d.file = o.string("file");
  if (d.file.empty()) o.fail("file", "expected the path of a CSV file (relative to the scenario's folder)");
  namespace fs = std::filesystem;
  const fs::path f(d.file);
  d.path = (f.is_absolute() || scene.empty() ? f : fs::path(scene).parent_path() / f).lexically_normal().string();
  d.time = o.string("time");
  d.value = o.string("value");
  const std::string si = "si";
  d.units = o.enumeration("units", {"si", "normalised"}, &si);
  const DataTable t = check_data_file(d.path, scene, o.pointer("file"));
  const int tc = t.column(d.time), vc = t.column(d.value);
  auto columns = [&] {
    std::string c;
    for (auto& n : t.columns) c += (c.empty() ? "" : ", ") + n;
    return c;
  };
  if (tc < 0) o.fail("time", "expected a column of " + d.path + " (" + columns() + "), got \"" + d.time + "\"");
  if (vc < 0) o.fail("value", "expected a column of " + d.path + " (" + columns() + "), got \"" + d.value + "\"");
  for (size_t k = 1; k < t.rows; ++k)
    if (t.values[size_t(tc)][k] < t.values[size_t(tc)][k - 1])
      o.fail("time", "expected a non-decreasing time column in " + d.path + ", \"" + d.time + "\" falls at data row " +
                         std::to_string(k + 1));
  if (windows)
    for (const char* key : {"impact", "plateau"}) {
      if (!o.has(key)) continue;
      std::vector<double> w = o.vector(key, 2);
      if (!(w[0] < w[1])) o.fail(key, "expected a window [from, to] with from < to (the data's time unit)");
      (std::string(key) == "impact" ? d.impact : d.plateau) = w;
    }
  return d;
}

}  // namespace

double Scenario::fluid_volume() const {
  double v = 0;
  for (auto& b : fluid) {
    double s = 1;
    for (int d = 0; d < dimension; ++d) s *= b.max[d] - b.min[d];
    v += s;
  }
  return v;
}

// Counts are multiplied in double and saturate at 10^18: a hostile box can hold more lattice
// points than a long long holds (exact below 2^53, far beyond max_particles).
static long long saturate(double n) { return (long long)std::min(n, 1e18); }

long long Scenario::lattice_count(double dx) const {
  double total = 0;
  for (auto& b : fluid) {
    double c = 1;
    for (int d = 0; d < dimension; ++d) c *= double(lattice_points(b.max[d] - b.min[d], dx));
    total += c;
  }
  return saturate(total);
}

long long Scenario::boundary_count(double dx) const {
  // Per axis max(1, round(size / dx)) wall cells, boundary_layers beyond them (setup.cpp).
  auto cells = [&](const BoxSpec& b, int d) { return std::max(1.0, std::round((b.max[d] - b.min[d]) / dx)); };
  double outer = 1, inner = 1;
  for (int d = 0; d < dimension; ++d) {
    outer *= cells(container, d) + 2 * boundary_layers;
    inner *= cells(container, d);
  }
  double total = outer - inner;
  for (auto& o : obstacles) {
    double all = 1, core = 1;
    for (int d = 0; d < dimension; ++d) {
      all *= cells(o, d);
      core *= std::max(0.0, cells(o, d) - 2 * boundary_layers);
    }
    total += all - core;
  }
  return saturate(total);
}

double Scenario::resolved_spacing() const {
  if (spacing) return *spacing;
  // Start from (V / N)^(1/D), then take the spacing that fits a whole number of particles on
  // some box axis and gives the count nearest the target (ties: the larger spacing).
  const double dx0 = std::pow(fluid_volume() / double(*particles), 1.0 / dimension);
  double best = dx0;
  long long best_err = std::llabs(lattice_count(dx0) - *particles);
  for (auto& b : fluid)
    for (int d = 0; d < dimension; ++d) {
      const double size = b.max[d] - b.min[d];
      const long long k0 = std::max(1LL, (long long)std::min(1e12, std::floor(size / dx0)));
      for (long long k = std::max(1LL, k0 - 3); k <= k0 + 3; ++k) {
        const double dx = size / double(k);
        const long long err = std::llabs(lattice_count(dx) - *particles);
        if (err < best_err || (err == best_err && dx > best)) best = dx, best_err = err;
      }
    }
  return best;
}

void set_dotted(Json& doc, const std::string& path, const Json& value, const std::string& origin) {
  if (path.empty()) throw InputError(origin, "", "expected key=value with a non-empty key");
  Json* node = &doc;
  size_t start = 0;
  std::string pointer;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string tok = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (tok.empty()) throw InputError(origin, path, "expected a dotted key such as time.end, got an empty component");
    pointer += "/" + pointer_token(tok);
    const bool last = dot == std::string::npos;
    if (node->is_array()) {
      char* end = nullptr;
      const long k = std::strtol(tok.c_str(), &end, 10);
      if (*end != '\0' || k < 0 || size_t(k) >= node->size())
        throw InputError(origin, pointer, "expected an index into an array of " + std::to_string(node->size()));
      node = &(*node)[size_t(k)];
    } else {
      if (node->is_null()) *node = Json::object();
      if (!node->is_object()) throw InputError(origin, pointer, "cannot set a key inside a " + std::string(node->type_name()));
      node = &(*node)[tok];
    }
    if (last) break;
    start = dot + 1;
  }
  *node = value;
  if (path == "particles") doc.erase("spacing");
  if (path == "spacing") doc.erase("particles");
}

void apply_override(Json& doc, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == assignment.size())
    throw InputError("--set", "", "expected key=value (for example time.end=1.5), got '" + assignment + "'");
  // Keys and values end up in the result's JSON, which must be UTF-8 (nlohmann throws on dump).
  try {
    (void)Json(assignment).dump();
  } catch (const Json::type_error&) {
    throw InputError("--set", "", "expected key=value in UTF-8, got invalid UTF-8 bytes");
  }
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  Json value;
  try {
    value = Json::parse(text);
  } catch (const Json::parse_error&) {
    value = text;  // a bare word: a string
  } catch (const Json::out_of_range&) {
    value = text;  // a number beyond double range (1e400): a string too, rejected where a number is due
  }
  set_dotted(doc, key, value, "--set");
}

Scenario parse_scenario(const Json& doc, const std::string& file) {
  JsonReader reader(doc, file);
  auto r = reader.root();
  Scenario s;
  s.file = file;
  s.source = doc;
  const std::string schema = r.string("schema");
  if (schema != scenario_schema)
    r.fail("schema", std::string("expected \"") + scenario_schema + "\", got \"" + schema + "\"");
  s.name = r.string("name");
  if (s.name.empty()) r.fail("name", "expected a non-empty name");
  s.description = r.string_or("description", "");
  s.dimension = int(r.integer("dimension", 2, 3));
  const int D = s.dimension;

  s.container = read_box(r.object("container"), D, false);
  if (r.has("obstacles"))
    for (auto& o : r.object_array("obstacles", true)) {
      s.obstacles.push_back(read_box(o, D, false));
      if (!inside(s.obstacles.back(), s.container)) o.fail("", "expected the obstacle inside the container");
    }
  for (auto& o : r.object_array("fluid", false)) {
    s.fluid.push_back(read_box(o, D, true));
    if (!inside(s.fluid.back(), s.container)) o.fail("", "expected the fluid box inside the container");
  }

  const bool has_n = r.has("particles"), has_dx = r.has("spacing");
  if (has_n == has_dx) r.fail(has_n ? "spacing" : "particles", "expected exactly one of 'particles' and 'spacing'");
  if (has_n) s.particles = r.integer("particles", 1, max_particles);
  else s.spacing = r.number("spacing", 0, inf, true);
  // The spacing derived from `particles` needs a finite, non-zero (normal) fluid volume.
  if (!std::isnormal(s.fluid_volume()))
    r.fail("fluid", "expected fluid boxes of a finite, non-zero total volume, got " + std::to_string(s.fluid_volume()));
  // The lattices may not exceed the particle limit (counted as filled: a thin box holds at
  // least one layer, whatever its volume).
  const double dx = s.resolved_spacing();
  if (s.lattice_count(dx) > 1.05 * double(max_particles))
    r.fail(has_n ? "particles" : "spacing", "expected at most " + std::to_string(max_particles) + " fluid particles, this spacing gives about " +
                                                std::to_string(s.lattice_count(dx)));
  if (s.boundary_count(dx) > max_particles)
    r.fail("container", "expected at most " + std::to_string(max_particles) + " boundary particles, the walls and obstacles take " +
                            std::to_string(s.boundary_count(dx)) + " at spacing " + std::to_string(dx));
  s.jitter = r.number_or("jitter", 0.0, 0.0, 0.5);
  s.seed = (unsigned long long)r.integer_or("seed", 0, 0, (1LL << 53));

  if (auto b = r.optional_object("boundary")) {
    const std::string def = "lattice";
    s.boundary_volume = b->enumeration("volume", {"lattice", "akinci"}, &def);
    const std::string def_pressure = s.boundary_pressure;
    s.boundary_pressure = b->enumeration("pressure", {"mirror", "extrapolate"}, &def_pressure);
    const std::string def_slip = s.boundary_slip;
    s.boundary_slip = b->enumeration("slip", {"free_slip", "no_slip"}, &def_slip);
  }
  if (auto nb = r.optional_object("neighbours")) s.neighbour_skin = nb->number_or("skin", s.neighbour_skin, 0.0, 1.0);
  if (auto p = r.optional_object("physics")) {
    s.rest_density = p->number_or("rest_density", 1000.0, 0.0, inf, true);
    s.gravity = p->has("gravity") ? p->vector("gravity", D) : std::vector<double>{};
    s.viscosity = p->number_or("viscosity", s.viscosity, 0.0, inf);
    const std::string def = "cubic_spline";
    s.kernel = parse_kernel_type(p->enumeration("kernel", {"cubic_spline", "wendland_c2"}, &def));
    const std::string def_gradient = s.pressure_gradient;
    s.pressure_gradient = p->enumeration("pressure_gradient", {"standard", "corrected", "normalised"}, &def_gradient);
  }
  if (s.gravity.empty()) {
    s.gravity.assign(size_t(D), 0.0);
    s.gravity[1] = -9.81;
  }

  auto t = r.object("time");
  s.t_end = t.number("end", 0.0, 1e6, true);
  if (t.has("dt")) {
    const Json& dt = t.raw("dt");
    if (dt.is_string()) {
      if (dt.get<std::string>() != "cfl") t.fail("dt", "expected \"cfl\" or a positive number of seconds, got " + describe(dt));
    } else {
      s.fixed_dt = t.number("dt", 0.0, s.t_end, true);
    }
  }
  s.cfl = t.number_or("cfl", s.cfl, 0.0, 1.0, true);
  s.dt_max = t.number_or("dt_max", s.dt_max, 0.0, s.t_end, true);
  {
    const std::string def = "iterations";
    s.adapt_iterations = t.enumeration("adapt", {"iterations", "none"}, &def) == "iterations";
  }
  s.iterations_low = int(t.integer_or("iterations_low", s.iterations_low, 1, 100000));
  s.iterations_high = int(t.integer_or("iterations_high", s.iterations_high, 1, 100000));
  if (s.iterations_low > s.iterations_high)
    t.fail("iterations_high", "expected at least time.iterations_low (" + std::to_string(s.iterations_low) + "), got " +
                                  std::to_string(s.iterations_high));
  s.max_rejections = int(t.integer_or("max_rejections", s.max_rejections, 0, 50));
  s.reject_compression = t.number_or("reject_compression", s.reject_compression, 0.0, 1.0, true);

  if (r.has("solver")) {
    const Json& b = r.raw("solver");
    if (!b.is_object() || b.empty()) r.fail("solver", "expected an object {\"<solver name>\": {parameters}} with at least one solver");
    s.solver_block = b;
    r.consume("solver");  // checked against the registry when the solver is resolved
  }

  if (auto m = r.optional_object("measure")) {
    s.samples = int(m->integer_or("samples", 9, 1, 1000));
    s.every = int(m->integer_or("every", 1, 1, 1000000));
    if (m->has("probes")) {
      const Json& pj = m->raw("probes");
      if (!pj.is_array()) m->fail("probes", "expected an array of points, got " + describe(pj));
      for (size_t k = 0; k < pj.size(); ++k) {
        const std::string ptr = m->pointer("probes") + "/" + std::to_string(k);
        if (!pj[k].is_array() || int(pj[k].size()) != D)
          throw InputError(file, ptr, "expected a point of " + std::to_string(D) + " numbers, got " + describe(pj[k]));
        std::vector<double> p;
        for (auto& e : pj[k]) {
          if (!e.is_number() || !std::isfinite(e.get<double>()))
            throw InputError(file, ptr, "expected a point of finite numbers, got " + describe(pj[k]));
          p.push_back(e.get<double>());
        }
        s.probes.push_back(p);
      }
    }
    if (m->has("snapshots")) s.snapshots = m->number_array("snapshots", 0.0, s.t_end);
    if (auto f = m->optional_object("front")) {
      FrontSpec fs;
      fs.axis = int(f->integer("axis", 0, D - 1));
      const double lo = s.container.min[size_t(fs.axis)], hi = s.container.max[size_t(fs.axis)];
      fs.wall = f->number("wall", -inf, inf);
      if (fs.wall < lo || fs.wall > hi)
        f->fail("wall", "expected the back wall's coordinate within the container on axis " + std::to_string(fs.axis) +
                            ", [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(fs.wall));
      double g2 = 0;
      for (double g : s.gravity) g2 += g * g;
      if (!(g2 > 0)) f->fail("", "expected a non-zero physics.gravity: the column height is measured along -gravity");
      s.front = fs;
    }
    if (m->has("reference_length")) s.reference_length = m->number("reference_length", 0.0, inf, true);
    std::set<std::string> names;
    bool normalised = false;
    std::string normalised_at;
    if (m->has("sensors"))
      for (auto& o : m->object_array("sensors", true)) {
        SensorSpec sp;
        sp.name = read_name(o, names);
        sp.at = o.vector("at", D);
        sp.face_axis = place_point(o, "at", sp.at, s.container, s.obstacles);
        if (o.has("size")) {
          sp.size = o.number("size", 0.0, inf);
          if (sp.size > 0 && sp.face_axis < 0)
            o.fail("size", "expected 0 for a sensor off the walls: a face is averaged over only on a wall or an obstacle's face");
        }
        if (auto dj = o.optional_object("data")) {
          sp.data = read_data(*dj, file, true);
          if (sp.data->units == "normalised") normalised = true, normalised_at = dj->pointer("units");
        }
        s.sensors.push_back(sp);
      }
    if (m->has("gauges"))
      for (auto& o : m->object_array("gauges", true)) {
        GaugeSpec g;
        g.name = read_name(o, names);
        g.at = o.vector("at", D);
        place_point(o, "at", g.at, s.container, s.obstacles);
        const std::string depth = "depth";  // the wire gauges of both bundled experiments (docs/validation.md)
        g.kind = o.enumeration("kind", {"depth", "surface"}, &depth);
        double g2 = 0;
        for (double v : s.gravity) g2 += v * v;
        if (!(g2 > 0)) o.fail("", "expected a non-zero physics.gravity: a gauge measures along -gravity");
        if (auto dj = o.optional_object("data")) {
          g.data = read_data(*dj, file, false);
          if (g.data->units == "normalised") normalised = true, normalised_at = dj->pointer("units");
        }
        s.gauges.push_back(g);
      }
    if (normalised && !s.reference_length)
      throw InputError(file, normalised_at,
                       "expected measure.reference_length with normalised data (t sqrt(|g|/L), p/(rho0 |g| L), h/L)");
  }
  reader.finish();
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  Json doc = load_json_file(path);
  if (!doc.is_object()) throw InputError(path, "", "expected a JSON object at the top level");
  for (auto& o : overrides) apply_override(doc, o);
  return parse_scenario(doc, path);
}

}  // namespace sph
