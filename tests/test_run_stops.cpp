// A run ends exactly at time.end and writes each snapshot exactly at its time (the step that
// would cross a stop is shortened, TimeStepRule::t_stop), under CFL and fixed steps; a sliver
// left by rounding is merged into the step before instead of a degenerate step; the .pvd lists
// every snapshot with its time.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "benchmarks/driver.hpp"

using namespace sph;

namespace {

Json tank(const Json& time, const Json& snapshots) {
  Json j = Json::parse(R"({
    "schema": "sphbench.scenario/1", "name": "stops", "dimension": 2,
    "container": {"min": [0, 0], "max": [0.4, 0.6]},
    "fluid": [{"min": [0, 0], "max": [0.4, 0.3]}, {"min": [0.1, 0.4], "max": [0.2, 0.5], "velocity": [0, -1]}],
    "spacing": 0.04,
    "physics": {"viscosity": 0.01},
    "measure": {"every": 1}
  })");
  j["time"] = time;
  j["measure"]["snapshots"] = snapshots;
  return j;
}

class TempDir {
 public:
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("sphbench-stops-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::filesystem::path path;
};

Json run(const Json& scenario, const std::string& out, const std::string& solver = "pcisph") {
  set_threads(1);
  RunSpec spec = prepare_run(parse_scenario(scenario, "inline.json"), solver, 1);
  spec.out = out;
  return run_simulation(spec);
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The result's snapshots land on their times, the files exist, and the .pvd lists each with
// its simulated time.
void check_snapshots(const Json& r, const std::vector<double>& times, const TempDir& dir, const std::string& stem) {
  ASSERT_EQ(r["snapshots"].size(), times.size());
  const std::string pvd = slurp(dir.path / (stem + ".pvd"));
  const std::regex dataset("<DataSet timestep=\"([^\"]*)\" group=\"\" part=\"0\" file=\"([^\"]*)\"/>");
  std::vector<std::pair<double, std::string>> listed;
  for (auto it = std::sregex_iterator(pvd.begin(), pvd.end(), dataset); it != std::sregex_iterator(); ++it)
    listed.emplace_back(std::stod((*it)[1]), (*it)[2]);
  ASSERT_EQ(listed.size(), times.size()) << pvd;
  for (size_t k = 0; k < times.size(); ++k) {
    const Json& e = r["snapshots"][k];
    EXPECT_EQ(e["time"].get<double>(), times[k]);
    EXPECT_EQ(e["sim_time"].get<double>(), times[k]) << "snapshot " << k << " not written at its time";
    const std::string file = e["file"].get<std::string>();
    EXPECT_TRUE(std::filesystem::is_regular_file(dir.path / file)) << file;
    EXPECT_EQ(file.substr(file.size() - 4), ".vtp");
    EXPECT_EQ(listed[k].first, e["sim_time"].get<double>());
    EXPECT_EQ(listed[k].second, file);
  }
}

}  // namespace

TEST(RunStops, CflRunEndsAtTimeEndAndSnapshotsLandOnTheirTimes) {
  TempDir dir;
  const std::vector<double> times = {0.0, 0.0123, 0.02, 0.0371};
  const Json r = run(tank({{"end", 0.0371}, {"dt", "cfl"}, {"dt_max", 0.003}}, times), (dir.path / "cfl.json").string());
  ASSERT_EQ(r["status"], "ok");
  EXPECT_EQ(r["summary"]["sim_time"].get<double>(), 0.0371);
  // Every step is positive and none is longer than dt_max.
  const Json& dt = r["series"]["dt"];
  ASSERT_EQ(dt.size(), r["summary"]["steps"].get<size_t>());
  for (auto& d : dt) {
    EXPECT_GT(d.get<double>(), 0.0);
    EXPECT_LE(d.get<double>(), double(Real(0.003)));
  }
  check_snapshots(r, times, dir, "cfl");
}

TEST(RunStops, FixedStepRunEndsAtTimeEndWhenItIsNotAMultipleOfDt) {
  TempDir dir;
  // dt 0.002 into 0.0151: whole steps, each snapshot's shortened step, and a last 0.0011 step.
  const std::vector<double> times = {0.0033, 0.007};
  const Json r = run(tank({{"end", 0.0151}, {"dt", 0.002}}, times), (dir.path / "fixed.json").string(), "wcsph");
  ASSERT_EQ(r["status"], "ok");
  EXPECT_EQ(r["summary"]["sim_time"].get<double>(), 0.0151);
  const Json& dt = r["series"]["dt"];
  // 0 .. 0.002 .. 0.0033 | .. 0.0053 .. 0.007 | .. 0.009 .. 0.011 .. 0.013 .. 0.015 .. 0.0151
  const std::vector<double> expected = {0.002, 0.0013, 0.002, 0.0017, 0.002, 0.002, 0.002, 0.002, 0.0001};
  ASSERT_EQ(dt.size(), expected.size()) << dt.dump();
  for (size_t k = 0; k < expected.size(); ++k) EXPECT_NEAR(dt[k].get<double>(), expected[k], 1e-9) << k;
  check_snapshots(r, times, dir, "fixed");
}

TEST(RunStops, ASliverLeftByRoundingIsMergedIntoTheLastStep) {
  TempDir dir;
  // time.end a hair (5e-7 of a step) beyond 3 fixed steps: three steps, the last stretched,
  // rather than a fourth step of about 1e-9 s.
  const double end = 0.006 + 1e-9;
  const Json r = run(tank({{"end", end}, {"dt", 0.002}}, Json::array()), (dir.path / "sliver.json").string(), "wcsph");
  ASSERT_EQ(r["status"], "ok");
  EXPECT_EQ(r["summary"]["sim_time"].get<double>(), end);
  ASSERT_EQ(r["summary"]["steps"].get<int>(), 3);
  const double last = r["series"]["dt"][2].get<double>();
  EXPECT_GE(last, double(Real(0.002)) * (1 - 1e-6));
  EXPECT_LE(last, double(Real(0.002)) * (1 + stop_merge_fraction));
}

// Under adaptive steps the step before a stop is never a sliver: what is left after the last
// whole step, when under two steps, is taken in two equal halves.
TEST(RunStops, AdaptiveStepsSplitTheLastTwoStepsEvenly) {
  EXPECT_DOUBLE_EQ(stop_split_dt(1.0, 0.5, 1.9), 0.45);  // 0.9 left: two of 0.45, not 0.5 + 0.4
  EXPECT_DOUBLE_EQ(stop_split_dt(1.0, 0.5, 2.1), 0.5);   // 1.1 left: a whole step first
  EXPECT_DOUBLE_EQ(stop_split_dt(1.0, 0.5, 1.5000001), 0.25000005);
  TempDir dir;
  const std::vector<double> times = {0.0123, 0.02};
  const Json r = run(tank({{"end", 0.0371}, {"dt", "cfl"}, {"dt_max", 0.003}}, times), (dir.path / "split.json").string());
  ASSERT_EQ(r["status"], "ok");
  const Json& dt = r["series"]["dt"];
  const Json& t = r["series"]["t"];
  // Every step is at least half of the step before it, except where the rule itself shrank the
  // step (iteration adaptation: 0.9 a step at most, rejection: halves).
  for (size_t k = 1; k < dt.size(); ++k)
    EXPECT_GE(dt[k].get<double>(), 0.45 * dt[k - 1].get<double>()) << "step " << k << " at t = " << t[k].get<double>();
  check_snapshots(r, {0.0123, 0.02}, dir, "split");
}

TEST(RunStops, StepReachesStopRule) {
  EXPECT_TRUE(step_reaches_stop(1.0, 0.5, 1.4));    // would cross: shortened
  EXPECT_TRUE(step_reaches_stop(1.0, 0.5, 1.5));    // lands exactly
  EXPECT_TRUE(step_reaches_stop(1.0, 0.5, 1.5 + 0.5 * 0.5 * stop_merge_fraction));  // sliver: stretched
  EXPECT_FALSE(step_reaches_stop(1.0, 0.5, 1.5 + 0.5 * 2 * stop_merge_fraction));   // a real step is left
  EXPECT_FALSE(step_reaches_stop(1.0, 0.5, std::numeric_limits<double>::infinity()));
}
