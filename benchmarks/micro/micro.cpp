// Micro-benchmarks of the hot loops (Google Benchmark, real time: the CPU timer sees only the
// main thread). CTest smoke-runs this binary once with a tiny minimum time so none can rot.
#include <benchmark/benchmark.h>

#include "benchmarks/driver.hpp"
#include "common/setup.hpp"
#include "common/sph_passes.hpp"

using namespace sph;

namespace {

// A 3D dam-break block of about n fluid particles in a closed tank.
Scenario block_3d(long long n) {
  Json j = Json::parse(R"({"schema": "sphbench.scenario/1", "name": "micro", "dimension": 3,
    "container": {"min": [0, 0, 0], "max": [2, 1, 1]},
    "fluid": [{"min": [0, 0, 0], "max": [1, 1, 1]}],
    "time": {"end": 1}})");
  j["particles"] = n;
  return parse_scenario(j, "micro");
}

void BM_KernelW(benchmark::State& st) {
  const Kernel<3> K(KernelType::cubic_spline, 1.0f);
  Real r = 0, acc = 0;
  for (auto _ : st) {
    for (int k = 0; k < 1024; ++k) acc += K.W(r = Real(k) / 1024);
    benchmark::DoNotOptimize(acc);
  }
  st.SetItemsProcessed(st.iterations() * 1024);
}
BENCHMARK(BM_KernelW)->UseRealTime();

void BM_NeighbourRebuild(benchmark::State& st) {
  State<3> s = build_state<3>(block_3d(st.range(0)));
  for (auto _ : st) {
    s.update_neighbours();
    benchmark::DoNotOptimize(s.ff.indices.data());
  }
  st.counters["particles"] = double(s.fluid.size());
  st.counters["particles/s"] = benchmark::Counter(double(s.fluid.size()) * st.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_NeighbourRebuild)->Arg(8000)->Arg(64000)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_DensityPass(benchmark::State& st) {
  State<3> s = build_state<3>(block_3d(st.range(0)));
  for (auto _ : st) {
    compute_density(s, s.fluid.x.data(), s.fluid.rho.data());
    benchmark::DoNotOptimize(s.fluid.rho.data());
  }
  st.counters["particles/s"] = benchmark::Counter(double(s.fluid.size()) * st.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DensityPass)->Arg(8000)->Arg(64000)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_PressureForcePass(benchmark::State& st) {
  State<3> s = build_state<3>(block_3d(st.range(0)));
  compute_density(s, s.fluid.x.data(), s.fluid.rho.data());
  for (Index i = 0; i < s.fluid.size(); ++i) s.fluid.p[i] = Real(100 + i % 7);
  std::vector<Vec<3>> a(size_t(s.fluid.size()));
  for (auto _ : st) {
    pressure_acceleration(s, s.fluid.x.data(), s.fluid.rho.data(), s.fluid.p.data(), a.data());
    benchmark::DoNotOptimize(a.data());
  }
  st.counters["particles/s"] = benchmark::Counter(double(s.fluid.size()) * st.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PressureForcePass)->Arg(8000)->Arg(64000)->UseRealTime()->Unit(benchmark::kMillisecond);

// One whole step of each registered solver on the 8k block (first step from rest).
void BM_SolverStep(benchmark::State& st, const std::string& name) {
  const Scenario sc = block_3d(8000);
  RunSpec spec = prepare_run(sc, name, 1);
  const SolverInfo* info = builtin_registry().find(name);
  State<3> s0 = build_state<3>(sc);
  TimeStepRule rule;
  rule.cfl = Real(sc.cfl);
  rule.dt_max = Real(sc.dt_max);
  double iterations = 0;
  for (auto _ : st) {
    st.PauseTiming();
    State<3> s = s0;
    auto solver = info->make3(spec.parameters, s, sc);
    st.ResumeTiming();
    const StepResult r = solver->step(s, rule, nullptr);
    iterations += r.pressure.iterations;
    benchmark::DoNotOptimize(s.fluid.x.data());
  }
  st.counters["iterations"] = iterations / double(st.iterations());
  st.counters["steps/s"] = benchmark::Counter(double(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_SolverStep, wcsph, std::string("wcsph"))->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SolverStep, pcisph, std::string("pcisph"))->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SolverStep, pcisph_splash, std::string("pcisph_splash"))->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
