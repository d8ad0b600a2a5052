#include "solvers/pcisph.hpp"

namespace sph {

namespace {

template <int D>
class Pcisph final : public PredictorCorrector<D> {
 public:
  Pcisph(const Json& params, const State<D>& s) : PredictorCorrector<D>(params, s) {}
  std::string name() const override { return "pcisph"; }

 protected:
  void density_error(const State<D>& s, Real, Real* err, PressureReport&) override {
    density_deviation(this->m_rho_pred, s.rho0, err);  // [SP09 eq. 7]
  }
};

}  // namespace

SolverInfo pcisph_info() {
  SolverInfo info;
  info.name = "pcisph";
  info.description = "Classic PCISPH (Solenthaler & Pajarola 2009): error term rho* - rho0";
  info.params = pcisph_common_params();
  info.check_parameters = pcisph_check_parameters;
  info.make2 = [](const Json& p, const State<2>& s, const Scenario&) { return std::make_unique<Pcisph<2>>(p, s); };
  info.make3 = [](const Json& p, const State<3>& s, const Scenario&) { return std::make_unique<Pcisph<3>>(p, s); };
  return info;
}

}  // namespace sph
