#include "fuzz/scenario_target.hpp"

#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "benchmarks/matrix.hpp"
#include "common/scenario.hpp"

namespace sph {

namespace {

// What a run builds from an accepted scenario must make sense.
void check_scenario(const Scenario& s) {
  const double dx = s.resolved_spacing();
  if (!(std::isfinite(dx) && dx > 0)) throw std::logic_error("accepted scenario resolves to spacing " + std::to_string(dx));
  const long long n = s.lattice_count(dx);
  if (n < 1 || n > 2 * max_particles)
    throw std::logic_error("accepted scenario has " + std::to_string(n) + " lattice points");
  if (!std::isfinite(s.fluid_volume())) throw std::logic_error("accepted scenario has a non-finite fluid volume");
  // The document is recorded in the result: it must serialise.
  (void)s.source.dump();
}

void fuzz_scenario(std::string text) {
  std::vector<std::string> overrides;
  while (text.rfind("#set ", 0) == 0) {
    const size_t nl = text.find('\n');
    overrides.push_back(text.substr(5, nl == std::string::npos ? std::string::npos : nl - 5));
    text = nl == std::string::npos ? std::string() : text.substr(nl + 1);
  }
  const std::string file = "fuzz.json";
  // The body of load_scenario, from text instead of a file.
  Json doc = parse_json_text(text, file);
  if (!doc.is_object()) throw InputError(file, "", "expected a JSON object at the top level");
  for (auto& o : overrides) apply_override(doc, o);
  check_scenario(parse_scenario(doc, file));
}

// "#matrix\n<matrix>#file NAME\n<scenario>#file NAME\n<scenario>...": the matrix text and the
// scenario files by path (fuzz/NAME).
void fuzz_matrix(const std::string& text) {
  const std::string marker = "\n#file ";
  std::map<std::string, std::string> files;
  size_t end = text.find(marker);
  const std::string matrix_text = text.substr(0, end);
  while (end != std::string::npos) {
    const size_t name_at = end + marker.size();
    const size_t nl = text.find('\n', name_at);
    const std::string name = text.substr(name_at, nl == std::string::npos ? std::string::npos : nl - name_at);
    const size_t next = nl == std::string::npos ? std::string::npos : text.find(marker, nl);
    const std::string body = nl == std::string::npos ? "" : text.substr(nl + 1, next == std::string::npos ? std::string::npos : next - nl - 1);
    files.emplace("fuzz/" + name, body);  // the first of two files of one name wins
    end = next;
  }
  auto load = [&](const std::string& path) -> Json {
    auto it = files.find(path);
    if (it == files.end()) throw InputError(path, "", "cannot open file: No such file or directory");
    return parse_json_text(it->second, path);
  };
  const std::string path = "fuzz/matrix.json";
  const Matrix m = parse_matrix(parse_json_text(matrix_text, path), path, 0, load);

  if (m.cells.empty() || (long long)m.cells.size() > max_matrix_cells)
    throw std::logic_error("accepted matrix has " + std::to_string(m.cells.size()) + " cells");
  (void)m.axes.dump();
  (void)m.report.dump();
  std::set<std::string> ids;
  for (size_t k = 0; k < m.cells.size(); ++k) {
    const MatrixCell& c = m.cells[k];
    // The id names the cell's result file <out-dir>/<id>.json, beside the index matrix.json.
    if (c.id.empty() || c.id.size() > 120 || c.id == "matrix")
      throw std::logic_error("accepted matrix has a cell id unfit for a file name: '" + c.id + "'");
    for (char ch : c.id)
      if (!(std::isalnum((unsigned char)ch) || ch == '.' || ch == '_' || ch == '-' || ch == '='))
        throw std::logic_error("accepted matrix has a cell id with '" + std::string(1, ch) + "': " + c.id);
    if (!ids.insert(c.id).second) throw std::logic_error("accepted matrix has two cells with id " + c.id);
    if (c.index != int(k)) throw std::logic_error("accepted matrix has cell " + std::to_string(k) + " at index " + std::to_string(c.index));
    if (c.spec.threads < 1 || c.spec.threads > 1024 || c.spec.solver.empty())
      throw std::logic_error("accepted matrix cell " + c.id + " has no runnable spec");
    check_scenario(c.spec.scenario);
    (void)c.parameters.dump();
    (void)c.spec.parameters.dump();
  }
}

}  // namespace

void fuzz_scenario_input(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    if (text.rfind("#matrix\n", 0) == 0)
      fuzz_matrix(text.substr(8));
    else
      fuzz_scenario(text);
  } catch (const InputError&) {
    // Bad input, reported clearly: the expected outcome.
  }
}

}  // namespace sph
