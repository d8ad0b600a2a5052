#include "solvers/wcsph.hpp"

#include <cmath>

#include "common/sph_passes.hpp"

namespace sph {

template <int D>
double wcsph_default_sound_speed(const State<D>& s) {
  const Real g = s.gravity.norm();
  double H = 0;
  if (g > 0 && s.fluid.size() > 0) {
    const Vec<D> up = -s.gravity / g;
    double lo = 1e300, hi = -1e300;
    for (auto& x : s.fluid.x) {
      lo = std::min(lo, double(up.dot(x)));
      hi = std::max(hi, double(up.dot(x)));
    }
    H = hi - lo + s.dx;  // lattice extent plus half a spacing each side
  }
  const double v0 = max_speed(s);
  return 10.0 * (std::sqrt(2.0 * g * H) + v0);
}

namespace {

template <int D>
class Wcsph final : public Solver<D> {
 public:
  Wcsph(const Json& params, const State<D>& s, const Scenario& sc) {
    m_gamma = params.at("gamma").get<double>();
    if (params.at("c").is_null()) {
      m_c = wcsph_default_sound_speed(s);
      if (!(m_c > 0))
        throw InputError(sc.file, "/solver/wcsph/c", "expected a speed of sound: this scene has no gravity and no initial motion to derive it from");
    } else {
      m_c = params.at("c").get<double>();
    }
    m_B = s.rho0 * m_c * m_c / m_gamma;
  }
  std::string name() const override { return "wcsph"; }
  bool iterative() const override { return false; }
  Json parameters() const override {
    Json p;
    p["c"] = m_c;
    p["gamma"] = m_gamma;
    p["B"] = m_B;
    return p;
  }

 protected:
  void solve_pressure(State<D>& s, Real, PressureReport&) override {
    const Real B = Real(m_B), gamma = Real(m_gamma), rho0 = s.rho0;
    Real* p = s.fluid.p.data();
    const Real* rho = s.fluid.rho.data();
    this->m_pass_scratch.resize(size_t(s.fluid.size()));
    Real* pr = this->m_pass_scratch.data();
    parallel_for(s.fluid.size(), [&](Index i) {
      p[i] = wcsph_pressure(rho[i], rho0, B, gamma);  // [BT07 eq. 6]
      pr[i] = p[i] / (rho[i] * rho[i]);
    });
    this->pressure_force_walls(s, pr, rho, this->m_a_pressure.data(), [](Index) {});
    this->m_final_pr = pr;
    this->m_final_rho = rho;
  }
  Real dt_bound(const State<D>& s, Real v_max, const TimeStepRule& rule) const override {
    return rule.cfl * s.dx / (Real(m_c) + v_max);
  }

 private:
  double m_c = 0, m_gamma = 7, m_B = 0;
};

}  // namespace

SolverInfo wcsph_info() {
  SolverInfo info;
  info.name = "wcsph";
  info.description = "Weakly compressible SPH (Becker & Teschner 2007): Tait equation of state, explicit";
  info.params = {
      {"c", ParamSpec::Kind::number, "speed of sound [m/s]; default 10 (sqrt(2|g|H) + max initial speed)", Json(nullptr), 0, 1e6, true, {}},
      {"gamma", ParamSpec::Kind::number, "exponent of the Tait equation", Json(7.0), 1, 20, false, {}},
  };
  info.make2 = [](const Json& p, const State<2>& s, const Scenario& sc) { return std::make_unique<Wcsph<2>>(p, s, sc); };
  info.make3 = [](const Json& p, const State<3>& s, const Scenario& sc) { return std::make_unique<Wcsph<3>>(p, s, sc); };
  return info;
}

template double wcsph_default_sound_speed<2>(const State<2>&);
template double wcsph_default_sound_speed<3>(const State<3>&);

}  // namespace sph
