#include "fuzz/scenario_target.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/scenario.hpp"

namespace sph {

void fuzz_scenario_input(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  while (text.rfind("#set ", 0) == 0) {
    const size_t nl = text.find('\n');
    overrides.push_back(text.substr(5, nl == std::string::npos ? std::string::npos : nl - 5));
    text = nl == std::string::npos ? std::string() : text.substr(nl + 1);
  }
  const std::string file = "fuzz.json";
  try {
    // The body of load_scenario, from text instead of a file.
    Json doc = parse_json_text(text, file);
    if (!doc.is_object()) throw InputError(file, "", "expected a JSON object at the top level");
    for (auto& o : overrides) apply_override(doc, o);
    const Scenario s = parse_scenario(doc, file);

    // What a run builds from an accepted scenario must make sense.
    const double dx = s.resolved_spacing();
    if (!(std::isfinite(dx) && dx > 0)) throw std::logic_error("accepted scenario resolves to spacing " + std::to_string(dx));
    const long long n = s.lattice_count(dx);
    if (n < 1 || n > 2 * max_particles)
      throw std::logic_error("accepted scenario has " + std::to_string(n) + " lattice points");
    if (!std::isfinite(s.fluid_volume())) throw std::logic_error("accepted scenario has a non-finite fluid volume");
    // The document is recorded in the result: it must serialise.
    (void)s.source.dump();
  } catch (const InputError&) {
    // Bad input, reported clearly: the expected outcome.
  }
}

}  // namespace sph
