#pragma once
// Scenario files (sphbench.scenario/1): strict loading into a dimension-agnostic description.
// The geometry is turned into particles by setup.hpp; solver parameters are checked against
// the solver registry (solvers/registry.hpp), so the `solver` block is kept as JSON here.
// Units: SI (metres, seconds, kg/m^3, m^2/s).
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "common/json_reader.hpp"
#include "common/kernel.hpp"

namespace sph {

inline constexpr const char* scenario_schema = "sphbench.scenario/1";
inline constexpr long long max_particles = 100'000'000;

struct BoxSpec {
  std::vector<double> min, max;
  std::vector<double> velocity;  // fluid boxes only; zero when absent
};

// Lattice points along one box axis at spacing dx: as many whole spacings as fit (never
// overhanging the box by more than a rounding error), at least one. The tolerance is relative:
// setup.cpp passes sizes and spacings that went through Real (float), whose rounding moves
// size / dx by up to ~2e-7 of itself (0.1143 m / (0.1143 m / 80) gives 79.9999987 in float);
// an absolute 1e-6 lost a whole row there, and the fluid box was then filled one row short.
inline long long lattice_points(double size, double dx) {
  const double q = size / dx;
  return std::max(1LL, (long long)std::min(1e12, std::floor(q + 1e-6 * (1 + q))));
}

// measure.front: the surge front runs along `axis` away from a back wall at coordinate `wall`
// on that axis [m]; the front and column metrics (common/metrics.hpp) are measured when given.
struct FrontSpec {
  int axis = 0;
  double wall = 0;
};

// An experiment's trace beside a sensor or gauge (measure.sensors[].data, measure.gauges[].data):
// two columns of a CSV file (common/data_file.hpp), checked when the scenario is loaded and read
// by the report. Windows are in the data's own time unit; absent windows are empty.
struct DataRef {
  std::string file;           // as written in the scenario
  std::string path;           // resolved against the scenario file's folder
  std::string time, value;    // column names
  std::string units = "si";   // "si" (s, Pa, m) | "normalised" (by measure.reference_length)
  std::vector<double> impact, plateau;  // [from, to] or empty
};

// measure.sensors: a named pressure sensor at `at` (a point of the fluid domain, typically on a
// wall or an obstacle's face), read with the probe estimator (common/metrics.hpp) at every
// measured step; `size` > 0 averages the reading over a face of that width (diameter in 3D)
// around `at`, which must then lie on a wall: `face_axis` is the axis normal to it.
struct SensorSpec {
  std::string name;
  std::vector<double> at;
  double size = 0;
  int face_axis = -1;  // the wall's normal axis when on a wall, else -1
  std::optional<DataRef> data;
};

// measure.gauges: a named water-level gauge, the height above its foot `at` along -gravity of
// the highest point of that vertical line where the fluid is complete (common/metrics.hpp).
struct GaugeSpec {
  std::string name;
  std::vector<double> at;
  std::string kind = "depth";  // "depth" (gauge_depth) | "surface" (gauge_height)
  std::optional<DataRef> data;
};

struct Scenario {
  std::string file;  // path it was loaded from ("" when built in memory)
  std::string name, description;
  int dimension = 2;
  BoxSpec container;
  std::vector<BoxSpec> obstacles;
  std::vector<BoxSpec> fluid;
  std::optional<long long> particles;  // target count: spacing derived from the fluid volume
  std::optional<double> spacing;       // or the spacing dx itself
  double jitter = 0;                   // fraction of dx
  unsigned long long seed = 0;
  std::string boundary_volume = "lattice";  // "lattice" | "akinci", see setup.hpp
  std::string boundary_pressure = "extrapolate";  // "mirror" | "extrapolate", see common/walls.hpp
  std::string boundary_slip = "free_slip";  // "free_slip" | "no_slip": the viscosity acts against the walls or not (sph_passes.hpp)
  // "normalised" | "standard" | "corrected": the pressure acceleration's kernel gradient times
  // the isotropic normalisation d / tr(A_i) (the default), plain, or times Bonet & Lok 1999's
  // correction matrix (common/sph_passes.hpp: normalisation_factors, correction_matrices)
  std::string pressure_gradient = "normalised";
  double neighbour_skin = 0.2;  // neighbours.skin: the Verlet skin as a fraction of the support radius (common/state.hpp)
  double rest_density = 1000;
  std::vector<double> gravity;
  double viscosity = 0.001;
  KernelType kernel = KernelType::cubic_spline;
  double t_end = 1;
  std::optional<double> fixed_dt;  // time.dt as a number; "cfl" otherwise
  double cfl = 0.25;
  double dt_max = 0.005;
  bool adapt_iterations = true;     // time.adapt: "iterations" (TimeStepRule) | "none"
  int iterations_low = 5, iterations_high = 10;  // the iteration band of time.adapt
  int max_rejections = 6;           // step rejection: halvings of a failed solve's step (0: off)
  double reject_compression = 0.05; // a solve whose largest predicted compression exceeds this fails
  Json solver_block = Json::object();  // {<solver>: {parameters}}, in file order
  int samples = 9;
  int every = 1;
  std::vector<std::vector<double>> probes;
  std::vector<double> snapshots;
  std::optional<FrontSpec> front;  // measure.front
  std::vector<SensorSpec> sensors;   // measure.sensors
  std::vector<GaugeSpec> gauges;     // measure.gauges
  std::optional<double> reference_length;  // measure.reference_length: the data's normalisation length
  Json source;  // the document after --set overrides, for the record

  // Fluid volume (area in 2D) after removing the obstacles' overlap is not subtracted: the sum of
  // the fluid boxes' volumes, used to derive dx from a target particle count.
  double fluid_volume() const;
  // The spacing dx this scenario resolves to.
  double resolved_spacing() const;
  // Fluid particles the boxes' lattices hold at spacing dx (obstacles not cut out).
  long long lattice_count(double dx) const;
  // Boundary particles the container walls and the obstacles' shells take at spacing dx.
  long long boundary_count(double dx) const;
};

// Applies one `key=value` override (dotted path into the document; numeric tokens index
// arrays; the value is JSON if it parses as JSON, a string otherwise). Setting `particles`
// removes `spacing` and the other way round. Throws InputError naming `--set`.
void apply_override(Json& doc, const std::string& assignment);
// Sets a dotted path to a value (used by --set and by matrix axes).
void set_dotted(Json& doc, const std::string& path, const Json& value, const std::string& origin);

Scenario parse_scenario(const Json& doc, const std::string& file);
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});

}  // namespace sph
