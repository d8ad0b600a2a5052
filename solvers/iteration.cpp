#include "solvers/iteration.hpp"

namespace sph {

std::vector<ParamSpec> iteration_params(const IterationDefaults& d) {
  const std::string what = d.prefix.empty() ? "pressure" : d.prefix.substr(0, d.prefix.size() - 1);
  return {
      {d.prefix + "min_iterations", ParamSpec::Kind::integer, "least " + what + " iterations per step", Json(d.min_iterations), 1, 1000, false, {}},
      {d.prefix + "max_iterations", ParamSpec::Kind::integer,
       "most " + what + " iterations per step (steps that stop here are counted)", Json(d.max_iterations), 1, 100000, false, {}},
      {d.tolerance_name, ParamSpec::Kind::number, d.tolerance_doc, Json(d.tolerance), 0, 1, true, {}},
      {d.prefix + "stop_rule", ParamSpec::Kind::choice,
       "which error meets " + d.tolerance_name + ": the mean over fluid particles, or the largest", Json("mean"), 0, 0, false,
       {"mean", "max"}},
  };
}

IterationControl read_iteration_control(const Json& params, const IterationDefaults& d) {
  IterationControl c;
  c.min_iterations = params.at(d.prefix + "min_iterations").get<int>();
  c.max_iterations = params.at(d.prefix + "max_iterations").get<int>();
  c.tolerance = params.at(d.tolerance_name).get<double>();
  c.rule = params.at(d.prefix + "stop_rule").get<std::string>() == "max" ? StopRule::max : StopRule::mean;
  if (c.min_iterations > c.max_iterations)
    throw InputError("", "/" + d.prefix + "min_iterations", "expected " + d.prefix + "min_iterations <= " + d.prefix + "max_iterations, got " +
                                 std::to_string(c.min_iterations) + " > " + std::to_string(c.max_iterations));
  return c;
}

void write_iteration_control(Json& params, const IterationControl& c, const IterationDefaults& d) {
  params[d.prefix + "min_iterations"] = c.min_iterations;
  params[d.prefix + "max_iterations"] = c.max_iterations;
  params[d.tolerance_name] = c.tolerance;
  params[d.prefix + "stop_rule"] = c.rule == StopRule::max ? "max" : "mean";
}

}  // namespace sph
