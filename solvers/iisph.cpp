#include "solvers/iisph.hpp"

#include <algorithm>

#include "common/parallel.hpp"
#include "common/sph_passes.hpp"
#include "solvers/iteration.hpp"
#include "solvers/pcisph_base.hpp"

namespace sph {

namespace {

const IterationDefaults iisph_iteration{"", "max_density_error",
                                        "stop when the stop rule's compression max(rho^l - rho0, 0)/rho0 is at most this", 2,
                                        100, 1e-4};

template <int D>
class Iisph final : public Solver<D> {
 public:
  Iisph(const Json& params, const State<D>& s)
      : m_control(read_iteration_control(params, iisph_iteration)),
        m_omega(params.at("omega").get<double>()),
        m_warm(params.at("warm_start").get<double>()),
        m_diag_floor(pressure_diagonal_floor(s)) {}
  std::string name() const override { return "iisph"; }
  Json parameters() const override {
    Json p;
    write_iteration_control(p, m_control, iisph_iteration);
    p["omega"] = m_omega;
    p["warm_start"] = m_warm;
    return p;
  }

 protected:
  void solve_pressure(State<D>& s, Real dt, PressureReport& report) override {
    const Index n = s.fluid.size();
    const size_t count = size_t(n);
    m_diag.resize(count);
    m_rho_adv.resize(count);
    m_v_adv.resize(count);
    this->m_pass_scratch.resize(count);
    Real* p = s.fluid.p.data();  // the last step's pressure, reordered with the particles
    Real* pr = this->m_pass_scratch.data();
    Real* diag = m_diag.data();
    Real* rho_adv = m_rho_adv.data();
    Vec<D>* v_adv = m_v_adv.data();
    Vec<D>* a_p = this->m_a_pressure.data();
    const Vec<D>* v = s.fluid.v.data();
    const Vec<D>* a_other = this->m_a_other.data();
    const Real* rho = s.fluid.rho.data();
    const Real rho0 = s.rho0, omega = Real(m_omega), warm = Real(m_warm), dt2 = dt * dt;

    pressure_diagonal(s, this->m_grad, diag);
    const Real floor = Real(m_diag_floor);
    parallel_for(n, [&](Index i) { v_adv[i] = v[i] + dt * a_other[i]; });
    parallel_for(n, [&](Index i) {
      rho_adv[i] = rho[i] + dt * density_rate_at(s, this->m_grad, v_adv, i);  // [ICS+14 eq. 4]
      diag[i] = diag[i] > floor ? -dt2 * diag[i] / (rho[i] * rho[i]) : Real(0);  // a_ii
      p[i] = warm * p[i];                                                      // warm start
      pr[i] = p[i] / (rho[i] * rho[i]);
    });
    // An iteration: the pressure force of p^l, then one pass for (A p^l)_i, the compression it
    // leaves, and the Jacobi update with its p/rho^2 into the other pair of arrays (swapped in
    // only if the loop goes on: no copy per iteration).
    m_p_next.resize(count);
    m_pr_next.resize(count);
    Real* p_next = m_p_next.data();
    Real* pr_next = m_pr_next.data();
    const auto step = [&] {
      this->pressure_force_walls(s, pr, rho, a_p, [](Index) {});
      const SumsAndMax<1> e = deterministic_reduce(n, SumsAndMax<1>{}, [&](SumsAndMax<1>& a, Index i) {
        const Real rho_l = rho_adv[i] + dt2 * density_rate_at(s, this->m_grad, a_p, i);
        const double c = double(compression_error(rho_l, rho0));
        a.sum[0] += c;
        a.max = std::max(a.max, c);
        // A particle without neighbours has a_ii = 0 and no pressure.
        p_next[i] = diag[i] < Real(0) ? std::max(Real(0), p[i] + omega * (rho0 - rho_l) / diag[i]) : Real(0);  // [ICS+14 eq. 12]
        pr_next[i] = p_next[i] / (rho[i] * rho[i]);
      });
      return IterationError{e.sum[0] / double(std::max<Index>(n, 1)), e.max};
    };
    const auto finish = [&](bool last) {
      if (last) return;  // a_p is the force of the p whose error was measured
      std::swap(p, p_next);
      std::swap(pr, pr_next);
    };
    const IterationOutcome o = iterate(m_control, step, finish);
    if (p != s.fluid.p.data()) std::copy(p, p + n, s.fluid.p.data());
    report.iterations = o.iterations;
    report.solver_error = o.error;
    report.max_iterations_hit = o.max_iterations_hit;
    report.iteration_diverged = o.diverged;
    report.compression_max = o.last.max;
    this->m_final_pr = pr;
    this->m_final_rho = rho;
  }

 private:
  IterationControl m_control;
  double m_omega;
  double m_warm;  // warm_start
  double m_diag_floor;
  std::vector<Real> m_diag, m_rho_adv, m_p_next, m_pr_next;
  std::vector<Vec<D>> m_v_adv;
};

}  // namespace

SolverInfo iisph_info() {
  SolverInfo info;
  info.name = "iisph";
  info.description =
      "Implicit incompressible SPH (Ihmsen, Cornelis, Solenthaler, Horvath, Teschner 2014, IEEE TVCG 20(3)): pressure "
      "Poisson equation by relaxed Jacobi";
  info.params = iteration_params(iisph_iteration);
  info.check_parameters = [](const Json& p) { read_iteration_control(p, iisph_iteration); };
  info.params.push_back({"omega", ParamSpec::Kind::number, "relaxation of the Jacobi update", Json(0.5), 0, 1, true, {}});
  // A quarter by default, not the paper's half: the warm start carries the solve's unconverged
  // smooth error from step to step, and at a half a deep tank does not settle (2D: 80 rows by 40
  // and 80 columns, 120 rows by 10: the floor pressure swings by more than rho0 g H between steps),
  // where a quarter and 0 settle up to 120 rows by 40 and cost 24% and 42% more evaluations on
  // dam_break_2d (docs/physics_notes.md, "Warm starts in deep tanks").
  info.params.push_back({"warm_start", ParamSpec::Kind::number,
                         "fraction of the previous step's pressure each solve starts from (0: from zero)", Json(0.25), 0,
                         1, false, {}});
  info.make2 = [](const Json& p, const State<2>& s, const Scenario&) { return std::make_unique<Iisph<2>>(p, s); };
  info.make3 = [](const Json& p, const State<3>& s, const Scenario&) { return std::make_unique<Iisph<3>>(p, s); };
  return info;
}

}  // namespace sph
