#include "solvers/registry.hpp"

#include <cmath>

namespace sph {

void Registry::add(SolverInfo info) {
  SPH_CHECK(!find(info.name), "solver '" + info.name + "' registered twice");
  m_solvers.push_back(std::move(info));
}

const SolverInfo* Registry::find(const std::string& name) const {
  for (auto& s : m_solvers)
    if (s.name == name) return &s;
  return nullptr;
}

std::string Registry::names() const {
  std::string out;
  for (auto& s : m_solvers) out += (out.empty() ? "" : " | ") + s.name;
  return out;
}

const Registry& builtin_registry() {
  static const Registry r = [] {
    Registry reg;
    register_builtin_solvers(reg);
    return reg;
  }();
  return r;
}

std::string choose_solver(const Scenario& sc, const Registry& r, const std::string& requested) {
  for (auto it = sc.solver_block.begin(); it != sc.solver_block.end(); ++it)
    if (!r.find(it.key()))
      throw InputError(sc.file, "/solver/" + pointer_token(it.key()), "unknown solver '" + it.key() + "', expected one of " + r.names());
  std::string name = requested;
  if (name.empty()) name = sc.solver_block.empty() ? "wcsph" : sc.solver_block.begin().key();
  if (!r.find(name)) throw InputError("--solver", "", "unknown solver '" + name + "', expected one of " + r.names());
  return name;
}

Json resolve_parameters(const Scenario& sc, const SolverInfo& info) {
  Json given = Json::object();
  if (sc.solver_block.contains(info.name)) given = sc.solver_block.at(info.name);
  JsonReader reader(given, sc.file);
  const std::string base = "/solver/" + pointer_token(info.name);
  if (!given.is_object()) throw InputError(sc.file, base, "expected an object of parameters, got " + describe(given));
  Json out = Json::object();
  try {
    auto o = reader.root();
    for (auto& p : info.params) {
      if (!o.has(p.name)) {
        out[p.name] = p.default_value;
        continue;
      }
      switch (p.kind) {
        case ParamSpec::Kind::number:
          out[p.name] = o.number(p.name, p.lo, p.hi, p.lo_open);
          break;
        case ParamSpec::Kind::integer:
          out[p.name] = o.integer(p.name, (long long)p.lo, (long long)p.hi);
          break;
        case ParamSpec::Kind::choice:
          out[p.name] = o.enumeration(p.name, p.choices, nullptr);
          break;
      }
    }
    reader.finish();
    if (info.check_parameters) info.check_parameters(out);
  } catch (const InputError& e) {
    // Re-anchor the pointer under /solver/<name>.
    throw InputError(e.file().empty() ? sc.file : e.file(), base + e.pointer(), e.pointer().empty() || e.expected().rfind("unknown key", 0) != 0
                                                         ? e.expected()
                                                         : e.expected() + " (parameters of " + info.name + ": " + [&] {
                                                             std::string s;
                                                             for (auto& p : info.params) s += (s.empty() ? "" : ", ") + p.name;
                                                             return s.empty() ? std::string("none") : s;
                                                           }() + ")");
  }
  return out;
}

}  // namespace sph
