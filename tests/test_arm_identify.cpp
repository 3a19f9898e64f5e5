// Identification of an arm (docs/model.md section 8): the reader of suffixed logs, recovery of each
// joint's winding, motor, spring and link parameters from simulate's 2-joint experiment on a
// plant 10-30 % off nominal (clean: to 1 %; noisy: within three standard errors; from data
// simulated more finely than the fit's model: within a few %), the base-parameter combination a
// planar arm's data cannot split, and the command line (suffixed keys, refusals).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune::identification {
namespace {

const std::string kArm = std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml";
constexpr std::size_t kP = kParamInfo.size();

// The default arm with its true plant 10-30 % off the nominal model (configs/arm2.toml), the
// nominal left at the datasheet values; the experiment's dither on both joints.
const std::vector<std::string> kOffNominal{
    "plant.R=[0.75, 0.53125]",        // +20 %, -15 %
    "plant.L=[1.35575e-3, 1.914e-3]",  // -15 %, +20 %
    "plant.KE=[0.04202, 0.03438]",    // +10 %, -10 %
    "plant.Kt=[0.04202, 0.03438]",
    "plant.Jm=[1.25e-5, 8e-6]",       // +25 %, -20 %
    "plant.f=[9.312e-4, 1.3968e-3]",  // -20 %, +20 %
    "plant.K=[42.5, 36.0]",           // -15 %, +20 %
    "plant.m1=[1.03428, 0.34]",       // +20 %, -15 %
    "experiment.prbs_amplitude=0.5"};
const std::vector<std::string> kNoisy{"sensors.current_noise_std=0.02", "sensors.speed_noise_std=0.5",
                                      "sensors.motor_counts=16384", "sensors.link_counts=131072"};

Scenario arm(std::vector<std::string> sets = {}) {
  std::vector<std::string> all = kOffNominal;
  all.insert(all.end(), sets.begin(), sets.end());
  return load_scenario(kArm, all);
}

std::vector<PlantParams<double>> first(const PerJoint<PlantParams<double>>& p, int n) { return {p.begin(), p.begin() + n}; }

// The log simulate --experiment writes, read back by the strict reader.
ExperimentLog log_of(const Scenario& sc, bool with_q = true) {
  const SimResult r = simulate(sc, {1, true});
  EXPECT_EQ(r.status, RunStatus::Ok) << r.message;
  std::istringstream in(report::experiment_csv(r, with_q));
  return read_log(in, "experiment.csv");
}

std::string message_of(const std::string& csv) {
  std::istringstream in(csv);
  try {
    read_log(in, "arm.csv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ArmLog, ReadsSuffixedColumnsJointByJoint) {
  const Scenario sc = arm();
  const SimResult r = simulate(sc, {1, true});
  ASSERT_EQ(r.status, RunStatus::Ok);
  const std::string csv = report::experiment_csv(r, true);
  EXPECT_EQ(csv.rfind("t,V_1,V_2,I_1,I_2,theta_1,theta_2,Omega_1,Omega_2,q_1,q_2\n", 0), 0u);
  std::istringstream in(csv);
  const ExperimentLog log = read_log(in, "experiment.csv");
  ASSERT_EQ(log.joints, 2);
  ASSERT_EQ(log.size() * 2, r.log.size());
  EXPECT_TRUE(log.has_q());
  EXPECT_NEAR(log.Ts, sc.simulation.Ts, 1e-15);
  for (std::size_t k : {0ul, 1234ul, log.size() - 1})
    for (std::size_t j : {0ul, 1ul}) {
      EXPECT_EQ(log.V[2 * k + j], r.log[2 * k + j].V);
      EXPECT_EQ(log.I[2 * k + j], r.log[2 * k + j].I_m);
      EXPECT_EQ(log.theta[2 * k + j], r.log[2 * k + j].theta_m);
      EXPECT_EQ(log.q[2 * k + j], r.log[2 * k + j].q_m);
    }
  const ExperimentLog second = log.joint(1);
  EXPECT_EQ(second.joints, 1);
  EXPECT_EQ(second.I[1234], log.I[2 * 1234 + 1]);
  // The dither is independent per joint: its bits (the current reference minus the controller's
  // share is hard to isolate, so the voltages) are not the same sequence on the two joints.
  double corr = 0, n1 = 0, n2 = 0;
  for (std::size_t k = 1; k < log.size(); ++k) {
    const double a = log.V[2 * k] - log.V[2 * k - 2], b = log.V[2 * k + 1] - log.V[2 * k - 1];
    corr += a * b, n1 += a * a, n2 += b * b;
  }
  EXPECT_LT(std::abs(corr / std::sqrt(n1 * n2)), 0.5);
}

TEST(ArmLog, RefusesBrokenArmHeadersNamingTheRule) {
  std::string rows;
  for (int k = 0; k < 300; ++k) rows += fmt::format("{:.4f},1,1,0,0,0,0,0,0\n", k * 1e-4);
  EXPECT_NE(message_of("t,V_1,V_2,I_1,I_2,theta_1,theta_2,Omega_1,Omega_3\n" + rows)
                .find("arm.csv:1: missing column 'Omega_2'"), std::string::npos);
  EXPECT_NE(message_of("t,V_1,V_7,I_1,I_2,theta_1,theta_2,Omega_1,Omega_2\n" + rows)
                .find("arm.csv:1: column 'V_7': joint 7, but an arm has at most 6 joints"), std::string::npos);
  EXPECT_NE(message_of("t,V,V_2,I_1,I_2,theta_1,theta_2,Omega_1,Omega_2\n" + rows).find("arm.csv:1: both unsuffixed"),
            std::string::npos);
  std::string with_q;
  for (int k = 0; k < 300; ++k) with_q += fmt::format("{:.4f},1,1,0,0,0,0,0,0,0\n", k * 1e-4);
  EXPECT_NE(message_of("t,V_1,V_2,I_1,I_2,theta_1,theta_2,Omega_1,Omega_2,q_1\n" + with_q)
                .find("'q_1' is present but 'q_2' is missing"), std::string::npos);
  std::string bad = "t,V_1,V_2,I_1,I_2,theta_1,theta_2,Omega_1,Omega_2\n" + rows;
  bad.replace(bad.find("0.0100,1,1"), 10, "0.0100,1,x");
  EXPECT_NE(message_of(bad).find("arm.csv:102: column 'V_2': 'x' is not a number"), std::string::npos) << message_of(bad);
}

TEST(ArmIdentifyOptions, SuffixedNamesSelectAJointAndAJointTheArmLacksIsRefused) {
  const std::vector<FreeSet> none(2, FreeSet{});
  const std::vector<FreeSet> f = parse_joint_free_list("R_1,K_2,m1", "--free", none, true);
  EXPECT_TRUE(f[0][param_index("R")]);
  EXPECT_FALSE(f[1][param_index("R")]);
  EXPECT_TRUE(f[1][param_index("K")]);
  EXPECT_TRUE(f[0][param_index("m1")] && f[1][param_index("m1")]);  // a bare name: every joint
  for (const char* bad : {"R_3", "R_0", "R_x"}) {
    try {
      parse_joint_free_list(bad, "--free", none, true);
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("but the arm has 2 joints (suffixes _1 .. _2"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(parse_joint_free_list("R_1", "--free", {FreeSet{}}, true), InputError);  // a single joint
  EXPECT_EQ(parameter_name(kP + param_index("m1"), 2), "m1_2");
  EXPECT_EQ(parameter_name(param_index("m1"), 1), "m1");

  const Scenario sc = arm();
  IdentifyOptions o;
  o.joint_free = parse_joint_free_list("N_2", "--free", none, true);
  EXPECT_THROW(o.validate(first(sc.nominal, 2)), InputError);  // shared: never identified
  o.joint_free = parse_joint_free_list("a_2", "--free", none, true);
  try {
    o.validate(first(sc.nominal, 2));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--free a_2: the last link's length"), std::string::npos) << e.what();
  }
  o.joint_free = parse_joint_free_list("a_1", "--free", none, true);
  EXPECT_NO_THROW(o.validate(first(sc.nominal, 2)));
  // A single joint's identify does not take an arm's log.
  EXPECT_THROW(identify(log_of(sc), sc.nominal[0], IdentifyOptions{}), InputError);
}

void expect_recovered(const IdentifyResult& r, const Scenario& sc, double rel, bool covered) {
  ASSERT_EQ(r.joints, 2);
  EXPECT_EQ(r.free_index.size(), 14u);  // R, L, KE, Jm, f, K, m1 of each joint
  for (int index : r.free_index) {
    const std::size_t j = static_cast<std::size_t>(index) / kP, i = static_cast<std::size_t>(index) % kP;
    const ParameterEstimate& e = r.parameters[static_cast<std::size_t>(index)];
    const double t = sc.plant[j].*kParamInfo[i].member;
    const std::string name = parameter_name(static_cast<std::size_t>(index), 2);
    EXPECT_NEAR(e.value, t, rel * t) << name;
    EXPECT_NEAR(r.identified_joints[j].*kParamInfo[i].member, e.value, 0.0) << name;
    ASSERT_TRUE(e.determined && e.std_error > 0) << name;
    if (covered) {
      EXPECT_LT(std::abs(e.value - t), 3.0 * e.std_error) << name << ": " << e.value << " +- " << e.std_error;
    }
  }
  for (std::size_t j = 0; j < 2; ++j)  // Kt follows KE on each joint
    EXPECT_EQ(r.identified_joints[j].Kt, r.identified_joints[j].KE);
}

TEST(ArmIdentify, CleanExperimentGivesEachJointsParametersWithinOnePercent) {
  const Scenario sc = arm();
  for (std::size_t j = 0; j < 2; ++j)  // the search starts 10-30 % off
    for (const char* name : {"R", "L", "KE", "Jm", "f", "K", "m1"}) {
      const double ratio = sc.plant[j].*kParamInfo[param_index(name)].member / (sc.nominal[j].*kParamInfo[param_index(name)].member);
      EXPECT_GE(std::abs(ratio - 1), 0.099) << name << " joint " << j + 1;
      EXPECT_LE(std::abs(ratio - 1), 0.301) << name << " joint " << j + 1;
    }
  const IdentifyResult r = identify(log_of(sc), first(sc.nominal, 2), IdentifyOptions{});
  EXPECT_TRUE(r.solver.converged) << r.solver.message;
  EXPECT_FALSE(r.equation_error_start);
  expect_recovered(r, sc, 0.01, false);
  ASSERT_EQ(r.fit.size(), 8u);
  EXPECT_EQ(r.fit[4].name, "I_2");
  for (const ChannelFit& c : r.fit) EXPECT_LT(c.nrmse, 1e-4) << c.name;
}

TEST(ArmIdentify, NoisyQuantisedExperimentGivesStandardErrorsThatCoverTheTruth) {
  const Scenario sc = arm(kNoisy);
  const IdentifyResult r = identify(log_of(sc), first(sc.nominal, 2), IdentifyOptions{});
  EXPECT_TRUE(r.solver.converged) << r.solver.message;
  expect_recovered(r, sc, 0.03, true);
}

TEST(ArmIdentify, DataTheFitModelDidNotGenerateGiveTheParametersWithinAFewPercent) {
  // Simulated with 4 RK4 substeps per sample (the fit integrates one step a sample): not an
  // inverse crime. The integration error is what the fit must absorb.
  const Scenario sc = arm({"simulation.n_sub=4"});
  const IdentifyResult r = identify(log_of(sc), first(sc.nominal, 2), IdentifyOptions{});
  EXPECT_TRUE(r.solver.converged) << r.solver.message;
  expect_recovered(r, sc, 0.03, false);
}

TEST(ArmIdentify, LinkMassAndCentreOfMassDistanceAreReportedAsTheirProductOnly) {
  // Link 1's m and lc enter the arm only as m_1 lc_1 (its gravity; J_1 is about the joint):
  // the data determine log m1_1 + log l1_1 and nothing of the difference.
  const Scenario sc = arm();
  IdentifyOptions o;
  o.joint_free.assign(2, IdentifyOptions::default_free());
  o.joint_free = parse_joint_free_list("l1_1", "--free", o.joint_free, true);
  const IdentifyResult r = identify(log_of(sc), first(sc.nominal, 2), o);
  bool named = false;
  for (const std::string& w : r.warnings)
    named = named || (w.find("not identifiable") != std::string::npos && w.find("log m1_1") != std::string::npos &&
                      w.find("log l1_1") != std::string::npos && w.find("log m1_2") == std::string::npos);
  EXPECT_TRUE(named) << ::testing::PrintToString(r.warnings);
  for (const char* name : {"m1", "l1"}) {
    const ParameterEstimate& e = r.parameters[param_index(name)];
    EXPECT_FALSE(e.determined) << name;
    EXPECT_TRUE(std::isnan(e.std_error)) << name;
  }
  // Their product is right, and the rest of the arm is still determined and recovered.
  const double product = r.identified_joints[0].m1 * r.identified_joints[0].l1;
  EXPECT_NEAR(product, sc.plant[0].m1 * sc.plant[0].l1, 0.01 * sc.plant[0].m1 * sc.plant[0].l1);
  for (const char* name : {"R", "L", "KE", "Jm", "f", "K"})
    for (std::size_t j = 0; j < 2; ++j) {
      const ParameterEstimate& e = r.parameters[j * kP + param_index(name)];
      const double t = sc.plant[j].*kParamInfo[param_index(name)].member;
      EXPECT_TRUE(e.determined) << name << "_" << j + 1;
      EXPECT_NEAR(e.value, t, 0.01 * t) << name << "_" << j + 1;
    }
  EXPECT_TRUE(r.parameters[kP + param_index("m1")].determined);  // m_2: from m_2 lc_2 and m_2 a_1
}

// The command line: simulate --experiment on arm2, identify, suffixed keys; refusals.
struct CommandResult {
  int code;
  std::string output;
};
CommandResult fjtune(const std::string& args, const std::filesystem::path& cwd) {
  const std::string cmd = "cd '" + cwd.string() + "' && '" FJTUNE_EXE "' " + args + " 2>&1";
  CommandResult r{-1, ""};
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  while (std::fgets(buffer.data(), buffer.size(), pipe)) r.output += buffer.data();
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(CliArm, ExperimentOnTheArmThenIdentifyWritesSuffixedParameters) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("fjtune_cli_arm_identify_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string sets;
  for (const std::string& s : kOffNominal) sets += " --set '" + s + "'";
  CommandResult r = fjtune("simulate --experiment --config '" + kArm + "'" + sets + " --out exp", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  r = fjtune("identify --config '" + kArm + "' --log exp/experiment.csv --truth exp/config.toml --out id", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "id/identified.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["solver"]["converged"].get<bool>());
  EXPECT_EQ(j["log"]["joints"], 2);
  for (const char* p : {"R_1", "L_1", "KE_1", "Jm_1", "f_1", "K_1", "m1_1", "R_2", "L_2", "KE_2", "Jm_2", "f_2", "K_2", "m1_2"}) {
    const auto& e = j["parameters"][p];
    ASSERT_TRUE(e.is_object()) << p;
    EXPECT_TRUE(e["free"].get<bool>()) << p;
    EXPECT_NEAR(e["value"].get<double>(), e["true"].get<double>(), 0.01 * e["true"].get<double>()) << p;
    EXPECT_GT(e["std_error"].get<double>(), 0.0) << p;
  }
  EXPECT_EQ(j["parameters"]["Kt_2"]["tied_to"], "KE_2");
  EXPECT_TRUE(j["parameters"].contains("a_1"));
  EXPECT_FALSE(j["parameters"].contains("a_2"));  // the last link's length: no effect
  EXPECT_FALSE(j["parameters"].contains("R"));
  EXPECT_EQ(j["correlation"]["names"].size(), 14u);
  EXPECT_EQ(j["correlation"]["names"][7], "R_2");

  // nominal.toml is an arm's config: simulate reads it.
  r = fjtune("simulate --config id/nominal.toml --out sim", dir);
  EXPECT_EQ(r.code, 0) << r.output;

  // A joint the arm does not have, and an arm's log under a single joint's config: exit 2.
  r = fjtune("identify --config '" + kArm + "' --log exp/experiment.csv --free R_3 --out id2", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("'R_3' names joint 3, but the arm has 2 joints"), std::string::npos) << r.output;
  r = fjtune("identify --log exp/experiment.csv --out id3", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("the log holds 2 joints (columns V_1 .. V_2), but the config has plant.joints = 1"),
            std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "id2"));
  EXPECT_FALSE(fs::exists(dir / "id3"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace fjtune::identification
