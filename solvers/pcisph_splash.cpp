#include "solvers/pcisph_splash.hpp"

#include "common/sph_passes.hpp"
#include "solvers/pcisph.hpp"

namespace sph {

namespace {

enum class ErrorTerm { density, divergence, max };

template <int D>
class PcisphSplash final : public PredictorCorrector<D> {
 public:
  PcisphSplash(const Json& params, const State<D>& s) : PredictorCorrector<D>(params, s) {
    const std::string e = params.at("error_term").get<std::string>();
    m_term = e == "density" ? ErrorTerm::density : e == "divergence" ? ErrorTerm::divergence : ErrorTerm::max;
    m_assign = params.at("pressure_update").get<std::string>() == "assign";
    m_compressed_only = params.at("divergence_where").get<std::string>() == "compressed";
  }
  std::string name() const override { return "pcisph_splash"; }

 protected:
  Json leaf_parameters() const override {
    const char* e = m_term == ErrorTerm::density ? "density" : m_term == ErrorTerm::divergence ? "divergence" : "max";
    return {{"error_term", e}, {"pressure_update", m_assign ? "assign" : "accumulate"},
            {"divergence_where", m_compressed_only ? "compressed" : "all"}};
  }
  bool assign_pressure() const override { return m_assign; }
  bool needs_divergence() const override { return m_term != ErrorTerm::density; }

  void density_error(const State<D>& s, Real dt, Real* err, PressureReport& report) override {
    const Index n = s.fluid.size();
    if (m_term == ErrorTerm::density) {
      density_deviation(this->m_rho_pred, s.rho0, err);
      return;
    }
    const Real* rho = this->m_rho_pred.data();
    const Real* div = this->m_div_pred.data();  // filled in the density pass (needs_divergence)
    const Real rho0 = s.rho0;
    const bool use_max = m_term == ErrorTerm::max;
    const bool compressed_only = m_compressed_only;
    // One pass: the error, and the share of particles where e_div is the larger.
    const double from_div = deterministic_sum(n, [&](Index i) {
      const Real e_div = rho[i] / rho0 * dt * div[i];  // [NLL24 eq. 18]
      const Real e_den = rho[i] - rho0;
      // divergence_where = compressed: e_div only where the prediction is at or above rho0
      // (docs/physics_notes.md: at an under-dense particle e_div <= 0 forbids the approach that
      // relieves its compressed neighbours, and a tight tolerance then has no fixed point).
      const bool div_wins = (!compressed_only || e_den >= 0) && (!use_max || e_div > e_den);
      err[i] = div_wins ? e_div : e_den;  // [NLL24 eq. 19]
      return div_wins ? 1 : 0;
    });
    report.divergence_fraction = n ? from_div / n : 0.0;
  }

 private:
  ErrorTerm m_term;
  bool m_assign;
  bool m_compressed_only;
};

}  // namespace

SolverInfo pcisph_splash_info() {
  SolverInfo info;
  info.name = "pcisph_splash";
  info.description = "Improved-splash PCISPH (Niu, Lin, Li 2024): error term max(e_div, e_den)";
  info.params = pcisph_common_params();
  info.check_parameters = pcisph_check_parameters;
  info.params.push_back({"error_term", ParamSpec::Kind::choice, "density-error term", Json("max"), 0, 0, false,
                         {"density", "divergence", "max"}});
  info.params.push_back({"pressure_update", ParamSpec::Kind::choice, "p += delta rho_err, or p = delta rho_err",
                         Json("accumulate"), 0, 0, false, {"accumulate", "assign"}});
  info.params.push_back({"divergence_where", ParamSpec::Kind::choice,
                         "where e_div enters: every particle (the paper), or only where the predicted density is at "
                         "least rho0 (e_den elsewhere)",
                         Json("all"), 0, 0, false, {"all", "compressed"}});
  info.make2 = [](const Json& p, const State<2>& s, const Scenario&) { return std::make_unique<PcisphSplash<2>>(p, s); };
  info.make3 = [](const Json& p, const State<3>& s, const Scenario&) { return std::make_unique<PcisphSplash<3>>(p, s); };
  return info;
}

}  // namespace sph
