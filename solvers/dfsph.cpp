#include "solvers/dfsph.hpp"

#include "common/parallel.hpp"
#include "common/sph_passes.hpp"
#include "solvers/iteration.hpp"
#include "solvers/pcisph_base.hpp"

namespace sph {

namespace {

const IterationDefaults density_iteration{"", "max_density_error",
                                          "stop when the stop rule's compression max(rho* - rho0, 0)/rho0 is at most this",
                                          2, 100, 1e-4};
const IterationDefaults divergence_iteration{
    "divergence_", "max_divergence_error",
    "stop the divergence solve when the stop rule's max(Drho/Dt, 0) dt/rho0 is at most this", 1, 100, 0.001};

template <int D>
class Dfsph final : public Solver<D> {
 public:
  Dfsph(const Json& params, const State<D>& s)
      : m_density(read_iteration_control(params, density_iteration)),
        m_divergence(read_iteration_control(params, divergence_iteration)),
        m_divergence_solve(params.at("divergence_solve").get<std::string>() == "on"),
        m_warm_fraction(params.at("warm_start").get<double>()),
        m_omega(params.at("omega").get<double>()),
        m_diag_floor(pressure_diagonal_floor(s)) {}
  std::string name() const override { return "dfsph"; }
  Json parameters() const override {
    Json p;
    write_iteration_control(p, m_density, density_iteration);
    write_iteration_control(p, m_divergence, divergence_iteration);
    p["divergence_solve"] = m_divergence_solve ? "on" : "off";
    p["warm_start"] = m_warm_fraction;
    p["omega"] = m_omega;
    return p;
  }

 protected:
  void solve_pressure(State<D>& s, Real dt, PressureReport& report) override {
    const Index n = s.fluid.size();
    const size_t count = size_t(n);
    m_inv_diag.resize(count);
    m_v_star.resize(count);
    m_a_inc.resize(count);
    m_sum.resize(count);
    m_total.resize(count);
    m_warm_density.resize(count, Real(0));  // per particle id (ids are 0..n-1)
    m_warm_divergence.resize(count, Real(0));
    this->m_pass_scratch.resize(count);
    Real* inv_diag = m_inv_diag.data();
    Real* inc = this->m_pass_scratch.data();  // this iteration's pr increments
    Real* sum = m_sum.data();                 // the solve's pr so far
    Vec<D>* v_star = m_v_star.data();
    Vec<D>* a_inc = m_a_inc.data();
    Vec<D>* a_p = this->m_a_pressure.data();
    const Vec<D>* v = s.fluid.v.data();
    const Vec<D>* a_other = this->m_a_other.data();
    const Real* rho = s.fluid.rho.data();
    const Index* id = s.fluid.id.data();
    const Real rho0 = s.rho0, inv_rho0 = Real(1) / s.rho0, inv_dt = Real(1) / dt;
    const StepGradients<D>& grad = this->m_grad;
    const Real warm = Real(m_warm_fraction);
    const Real omega = Real(m_omega);

    pressure_diagonal(s, grad, inv_diag);
    const Real floor = Real(m_diag_floor);
    parallel_for(n, [&](Index i) {
      inv_diag[i] = inv_diag[i] > floor ? Real(1) / inv_diag[i] : Real(0);
      v_star[i] = v[i];
      a_p[i].setZero();
    });
    // v* and a_p take the increments' force; the solve's sum takes the increments.
    // The walls carry the increments' extrapolated pressure (linear: no hydrostatic term; the
    // increments are >= 0, so it is >= 0), the hydrostatic term being applied once, below.
    const auto apply = [&] {
      pressure_force(s, grad, inc, this->wall_pr(s, inc, rho, false), a_inc, [&](Index i) {
        a_p[i] += a_inc[i];
        v_star[i] += dt * a_inc[i];
        sum[i] += inc[i];
      });
    };
    const auto reduce = [&](auto&& error_and_increment) {
      const SumsAndMax<1> e = deterministic_reduce(n, SumsAndMax<1>{}, [&](SumsAndMax<1>& a, Index i) {
        const double c = error_and_increment(i);
        a.sum[0] += c;
        a.max = std::max(a.max, c);
      });
      return IterationError{e.sum[0] / double(std::max<Index>(n, 1)), e.max};
    };
    // Starts a solve: sum = 0, then the warm start's increments: warm_start (default a quarter)
    // times the previous sums, at the particles that the solve's v* compresses (Drho/Dt > 0, or
    // rho* > rho0). The increments only push (they are >= 0), so a warm start cannot be taken
    // back within the step: the previous sums in full diverged on a settling tank (47294b4), and
    // halved everywhere left it ringing (largest speed 0.29 m/s after 0.54 s, against 0.12 m/s
    // like this). At a half a deep tank boils, as under IISPH; what a quarter and 0 cost the dam
    // break: docs/physics_notes.md ("Warm starts in deep tanks").
    const auto warm_start = [&](const std::vector<Real>& previous, Real scale, bool density) {
      parallel_for(n, [&](Index i) {
        sum[i] = 0;
        const Real rate = density_rate_at(s, grad, v_star, i);
        const bool compressed = density ? rho[i] + dt * rate > rho0 : rate > Real(0);
        inc[i] = compressed ? warm * previous[size_t(id[i])] * scale : Real(0);
      });
      apply();
    };
    const auto keep = [&](std::vector<Real>& previous, Real scale) {
      parallel_for(n, [&](Index i) { previous[size_t(id[i])] = sum[i] * scale; });
    };

    // A particle without an inner neighbourhood (has_inner_neighbourhood) gets no divergence
    // correction (SPlisHSPlasH's DFSPH skips it): near the free surface the rate's sum lacks
    // neighbours, and its Jacobi correction was measured to throw splash particles out
    // (dam_break_2d diverged at t = 0.78 s; a quarter of the neighbourhood, the splash rule's,
    // still diverged at 0.65 s).
    if (m_divergence_solve) {
      // The previous sums are stored times dt (a velocity potential: dt-free).
      warm_start(m_warm_divergence, inv_dt, false);
      const IterationOutcome o = iterate(
          m_divergence,
          [&] {
            return reduce([&](Index i) {
              const bool inner = has_inner_neighbourhood(s, i);
              const Real rate = inner ? std::max(density_rate_at(s, grad, v_star, i), Real(0)) : Real(0);
              inc[i] = omega * rate * inv_diag[i] * inv_dt;  // [BK17 eq. 15], relaxed
              return double(rate * dt * inv_rho0);
            });
          },
          [&](bool last) {
            if (!last) apply();
          });
      keep(m_warm_divergence, dt);
      std::copy(sum, sum + n, m_total.data());
      report.divergence_iterations = o.iterations;
      report.divergence_error = o.error;
      report.divergence_max_iterations_hit = o.max_iterations_hit;
    }

    if (!m_divergence_solve) std::fill(m_total.begin(), m_total.end(), Real(0));
    parallel_for(n, [&](Index i) { v_star[i] += dt * a_other[i]; });
    // The walls' hydrostatic pressure (boundary.pressure = extrapolate), once per step, with the
    // body force it balances: the density solve's increments carry only the linear part.
    if (s.wall_pressure == WallPressureMode::extrapolate) {
      std::fill(a_inc, a_inc + n, Vec<D>::Zero());
      add_wall_pressure_acceleration(s, grad, this->m_walls.update(s, nullptr, nullptr, true), a_inc);
      parallel_for(n, [&](Index i) {
        a_p[i] += a_inc[i];
        v_star[i] += dt * a_inc[i];
      });
    }
    warm_start(m_warm_density, Real(1), true);
    const Real inv_dt2 = inv_dt * inv_dt;
    const IterationOutcome o = iterate(
        m_density,
        [&] {
          return reduce([&](Index i) {
            const Real excess = std::max(rho[i] + dt * density_rate_at(s, grad, v_star, i) - rho0, Real(0));
            inc[i] = omega * excess * inv_diag[i] * inv_dt2;  // [BK17 eq. 12], relaxed
            return double(excess * inv_rho0);
          });
        },
        [&](bool last) {
          if (!last) apply();
        });
    keep(m_warm_density, Real(1));
    // The pressure as it acts: both solves' pr summed, p = pr rho^2 (what probes, snapshots and
    // the wall force show).
    Real* p = s.fluid.p.data();
    Real* total = m_total.data();
    parallel_for(n, [&](Index i) {
      total[i] += sum[i];
      p[i] = total[i] * rho[i] * rho[i];
    });
    this->m_final_pr = total;
    this->m_final_rho = rho;
    report.iterations = o.iterations;
    report.solver_error = o.error;
    report.max_iterations_hit = o.max_iterations_hit;
    report.iteration_diverged = o.diverged;
    report.compression_max = o.last.max;
  }

 private:
  IterationControl m_density, m_divergence;
  bool m_divergence_solve;
  double m_warm_fraction;  // warm_start
  double m_omega;          // omega: the increments' relaxation
  double m_diag_floor;
  std::vector<Real> m_inv_diag, m_sum, m_total, m_warm_density, m_warm_divergence;
  std::vector<Vec<D>> m_v_star, m_a_inc;
};

}  // namespace

SolverInfo dfsph_info() {
  SolverInfo info;
  info.name = "dfsph";
  info.description =
      "Divergence-free SPH (Bender & Koschier 2015, SCA; 2017, IEEE TVCG 23(3)): a divergence solve and a "
      "constant-density solve";
  info.params = iteration_params(density_iteration);
  for (auto& p : iteration_params(divergence_iteration)) info.params.push_back(p);
  info.check_parameters = [](const Json& p) {
    read_iteration_control(p, density_iteration);
    read_iteration_control(p, divergence_iteration);
  };
  info.params.push_back({"divergence_solve", ParamSpec::Kind::choice, "the divergence solve before the density solve",
                         Json("on"), 0, 0, false, {"on", "off"}});
  info.params.push_back({"warm_start", ParamSpec::Kind::number,
                         "fraction of the previous step's pressure sums each solve starts from, at the particles it "
                         "compresses (0: from zero)",
                         Json(0.25), 0, 1, false, {}});
  // omega < 1: why, and the measurements behind 0.7, in solvers/dfsph.hpp and
  // docs/physics_notes.md ("DFSPH's relaxation").
  info.params.push_back({"omega", ParamSpec::Kind::number,
                         "relaxation of both solves' Jacobi increments (1: unrelaxed, as Bender & Koschier)", Json(0.7),
                         0, 1, true, {}});
  info.make2 = [](const Json& p, const State<2>& s, const Scenario&) { return std::make_unique<Dfsph<2>>(p, s); };
  info.make3 = [](const Json& p, const State<3>& s, const Scenario&) { return std::make_unique<Dfsph<3>>(p, s); };
  return info;
}

}  // namespace sph
