// The scenario reader: defaults, overrides, round trips and the messages for bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"

using namespace fjtune;
namespace fs = std::filesystem;

namespace {

// A folder of this process (several builds of fjtune may run their tests at once on one machine).
fs::path temp_dir() { return fs::temp_directory_path() / ("fjtune_config_test_" + std::to_string(::getpid())); }
struct RemoveTempDirAtExit {
  ~RemoveTempDirAtExit() {
    std::error_code ignored;
    fs::remove_all(temp_dir(), ignored);
  }
} const remove_temp_dir_at_exit;

fs::path write_temp(const std::string& name, const std::string& text) {
  const fs::path dir = temp_dir();
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

// The InputError message of loading `text` (as a file) with `sets`; "" if it loads.
std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
  const fs::path p = write_temp("case.toml", text);
  try {
    load_scenario(p.string(), sets);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Config, NoFileGivesMODELsDefaults) {
  const Scenario s = load_scenario(std::nullopt);
  EXPECT_EQ(to_toml(s), to_toml(Scenario{}));
  EXPECT_EQ(s.plant[0].R, 0.625);
  EXPECT_EQ(s.nominal[0].KE, 0.0382);
  EXPECT_EQ(s.simulation.Ts, 1e-4);
  EXPECT_EQ(s.gains_of<SlidingMode>().phi, 2.0);
}

TEST(Config, SetOverridesFileAndAcceptsBareWordsAndIntegersForReals) {
  const fs::path p = write_temp("a.toml", "[plant]\nJm = 3e-5\n[simulation]\nintegrator = \"cvode\"\n");
  const Scenario s = load_scenario(p.string(), {"plant.Jm=4e-5", "simulation.integrator=rk4", "plant.K=60",
                                                "trajectory.type=waypoints",
                                                "trajectory.waypoints=[{q=1.0, move=0.5, hold=0.1}, {q=0, move=0.5}]"});
  EXPECT_EQ(s.plant[0].Jm, 4e-5);
  EXPECT_EQ(s.simulation.integrator, IntegratorKind::Rk4);
  EXPECT_EQ(s.plant[0].K, 60.0);
  ASSERT_EQ(s.trajectory.waypoints.size(), 2u);
  EXPECT_EQ(s.trajectory.waypoints[0].hold, 0.1);
  EXPECT_EQ(s.trajectory.waypoints[1].hold, 0.0);
  EXPECT_EQ(s.nominal[0].Jm, 1e-5);
}

TEST(Config, ResolvedTomlReadsBackToTheSameScenario) {
  const Scenario s = load_scenario(std::nullopt, {"plant.Jm=2.5e-5", "nominal.R=0.7", "controller.type=smc",
                                                  "controller.smc.load_comp=false", "sensors.seed=99",
                                                  "simulation.n_sub=3", "trajectory.type=waypoints",
                                                  "trajectory.waypoints=[{q=0.7, move=0.6, hold=0.2}]",
                                                  "plant.N=50"});
  const std::string text = to_toml(s, {"header line"});
  const Scenario back = load_scenario(write_temp("round.toml", text).string());
  EXPECT_EQ(to_toml(back, {"header line"}), text);
  EXPECT_EQ(back.nominal[0].N, 50.0);  // N is shared
  EXPECT_EQ(back.sensors.seed, 99u);
}

TEST(Config, PaperTomlHoldsTheDefaultsWithACommentPerKey) {
  const std::string path = std::string(FJTUNE_SOURCE_DIR) + "/configs/paper.toml";
  EXPECT_EQ(to_toml(load_scenario(path), {}, false), to_toml(Scenario{}, {}, false));
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  for (const KeyDoc& k : config_keys()) {
    const std::string leaf = k.key.substr(k.key.rfind('.') + 1);
    // A key unset by default (an optional bound) is documented commented out: "# key = (unset)".
    auto at = text.str().find("\n" + leaf + " = ");
    if (at == std::string::npos) at = text.str().find("\n# " + leaf + " = ");
    ASSERT_NE(at, std::string::npos) << k.key;
    const std::string line = text.str().substr(at + 1, text.str().find('\n', at + 1) - at - 1);
    EXPECT_NE(line.find(" # "), std::string::npos) << "no comment on " << k.key;
  }
}

TEST(Config, BadInputIsRefusedNamingFileLineKeyAndRule) {
  const std::string file = (temp_dir() / "case.toml").string();
  EXPECT_EQ(error_of("[plant]\nR = 1.0\nJx = 1e-5\n"), file + ":3: unknown key plant.Jx (did you mean plant.Jm?)");
  EXPECT_EQ(error_of("[plant]\nJm = -1e-5\n"), file + ":2: plant.Jm must be > 0, got -1e-05");
  EXPECT_EQ(error_of("", {"plant.Jm=-1e-5"}), "--set plant.Jm=-1e-5: plant.Jm must be > 0, got -1e-05");
  EXPECT_EQ(error_of("[simulation]\nTs = 0\n"), file + ":2: simulation.Ts must be > 0, got 0");
  EXPECT_EQ(error_of("[trajectory]\ntf = 3.0\n"), file + ":2: trajectory.tf must be <= simulation.t_end = 2, got 3");
  EXPECT_EQ(error_of("[plant]\nR = \"big\"\n"), file + ":2: plant.R must be a number (ohm), got a string");
  EXPECT_EQ(error_of("[nominal]\neta = 1.5\n"), file + ":2: nominal.eta must be <= 1 (an efficiency), got 1.5");
  EXPECT_EQ(error_of("", {"simulation.integrator=euler"}),
            "--set simulation.integrator=euler: simulation.integrator must be one of rk4, cvode, got \"euler\"");
  EXPECT_EQ(error_of("", {"nominal.N=70"}),
            "--set nominal.N=70: unknown key nominal.N (N is known exactly and shared: set plant.N)");
  EXPECT_EQ(error_of("[simulation]\nn_sub = 1.5\n"), file + ":2: simulation.n_sub must be an integer, got a number");
  EXPECT_EQ(error_of("[controller.smc]\nload_comp = 1\n"), file + ":2: controller.smc.load_comp must be true or false, got an integer");
  EXPECT_EQ(error_of("[plant\nR = 1\n").rfind(file + ":1:", 0), 0u);  // syntax error, with its line
  EXPECT_NE(error_of("[plant\nR = 1\n").find("TOML syntax error"), std::string::npos);
  EXPECT_EQ(error_of("", {"plant.Jm"}), "--set plant.Jm: expected KEY=VALUE");
  EXPECT_EQ(error_of("", {"plant.Jm=1e-5 x"}), "--set plant.Jm=1e-5 x: 1e-5 x is not a TOML value");
  EXPECT_EQ(error_of("[trajectory]\ntype = \"waypoints\"\nwaypoints = [{q = 1.0, move = -1}]\n"),
            file + ":3: trajectory.waypoints[0].move must be > 0, got -1");
  EXPECT_EQ(error_of("[trajectory]\ntype = \"waypoints\"\nwaypoints = [{q = 1.0, move = 3}]\n"),
            file + ":3: trajectory.waypoints must end by simulation.t_end = 2 s, but the last move ends at 3 s");
  EXPECT_EQ(error_of("[trajectory]\nwaypoints = [{q = 1.0, speed = 3}]\n"),
            file + ":2: trajectory.waypoints[0]: unknown key speed (a waypoint has q, move, hold)");
  EXPECT_EQ(error_of("", {"current_loop.bandwidth_hz=6000"}),
            "--set current_loop.bandwidth_hz=6000: current_loop.bandwidth_hz must be < the Nyquist frequency 1/(2 Ts) = 5000 Hz, got 6000");
  EXPECT_EQ(error_of("", {"nominal.Kt=0"}), "--set nominal.Kt=0: nominal.Kt must be > 0, got 0");
  // No torque constant, no equilibrium to start from (the initial current would be infinite).
  EXPECT_EQ(error_of("", {"plant.Kt=0"}), "--set plant.Kt=0: plant.Kt must be > 0, got 0");
  EXPECT_EQ(error_of("[plant]\nR = nan\n"), file + ":2: plant.R must be finite, got nan");
}

TEST(Config, MissingFileIsNamed) {
  try {
    load_scenario(std::string("/nonexistent/x.toml"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/x.toml: cannot read the file");
  }
}

TEST(Config, EveryShippedConfigLoads) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(FJTUNE_SOURCE_DIR) / "configs")) {
    if (entry.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(load_config(entry.path().string())) << entry.path();
    ++n;
  }
  EXPECT_GE(n, 2);
  const Config robust = load_config(std::string(FJTUNE_SOURCE_DIR) + "/configs/robust-example.toml");
  EXPECT_EQ(robust.uncertainty.varied().size(), 3u);
  EXPECT_EQ(scenario_deltas(robust.uncertainty).size(), 9u);
}

TEST(Config, TuningAndUncertaintyKeysAreChecked) {
  EXPECT_EQ(error_of("", {"tuning.local_algorithm=LN_FOO"}),
            "--set tuning.local_algorithm=LN_FOO: tuning.local_algorithm must be one of LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD, LN_COBYLA, none, got \"LN_FOO\"");
  EXPECT_EQ(error_of("", {"tuning.bounds.Ks=[1.0, 0.5]"}), "--set tuning.bounds.Ks=[1.0, 0.5]: tuning.bounds.Ks must have lo < hi, got [1, 0.5]");
  EXPECT_EQ(error_of("", {"tuning.bounds.K1=\"x\""}), "--set tuning.bounds.K1=\"x\": tuning.bounds.K1 must be [lo, hi] or one number (fixed), got a string");
  EXPECT_EQ(error_of("", {"tuning.cost.itae_theta=0", "tuning.cost.tv_voltage=0"}),
            "tuning.cost needs at least one weight > 0");
  EXPECT_EQ(error_of("", {"tuning.cost.speed=1"}), "--set tuning.cost.speed=1: unknown key tuning.cost.speed");
  EXPECT_EQ(error_of("", {"uncertainty.Jm.range=1.2"}),
            "--set uncertainty.Jm.range=1.2: uncertainty.Jm.range must be < 1 for a uniform error (the parameter must stay positive), got 1.2");
  EXPECT_EQ(error_of("", {"uncertainty.Jm.range=1.2", "uncertainty.Jm.distribution=lognormal"}), "");
  EXPECT_EQ(error_of("", {"tuning.starts=0"}), "--set tuning.starts=0: tuning.starts must be in [1, 256], got 0");
  const Config c = load_config(std::nullopt, {"tuning.constraints.peak_current=6.5", "tuning.bounds.phi=2.0"});
  EXPECT_EQ(c.tuning.constraints[8].value(), 6.5);
  EXPECT_TRUE(c.tuning.bounds[5].fixed);
  const std::string text = to_toml(c);
  EXPECT_NE(text.find("peak_current = 6.5"), std::string::npos);
  EXPECT_NE(text.find("phi = 2.0"), std::string::npos);
  EXPECT_EQ(to_toml(load_config(write_temp("c.toml", text).string())), text);  // round trip
}
