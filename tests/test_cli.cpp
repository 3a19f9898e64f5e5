// The fjtune executable run the way a user runs it: files, exit codes, refusals.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct CommandResult {
  int code;
  std::string output;  // stdout and stderr together
};

CommandResult fjtune(const std::string& args, const fs::path& cwd, const std::string& env = "") {
  const std::string cmd = "cd '" + cwd.string() + "' && " + env + "'" FJTUNE_EXE "' " + args + " 2>&1";
  CommandResult r{-1, ""};
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  while (std::fgets(buffer.data(), buffer.size(), pipe)) r.output += buffer.data();
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    // The process id too: several builds of fjtune may run their tests at once on one machine.
    dir = fs::temp_directory_path() / ("fjtune_cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
                                       "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path dir;
};

// "R = <shortest round-trip repr>", as the config writer prints a real.
std::string fmt_double(const std::string& prefix, double v) {
  std::array<char, 64> b{};
  std::snprintf(b.data(), b.size(), "%.17g", v);
  // Shortest form that reads back to v.
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(b.data(), b.size(), "%.*g", p, v);
    if (std::strtod(b.data(), nullptr) == v) break;
  }
  return prefix + b.data();
}

// Shell after a command: run it in the background, SIGINT after `after_s`, report its exit status
// and the milliseconds from the signal to its exit.
std::string fmt_interrupt(double after_s, const std::string& signal = "INT") {
  return " & pid=$!; sleep " + std::to_string(after_s) +
         "; s=$(date +%s%N); kill -" + signal + " $pid; wait $pid; code=$?; e=$(date +%s%N); "
         "echo \"exit=$code ms=$(( (e - s) / 1000000 ))\"";
}

}  // namespace

TEST_F(Cli, SimulateWritesTheRunAndItsReplayableConfig) {
  const CommandResult r = fjtune("simulate --controller smc", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path out = dir / "results/simulate/smc";
  for (const char* f : {"metrics.json", "trajectory.csv", "config.toml", "position.svg", "speed.svg",
                        "position_error.svg", "speed_error.svg", "torque.svg", "plots.gp"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const auto m = nlohmann::json::parse(read(out / "metrics.json"));
  EXPECT_EQ(m["controller"], "smc");
  EXPECT_EQ(m["status"], "ok");
  EXPECT_NEAR(m["metrics"]["itae_theta"].get<double>(), 3.165e-5, 3.165e-8);
  const std::string csv = read(out / "trajectory.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,q_ref,q,w,theta_ref,theta,Omega_ref,Omega,I_ref,I,V,T_ref,S");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 20002);
  EXPECT_NE(r.output.find("itae_theta"), std::string::npos);
  EXPECT_EQ(std::count_if(fs::directory_iterator(out), fs::directory_iterator(),
                          [](const auto& e) { return e.path().filename().string().find(".partial") == 0 ||
                                                     e.path().string().find(".tmp-") != std::string::npos; }), 0);

  // The folder replays itself.
  // The spec bounds of [spec] are drawn on the position error and the torque.
  const std::string gp = read(out / "plots.gp");
  EXPECT_NE(gp.find("0.08 with lines dt 3 lw 1.5 lc rgb '#000000' title 'spec: |q_{ref} - q| ≤ 0.08 rad'"), std::string::npos);
  EXPECT_NE(gp.find("title 'spec: |I| ≤ 8 A'"), std::string::npos);
  const CommandResult again = fjtune("simulate --config results/simulate/smc/config.toml --out replay", dir);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "replay/metrics.json"))["metrics"], m["metrics"]);
}

TEST_F(Cli, LogEveryThinsTheTrajectory) {
  const CommandResult r = fjtune("simulate --log-every 100 --out run", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string csv = read(dir / "run/trajectory.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,q_ref,q,w,theta_ref,theta,Omega_ref,Omega,I_ref,I,V,T_ref");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 202);
}

TEST_F(Cli, AStiffCoulombBandForRk4IsWarnedAboutWithTheSubstepsItNeeds) {
  // (Tc + Tst) / (omega_c Jm) = 0.015 / (0.05 1e-5) = 30000 1/s: times h = 1e-4 s, 3.0; 0.5 needs n_sub = 6.
  const std::string friction = "--set plant.Tc=0.01 --set plant.Tst=0.005 --set plant.omega_s=20";
  const CommandResult r = fjtune("simulate " + friction + " --out stiff", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: plant: the Coulomb term's smoothing band is stiff for RK4"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("raise simulation.n_sub to 6"), std::string::npos) << r.output;
  const CommandResult fine = fjtune("simulate " + friction + " --set simulation.n_sub=6 --out fine", dir);
  ASSERT_EQ(fine.code, 0) << fine.output;
  EXPECT_EQ(fine.output.find("warning"), std::string::npos) << fine.output;
  EXPECT_EQ(fjtune("simulate --out plain", dir).output.find("warning"), std::string::npos);
}

TEST_F(Cli, AnEarlierResultIsNeverOverwrittenByAccident) {
  ASSERT_EQ(fjtune("simulate --out run", dir).code, 0);
  const std::string before = read(dir / "run/metrics.json");
  const CommandResult refused = fjtune("simulate --out run --set plant.Jm=2e-5", dir);
  EXPECT_EQ(refused.code, 2);
  EXPECT_NE(refused.output.find("run: the output folder exists and is not empty"), std::string::npos) << refused.output;
  const CommandResult bad = fjtune("simulate --out run --force --set plant.Jm=-1", dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("--set plant.Jm=-1: plant.Jm must be > 0, got -1"), std::string::npos) << bad.output;
  EXPECT_EQ(read(dir / "run/metrics.json"), before);
  const CommandResult forced = fjtune("simulate --out run --force --set plant.Jm=2e-5", dir);
  EXPECT_EQ(forced.code, 0) << forced.output;
  EXPECT_NE(read(dir / "run/metrics.json"), before);
}

TEST_F(Cli, BadUsageExitsWithTwoAndCreatesNothing) {
  EXPECT_EQ(fjtune("simulate --set plant.Jx=1 --out x", dir).code, 2);
  EXPECT_EQ(fjtune("simulate --controller lqr --out x", dir).code, 2);
  EXPECT_EQ(fjtune("simulate --config missing.toml --out x", dir).code, 2);
  EXPECT_EQ(fjtune("frobnicate", dir).code, 2);
  EXPECT_FALSE(fs::exists(dir / "x"));
  EXPECT_EQ(fjtune("simulate --help", dir).code, 0);
}

TEST_F(Cli, ADivergedRunExitsWithOneAndSaysSo) {
  // A speed gain far beyond the sampled loop's stability limit, with the limits opened.
  const CommandResult r = fjtune("simulate --out run --set controller.pi.kp_omega=1 --set drive.Vdc=1e9 --set drive.Imax=1e9", dir);
  EXPECT_EQ(r.code, 1) << r.output;
  const auto m = nlohmann::json::parse(read(dir / "run/metrics.json"));
  EXPECT_EQ(m["status"], "diverged");
  EXPECT_LT(m["t_stop"].get<double>(), 2.0);
  for (const auto& [name, value] : m["metrics"].items()) EXPECT_TRUE(value.is_number()) << name;
}

TEST_F(Cli, ConfigPrintsPaperToml) {
  const CommandResult r = fjtune("config", dir);
  ASSERT_EQ(r.code, 0);
  EXPECT_EQ(r.output, read(fs::path(FJTUNE_SOURCE_DIR) / "configs/paper.toml"));
  const CommandResult keys = fjtune("config --keys", dir);
  EXPECT_NE(keys.output.find("| `plant.Jm` | real | kg m^2 | `1e-05` |"), std::string::npos) << keys.output;
}

// docs/config.md is what the build prints: regenerate it with
//   build/src/cli/fjtune config --keys --format markdown > docs/config.md
TEST_F(Cli, ConfigReferenceInDocsIsCurrent) {
  const CommandResult r = fjtune("config --keys --format markdown", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, read(fs::path(FJTUNE_SOURCE_DIR) / "docs/config.md"))
      << "docs/config.md is out of date: fjtune config --keys --format markdown > docs/config.md";
  // (Html.ConfigReferenceTablesRenderWithFiveCells checks that every row renders.)
  const CommandResult bad = fjtune("config --format markdown", dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("--format markdown applies to --keys only"), std::string::npos) << bad.output;
}

TEST_F(Cli, StudyWritesEveryPartAndTiesThemTogether) {
  // Fewer draws and shorter worst-case searches than the default study: the same code paths.
  const std::string small = " --set robustness.samples=40 --set robustness.worst_evaluations=30";
  const CommandResult r = fjtune("study --out s" + small, dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"report.md", "report.html", "metrics.md", "study.json", "config.toml", "position.svg", "torque.svg",
                        "pi/metrics.json", "smc/metrics.json", "identification/identified.json", "identification/fit.svg",
                        "identification/nominal.toml", "robustness/datasheet/report.html",
                        "robustness/datasheet/summary.json", "robustness/identified/report.html", "arm/config.toml",
                        "arm/tuning/pi/gains.json", "arm/tuning/smc/response.svg", "arm/tuned/pi/metrics.json",
                        "arm/robustness/report.html", "arm/robustness/samples.csv", "three_phase/itae.svg",
                        "three_phase/torque.svg", "three_phase/itae.csv", "contest.svg", "contest.csv"})
    EXPECT_TRUE(fs::exists(dir / "s" / f)) << f;
  const auto j = nlohmann::json::parse(read(dir / "s/study.json"));
  // The report opens with its findings (issue 25), each read from study.json: the best PI named
  // there is the one the summary gives, and the contents line links to every part.
  const std::string report = read(dir / "s/report.md");
  ASSERT_NE(report.find("## Summary"), std::string::npos);
  EXPECT_LT(report.find("## Summary"), report.find("## 1. "));
  EXPECT_NE(report.find("The best PI, " + j["contest"]["best"]["pi"].get<std::string>() + ","), std::string::npos);
  EXPECT_NE(report.find("![The contest"), std::string::npos);
  // Part 5 on the link (issue 22 item 4): every law, the link-side ones too, and a compensated
  // design of each motor-side law; every design called best, on the motor or on the link, is one a
  // robot can run: stable at the hold with Ms <= 2, its hold stable on at least 99 % of the draws
  // it was scored on (the STA, with no linear model, has nothing to check: null).
  EXPECT_TRUE(fs::exists(dir / "s/contest_link.svg"));
  const auto& link = j["contest"]["link"];
  for (const char* law : {"pi", "smc", "ismc", "pdg", "sfb", "composite"}) EXPECT_TRUE(link["best"].contains(law)) << law;
  for (const char* law : {"pdg", "sfb", "composite"}) EXPECT_FALSE(j["contest"]["best"].contains(law)) << law;
  std::size_t comp = 0;
  for (const auto& e : link["entries"]) comp += e["design"] == "comp";
  EXPECT_EQ(comp, 4u);
  for (const auto* entries : {&j["contest"]["entries"], &link["entries"]})
    for (const auto& e : *entries) {
      bool best = false;
      for (const auto& [law, label] : ((entries == &link["entries"]) ? link["best"] : j["contest"]["best"]).items()) best = best || label == e["label"];
      if (!best) continue;
      EXPECT_TRUE(e["eligible"].get<bool>()) << e["label"];
      if (e["loop"]["available"].get<bool>()) {
        EXPECT_TRUE(e["loop"]["stable"].get<bool>()) << e["label"];
        EXPECT_LE(e["loop"]["Ms"].get<double>(), 2.02) << e["label"];
        ASSERT_TRUE(e["hold_stable"].is_number()) << e["label"];
        EXPECT_GE(e["hold_stable"].get<double>(), 0.99) << e["label"];
      } else {
        EXPECT_TRUE(e["hold_stable"].is_null()) << e["label"];
      }
    }
  // The link-side laws reach the target: sfb's best ends the move on the link far below the best
  // uncompensated PI (median |final_e_q| over the held-out draws; the PI keeps the deflection).
  const auto link_entry = [&](const std::string& label) {
    for (const auto& e : link["entries"])
      if (e["label"] == label) return e;
    return nlohmann::json();
  };
  EXPECT_LT(link_entry(link["best"]["sfb"].get<std::string>())["median_abs_final_e_q"].get<double>(),
            0.01 * link_entry(j["contest"]["best"]["pi"].get<std::string>())["median_abs_final_e_q"].get<double>());
  EXPECT_NE(read(dir / "s/report.html").find("id=\"7-the-designs-on-a-three-phase-drive\""), std::string::npos);
  EXPECT_NE(report.find("(#7-the-designs-on-a-three-phase-drive)"), std::string::npos);
  // Part 7: the four designs on the DC-equivalent and on the three-phase drive in both modes; the
  // DC-equivalent runs are part 1's and part 2's runs, number for number.
  ASSERT_EQ(j["three_phase"].size(), 4u);
  EXPECT_EQ(j["three_phase"]["SMC, paper"]["dc_equivalent"]["metrics"], j["defaults"]["smc"]["metrics"]);
  EXPECT_EQ(j["three_phase"]["PI, tuned"]["dc_equivalent"]["metrics"], j["tuned"]["pi"]["metrics"]);
  EXPECT_EQ(j["three_phase"]["SMC, paper"]["averaged"]["drive"]["commutations"].get<long>(), 444);
  EXPECT_GT(j["three_phase"]["SMC, tuned"]["hysteresis"]["drive"]["switch_count"].get<long>(), 100000);
  // Part 6: the arm, both controllers tuned on it (every joint's gains), and its robustness per joint.
  EXPECT_EQ(j["arm"]["tuned"]["pi"]["joints"].size(), 2u);
  const auto arm_gains = nlohmann::json::parse(read(dir / "s/arm/tuning/smc/gains.json"));
  EXPECT_EQ(arm_gains["gains"]["Ks"].size(), 2u);
  EXPECT_LT(arm_gains["cost"].get<double>(), arm_gains["initial"]["assessment"]["cost"].get<double>());
  EXPECT_NE(read(dir / "s/arm/robustness/samples.csv").find("d_K_2"), std::string::npos);
  // Part 6 on the link (issue 22 item 4's arm): SFB and PDG tuned on the arm with the link cost
  // (docs/model.md 12.9's arm forms) end the move near both targets, where the motor-tuned PI keeps
  // the gravity deflection, and ring less; every design's draws are scored on the link.
  for (const char* f : {"arm/tuning/sfb/gains.json", "arm/tuning/pdg/response.svg", "arm/tuning/composite/gains.json", "arm/tuned/sfb/metrics.json",
                        "arm/robustness_link/report.html", "arm/robustness_link/samples.csv"})
    EXPECT_TRUE(fs::exists(dir / "s" / f)) << f;
  const auto& arm_link = j["arm"]["link"];
  const auto worst_final = [&](const char* design) {
    double e = 0.0;
    for (const auto& joint : arm_link["nominal"][design]["metrics"]["joints"]) e = std::max(e, std::abs(joint["final_e_q"].get<double>()));
    return e;
  };
  const auto vibration = [&](const char* design) {
    return arm_link["nominal"][design]["metrics"]["metrics"]["residual_vibration"].get<double>();
  };
  EXPECT_GT(worst_final("PI tuned"), 0.1);
  EXPECT_LT(worst_final("SFB tuned"), 1e-3);
  EXPECT_LT(worst_final("PDG tuned"), 0.1 * worst_final("PI tuned"));
  EXPECT_LT(vibration("SFB tuned"), 0.2 * vibration("PI tuned"));
  for (const char* design : {"PI tuned", "SMC tuned", "SFB tuned", "PDG tuned"})
    EXPECT_TRUE(arm_link["monte_carlo"][design]["p_spec"]["estimate"].is_number()) << design;
  EXPECT_LT(arm_link["monte_carlo"]["SFB tuned"]["median_abs_final_e_q"].get<double>(),
            0.1 * arm_link["monte_carlo"]["PI tuned"]["median_abs_final_e_q"].get<double>());
  // Each tuning figure is titled with the law it tuned (the study's configs name the PI).
  EXPECT_NE(read(dir / "s/arm/tuning/sfb/tune.gp").find("'SFB before and after tuning"), std::string::npos);
  EXPECT_NE(read(dir / "s/tuning/smc/tune.gp").find("'SMC before and after tuning"), std::string::npos);
  EXPECT_TRUE(j["claim"]["holds_at_defaults"].get<bool>());
  EXPECT_TRUE(j["identification"]["converged"].get<bool>());
  EXPECT_GT(j["conclusion"].size(), 20u);
  // Part 5, the contest: on the motor, the four motor-side controllers under five designs, scored
  // on draws no design was tuned on; the bound design exists for the SMC and the ISMC and holds the
  // Ks it reports.
  const auto& contest = j["contest"];
  EXPECT_EQ(contest["entries"].size(), 20u);
  EXPECT_NE(contest["evaluation_seed"], contest["tuning_seed"]);
  EXPECT_EQ(contest["draws"].get<long>(), 40);
  for (const auto& e : contest["entries"]) {
    const std::string label = e["label"];
    if (label == "SMC bound" || label == "ISMC bound") {
      ASSERT_TRUE(e["available"].get<bool>()) << label;
      EXPECT_NE(e["note"].get<std::string>().find("Ks = 1.2 ×"), std::string::npos) << e["note"];
    }
    if (label == "STA Ms<=2" || label == "PI bound") {
      EXPECT_FALSE(e["available"].get<bool>()) << label;
    }
  }
  EXPECT_GE(contest["duels"].size(), 3u);
  for (const auto& row : j["conclusion"]) EXPECT_TRUE(row["better"] == "pi" || row["better"] == "smc" || row["better"] == "tie");
  // The top report links the sub-reports, and every figure it shows exists.
  const std::string html = read(dir / "s/report.html");
  EXPECT_NE(html.find("href=\"robustness/datasheet/report.html\""), std::string::npos);
  EXPECT_EQ(html.find("missing)"), std::string::npos);
  // Self-contained: every figure inlined, none linked.
  EXPECT_GE(static_cast<int>(std::count(html.begin(), html.end(), '\n')), 100);
  std::size_t svgs = 0;
  for (std::size_t at = 0; (at = html.find("<figure><svg", at)) != std::string::npos; ++at) ++svgs;
  EXPECT_GE(svgs, 12u);
  EXPECT_EQ(html.find("<img"), std::string::npos);
  const std::string md = read(dir / "s/report.md");
  for (std::size_t at = 0; (at = md.find("](", at)) != std::string::npos; ++at) {
    const std::string target = md.substr(at + 2, md.find(')', at) - at - 2);
    if (target.rfind('#', 0) == 0)  // a section of the page: a heading's id in report.html
      EXPECT_NE(html.find("id=\"" + target.substr(1) + "\""), std::string::npos) << target;
    else
      EXPECT_TRUE(fs::exists(dir / "s" / target)) << target;
  }
  EXPECT_TRUE(fs::exists(dir / "s/tuning/pi/gains.json"));
  EXPECT_TRUE(fs::exists(dir / "s/tuned/position.svg"));
  // A study folder is regenerated in place without --force; another folder is not. The run into
  // s is stopped after 3 s: accepted and computing (exit 130, not refused with 2), and the complete
  // study it would have replaced is left as it was (issue 26 item 3). A second whole study would
  // take this test's time again for the same check.
  const std::string before = read(dir / "s/study.json"), report_before = read(dir / "s/report.md");
  const CommandResult again = fjtune("study --out s" + small + fmt_interrupt(3.0), dir);
  EXPECT_NE(again.output.find("exit=130"), std::string::npos) << again.output;
  EXPECT_TRUE(read(dir / "s/study.json") == before);
  EXPECT_TRUE(read(dir / "s/report.md") == report_before);
  fs::create_directories(dir / "other");
  std::ofstream(dir / "other/keep.txt") << "mine";
  EXPECT_EQ(fjtune("study --out other", dir).code, 2);
  EXPECT_EQ(read(dir / "other/keep.txt"), "mine");
}

// tune --cost link (docs/model.md 12.7): a link-side law tuned on the link, itae_q + 1e-6 tv_voltage;
// the weights are written to config.toml, --set still overrides one, and a wrong name is refused.
TEST_F(Cli, TuneCostLinkScoresTheLinkAndSetStillOverrides) {
  const std::string budget = " --set tuning.starts=2 --set tuning.global_evaluations=60 --set tuning.local_evaluations=30";
  const CommandResult r = fjtune("tune --controller composite --cost link --out t" + budget, dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto g = nlohmann::json::parse(read(dir / "t/gains.json"));
  EXPECT_EQ(g["controller"], "composite");
  EXPECT_FALSE(g["terms"].contains("itae_theta")) << g["terms"];
  EXPECT_NEAR(g["cost"].get<double>(), g["metrics"]["itae_q"].get<double>() + 1e-6 * g["metrics"]["tv_voltage"].get<double>(),
              1e-15);
  EXPECT_LT(g["cost"].get<double>(), g["initial"]["assessment"]["cost"].get<double>());
  const std::string config = read(dir / "t/config.toml");
  EXPECT_NE(config.find("itae_q = 1.0"), std::string::npos) << config;
  EXPECT_NE(config.find("itae_theta = 0.0"), std::string::npos) << config;

  const CommandResult o = fjtune("tune --controller composite --cost link --set tuning.cost.tv_voltage=2e-6 --out o" + budget, dir);
  ASSERT_EQ(o.code, 0) << o.output;
  const auto go = nlohmann::json::parse(read(dir / "o/gains.json"));
  EXPECT_NEAR(go["terms"]["tv_voltage"].get<double>(), 2e-6 * go["metrics"]["tv_voltage"].get<double>(), 1e-18);

  const CommandResult bad = fjtune("tune --cost links --out b", dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("--cost"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "b"));
}

TEST_F(Cli, TuneWritesGainsThatSimulateReplays) {
  const CommandResult r = fjtune("tune --controller smc --out t --set tuning.starts=2 --set tuning.global_evaluations=80 "
                                 "--set tuning.local_evaluations=40", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"gains.json", "history.csv", "convergence.csv", "config.toml", "run.json",
                        "convergence.svg", "response.svg", "tune.gp"})
    EXPECT_TRUE(fs::exists(dir / "t" / f)) << f;
  const auto g = nlohmann::json::parse(read(dir / "t/gains.json"));
  EXPECT_EQ(g["controller"], "smc");
  EXPECT_EQ(g["status"], "ok");
  EXPECT_EQ(g["algorithm"], "GN_CRS2_LM + LN_BOBYQA");
  EXPECT_LT(g["cost"].get<double>(), g["initial"]["assessment"]["cost"].get<double>());
  EXPECT_NEAR(g["cost"].get<double>(), g["terms"]["itae_theta"].get<double>() + g["terms"]["tv_voltage"].get<double>(), 1e-15);
  const std::string history = read(dir / "t/history.csv");
  EXPECT_EQ(std::count(history.begin(), history.end(), '\n'), g["evaluations"].get<long>() + 1);
  EXPECT_EQ(history.substr(0, history.find('\n')), "index,start,stage,K1,Ks,phi,cost,merit,feasible,run_status");

  const CommandResult s = fjtune("simulate --gains t/gains.json --out s", dir);
  ASSERT_EQ(s.code, 0) << s.output;
  const auto m = nlohmann::json::parse(read(dir / "s/metrics.json"));
  EXPECT_EQ(m["controller"], "smc");
  EXPECT_EQ(m["metrics"], g["metrics"]);  // the same run, bit for bit
  EXPECT_EQ(s.output.find("warning:"), std::string::npos) << s.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "s/run.json"))["warnings"].size(), 0u);

  // tune's config.toml replays the tuned run, not the config's gains.
  const CommandResult c = fjtune("simulate --config t/config.toml --out c", dir);
  ASSERT_EQ(c.code, 0) << c.output;
  const auto mc = nlohmann::json::parse(read(dir / "c/metrics.json"));
  EXPECT_EQ(mc["controller"], "smc");
  EXPECT_EQ(mc["metrics"], g["metrics"]);
  EXPECT_NE(mc["metrics"]["itae_theta"], g["initial"]["assessment"]["metrics"]["itae_theta"]);

  // gains.json records the nominal model it was tuned on; simulate --gains says when it differs.
  EXPECT_EQ(g["nominal"]["Jm"].get<double>(), 1e-5);
  EXPECT_EQ(g["nominal"].size(), 19u);  // every parameter of the one table (params.hpp: 15, and section 9's 4 friction ones)
  const CommandResult w = fjtune("simulate --gains t/gains.json --set nominal.Jm=2e-5 --set plant.Jm=2e-5 --out w", dir);
  ASSERT_EQ(w.code, 0) << w.output;
  EXPECT_NE(w.output.find("warning: t/gains.json was tuned on another nominal model: Jm 2e-05 (tuned on 1e-05)\n"),
            std::string::npos) << w.output;
  const auto wr = nlohmann::json::parse(read(dir / "w/run.json"));
  ASSERT_EQ(wr["warnings"].size(), 1u);
  EXPECT_NE(wr["warnings"][0].get<std::string>().find("Jm 2e-05 (tuned on 1e-05)"), std::string::npos);
  std::ofstream(dir / "badnominal.json") << R"({"controller": "pi", "gains": {"kp_theta": 1, "kp_omega": 1, "ki_omega": 1}, "nominal": {"Jx": 1}})";
  const CommandResult bn = fjtune("simulate --gains badnominal.json --out x", dir);
  EXPECT_EQ(bn.code, 2);
  EXPECT_NE(bn.output.find("badnominal.json: nominal.Jx is not a plant parameter"), std::string::npos) << bn.output;

  EXPECT_EQ(fjtune("simulate --gains t/gains.json --controller pi --out x", dir).code, 2);
  std::ofstream(dir / "bad.json") << R"({"controller": "pi", "gains": {"kp_theta": 1, "Ks": 2}})";
  const CommandResult bad = fjtune("simulate --gains bad.json --out x", dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("bad.json: gains.Ks is not a gain of the pi controller"), std::string::npos) << bad.output;
  std::ofstream(dir / "broken.json") << R"({"controller": "pi", "gains": )";
  EXPECT_NE(fjtune("simulate --gains broken.json --out x", dir).output.find("broken.json: not valid JSON"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "x"));
}

TEST_F(Cli, CtrlCStopsTuningAndKeepsTheBestPointSoFar) {
  // A budget far beyond a second; SIGINT after one second. Without the default loop bound (Ms <= 2):
  // the paper's PI breaks it (Ms 4.25), so under it the best point so far is the best feasible one,
  // which after few evaluations (a sanitized build) may cost more than the infeasible start.
  const CommandResult r = fjtune("tune --out t --set tuning.constraints.Ms=0 --set tuning.global_evaluations=1000000 "
                                 "--set tuning.time_limit=600 & "
                                 "pid=$!; sleep 1; kill -INT $pid; wait $pid; echo \"exit=$?\"", dir);
  EXPECT_NE(r.output.find("exit=130"), std::string::npos) << r.output;
  const auto g = nlohmann::json::parse(read(dir / "t/gains.json"));
  EXPECT_EQ(g["status"], "interrupted");
  EXPECT_GT(g["evaluations"].get<long>(), 10);
  EXPECT_LE(g["cost"].get<double>(), g["initial"]["assessment"]["cost"].get<double>());
}

TEST_F(Cli, ExperimentThenIdentifyWritesANominalSetTheOtherCommandsRead) {
  const std::string cfg = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";
  CommandResult r = fjtune("simulate --experiment --config '" + cfg + "' --out exp", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(read(dir / "exp/experiment.csv").rfind("t,V,I,theta,Omega,q\n0,", 0), 0u);
  r = fjtune("simulate --experiment --log-every 2 --config '" + cfg + "' --out exp2", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("an identification log needs every sample"), std::string::npos) << r.output;

  r = fjtune("identify --log exp/experiment.csv --truth exp/config.toml --out id", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"identified.json", "nominal.toml", "config.toml", "fit.csv", "fit.svg", "residuals.svg"})
    EXPECT_TRUE(fs::exists(dir / "id" / f)) << f;
  const auto j = nlohmann::json::parse(read(dir / "id/identified.json"));
  EXPECT_TRUE(j["solver"]["converged"].get<bool>());
  for (const char* p : {"R", "L", "KE", "Jm", "f", "K", "m1"}) {
    const auto& e = j["parameters"][p];
    EXPECT_TRUE(e["free"].get<bool>()) << p;
    EXPECT_NEAR(e["value"].get<double>(), e["true"].get<double>(), 0.01 * e["true"].get<double>()) << p;
    EXPECT_GT(e["std_error"].get<double>(), 0.0) << p;
  }
  EXPECT_EQ(j["parameters"]["Kt"]["tied_to"], "KE");
  EXPECT_EQ(j["correlation"]["names"].size(), 7u);
  // The verdict: the model explains its own experiment's log (noise, quantised encoders).
  EXPECT_TRUE(j["adequate"].get<bool>());
  EXPECT_TRUE(j["standard_errors_honest"].get<bool>());
  for (const char* c : {"I", "Omega", "theta", "q"}) {
    const auto& a = j["fit"][c]["adequacy"];
    EXPECT_TRUE(a["adequate"].get<bool>()) << c;
    EXPECT_GT(a["noise_floor"].get<double>(), 0.0) << c;
    EXPECT_LT(a["floor_ratio"].get<double>(), 1.5) << c;
    EXPECT_EQ(a["whiteness"]["autocorrelation"].size(), 20u) << c;
    EXPECT_EQ(a["whiteness"]["lag1_autocorrelation"], a["whiteness"]["autocorrelation"][0]) << c;
  }
  EXPECT_NE(r.output.find("model: adequate"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("not honest"), std::string::npos) << r.output;

  // The same log with its current column delayed by two samples: the fit converges, and says
  // that the model does not explain the log, naming the channel, and that the errors are not honest.
  {
    std::istringstream in(read(dir / "exp/experiment.csv"));
    std::ofstream out(dir / "delayed.csv");
    std::string line;
    std::getline(in, line);
    out << line << "\n";
    std::vector<std::string> I;  // the I column (the third) of the rows so far
    for (std::size_t k = 0; std::getline(in, line); ++k) {
      std::vector<std::string> f;
      std::stringstream fields(line);
      for (std::string v; std::getline(fields, v, ',');) f.push_back(v);
      I.push_back(f[2]);
      f[2] = I[k >= 2 ? k - 2 : 0];
      for (std::size_t i = 0; i < f.size(); ++i) out << (i ? "," : "") << f[i];
      out << "\n";
    }
  }
  r = fjtune("identify --log delayed.csv --out id_delayed", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto d = nlohmann::json::parse(read(dir / "id_delayed/identified.json"));
  EXPECT_FALSE(d["adequate"].get<bool>());
  EXPECT_FALSE(d["standard_errors_honest"].get<bool>());
  EXPECT_FALSE(d["fit"]["I"]["adequacy"]["adequate"].get<bool>());
  EXPECT_FALSE(d["fit"]["I"]["adequacy"]["whiteness"]["white"].get<bool>());
  EXPECT_GT(d["fit"]["I"]["adequacy"]["floor_ratio"].get<double>(), 1.5);
  EXPECT_NE(r.output.find("model: NOT ADEQUATE"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("channel I: the residual RMS"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("try: the current sensor's terms (--free ...,current_offset,current_gain,current_delay"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("* not honest"), std::string::npos) << r.output;
  EXPECT_NE(read(dir / "id_delayed/nominal.toml").find("NOT ADEQUATE"), std::string::npos);

  // nominal.toml is a config: simulate reads it, and its nominal set is the identified one.
  r = fjtune("simulate --config id/nominal.toml --out sim", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string resolved = read(dir / "sim/config.toml");
  const double R = j["parameters"]["R"]["value"].get<double>();
  EXPECT_NE(resolved.find(fmt_double("R = ", R)), std::string::npos);

  // An earlier identification is not overwritten without --force; a bad log is refused.
  r = fjtune("identify --log exp/experiment.csv --out id", dir);
  EXPECT_EQ(r.code, 2);
  std::ofstream(dir / "bad.csv") << "t,V,I,theta\n0,1,2,3\n";
  r = fjtune("identify --log bad.csv --out id2", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bad.csv:1: missing column 'Omega'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "id2"));
  r = fjtune("identify --log exp/experiment.csv --free R,N --out id3", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--free N"), std::string::npos) << r.output;
}

// Issue 10: a log as another tool writes it (other names, ms, mA, deg, rpm, encoder counts),
// fit together with a second log, and validated on a held-out one; bad mappings refused.
TEST_F(Cli, IdentifyReadsAnotherToolsColumnsFitsTwoLogsAndValidates) {
  const std::string cfg = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";
  for (const std::string& run : {std::string("a --set experiment.seed=1"), std::string("b --set experiment.seed=2 --set sensors.seed=2"),
                                 std::string("held --set experiment.seed=3 --set sensors.seed=3")}) {
    const std::string name = run.substr(0, run.find(' '));
    const CommandResult r = fjtune("simulate --experiment --config '" + cfg + "' --out " + name +
                                   run.substr(run.find(' ')), dir);
    ASSERT_EQ(r.code, 0) << r.output;
  }
  // A log as another tool writes it.
  const auto convert = [&](const fs::path& from, const fs::path& to) {
    std::istringstream in(read(from));
    std::ofstream out(to);
    std::string line;
    std::getline(in, line);
    out << "time_ms,u,iq_mA,pos_deg,speed_rpm,link\n";
    out.precision(17);
    const double pi = 3.14159265358979323846;
    while (std::getline(in, line)) {
      double t, V, I, th, w, q;
      ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &t, &V, &I, &th, &w, &q), 6);
      out << t * 1e3 << "," << V << "," << I * 1e3 << "," << th * 180 / pi << "," << w * 60 / (2 * pi) << ","
          << q * 131072 / (2 * pi) << "\n";
    }
  };
  convert(dir / "b/experiment.csv", dir / "other.csv");
  convert(dir / "held/experiment.csv", dir / "held_other.csv");
  const std::string columns = "--columns t=time_ms:ms,V=u,I=iq_mA:mA,theta=pos_deg:deg,Omega=speed_rpm:rpm,q=link:counts "
                              "--counts-per-rev 131072";
  // Bad mappings: exit 2, the rule, nothing written.
  CommandResult r = fjtune("identify --config '" + cfg + "' --log other.csv --columns I=iq_mA:deg --out bad", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("I is a current: use one of A, mA"), std::string::npos) << r.output;
  r = fjtune("identify --config '" + cfg + "' --log other.csv --columns I=current --out bad", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("other.csv:1: --columns I=current: the header has no column 'current'"), std::string::npos) << r.output;
  r = fjtune("identify --config '" + cfg + "' --log other.csv --columns Iq=iq_mA --out bad", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("'Iq' is not one of fjtune's columns"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad"));

  // The other tool's log (b's), validated on a held-out log of the same tool (one map reads every file).
  r = fjtune("identify --config '" + cfg + "' --log other.csv " + columns + " --truth b/config.toml --validate held_other.csv --out id", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("validation on held_other.csv"), std::string::npos) << r.output;
  auto j = nlohmann::json::parse(read(dir / "id/identified.json"));
  EXPECT_EQ(j["log"]["columns"]["Omega"]["column"], "speed_rpm");
  EXPECT_EQ(j["log"]["columns"]["Omega"]["unit"], "rpm");
  EXPECT_NEAR(j["log"]["columns"]["q"]["factor"].get<double>(), 2 * 3.14159265358979323846 / 131072, 1e-18);
  for (const char* p : {"R", "L", "KE", "Jm", "f", "K", "m1"})
    EXPECT_NEAR(j["parameters"][p]["value"].get<double>(), j["parameters"][p]["true"].get<double>(),
                0.01 * j["parameters"][p]["true"].get<double>()) << p;
  ASSERT_EQ(j["validation"].size(), 1u);
  for (const char* c : {"I", "Omega", "theta", "q"})
    EXPECT_GT(j["validation"][0]["channels"][c]["fit_percent"].get<double>(), 95.0) << c;
  EXPECT_TRUE(fs::exists(dir / "id/validation_1.csv"));
  EXPECT_TRUE(fs::exists(dir / "id/validation.svg"));
  EXPECT_NE(read(dir / "id/config.toml").find("# Replay: fjtune identify --config config.toml --log other.csv --columns "),
            std::string::npos);

  // Two logs in one fit: both listed, standard errors below the single log's.
  r = fjtune("identify --config '" + cfg + "' --log a/experiment.csv --log b/experiment.csv --truth a/config.toml --out two", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto two = nlohmann::json::parse(read(dir / "two/identified.json"));
  ASSERT_EQ(two["logs"].size(), 2u);
  EXPECT_EQ(two["logs"][1]["file"], "b/experiment.csv");
  EXPECT_EQ(two["logs"][1]["fit"].size(), 4u);
  for (const char* p : {"R", "L", "KE", "Jm", "f", "K", "m1"})
    EXPECT_LT(two["parameters"][p]["std_error"].get<double>(), j["parameters"][p]["std_error"].get<double>()) << p;

  // A log longer than --max-samples is fit on windows spread over it, listed in identified.json.
  r = fjtune("identify --config '" + cfg + "' --log a/experiment.csv --max-samples 10000 --windows 4 --out windows", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("more than --max-samples 10000: fit on 4 windows of 2500 samples"), std::string::npos) << r.output;
  const auto w = nlohmann::json::parse(read(dir / "windows/identified.json"));
  ASSERT_EQ(w["logs"][0]["windows"].size(), 4u);
  EXPECT_EQ(w["logs"][0]["fitted_samples"], 10000);
  EXPECT_EQ(w["logs"][0]["windows"][3]["first_sample"].get<long>() + 2500, w["log"]["samples"].get<long>());
  EXPECT_NE(read(dir / "windows/config.toml").find("--max-samples 10000 --windows 4"), std::string::npos);
  r = fjtune("identify --config '" + cfg + "' --log a/experiment.csv --max-samples 1000 --windows 4 --out windows2", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--max-samples 1000: must be 0"), std::string::npos) << r.output;
}

TEST_F(Cli, RobustnessWritesItsReportAndItsReplayCommandReproducesTheWorstCase) {
  CommandResult r = fjtune("robustness --samples 16 --set robustness.worst_evaluations=30 --set robustness.sweep_points=3 --out rob", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"report.html", "report.md", "summary.json", "samples.csv", "config.toml", "candidates/pi.toml",
                        "tornado_cost.svg", "envelope.svg", "worst_case.svg", "distributions.svg"})
    EXPECT_TRUE(fs::exists(dir / "rob" / f)) << f;
  const auto s = nlohmann::json::parse(read(dir / "rob/summary.json"));
  EXPECT_EQ(s["samples"], 16);
  const auto& worst = s["controllers"]["smc"]["worst_case"]["cost"];
  const std::string replay = worst["replay"].get<std::string>();
  ASSERT_EQ(replay.rfind("fjtune simulate ", 0), 0u) << replay;
  // The report names the gains under test, the version and the date.
  const std::string md = read(dir / "rob/report.md");
  EXPECT_NE(md.find("## Gains under test"), std::string::npos);
  EXPECT_NE(md.find("| smc | smc | `K1` = 50 1/s, `Ks` = 0.02 N m, `phi` = 2 rad/s |"), std::string::npos) << md;
  EXPECT_TRUE(std::regex_search(md, std::regex(R"(fjtune \S+ \(\S+\), 20\d\d-\d\d-\d\d \d\d:\d\d UTC\.)"))) << md.substr(0, 300);
  // The spec bounds are drawn: a dotted line per bound near the data.
  const std::string gp = read(dir / "rob/figures.gp");
  EXPECT_NE(gp.find("b_ = 0.08;"), std::string::npos);
  EXPECT_NE(gp.find("title 'q_ref ± 0.08 rad (spec)'"), std::string::npos);
  r = fjtune(replay.substr(7) + " --out replay", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto m = nlohmann::json::parse(read(dir / "replay/metrics.json"));
  for (const char* k : {"itae_theta", "tv_voltage", "max_abs_e_q"})
    EXPECT_EQ(m["metrics"][k].get<double>(), worst["outcome"]["metrics"][k].get<double>()) << k;

  // The same folder is refused without --force; bad input exits 2 without touching it.
  r = fjtune("robustness --samples 4 --out rob", dir);
  EXPECT_EQ(r.code, 2);
  r = fjtune("robustness --controllers pi,lqr --out rob2", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("unknown controller 'lqr'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "rob2"));
}

// --analyses runs only the analyses named: their files, summary.json keys and report sections,
// none of the others'; the Monte Carlo alone gives the same draws, byte for byte, as a full run.
// Issue 26 item 11: a plant RK4 cannot integrate at the configured step (K = 1e8 N·m/rad: its fastest
// mode needs n_sub >= 7). Every draw diverges; the terminal, report.md and summary.json say why (RK4,
// not the loop, whose linearisation is stable), the figures of an empty set are not attempted (gnuplot
// failed on them), and the draws on which both diverged are no win for either.
TEST_F(Cli, RobustnessSaysWhenRk4CannotIntegrateThePlant) {
  const CommandResult r =
      fjtune("robustness --set plant.K=1e8 --set nominal.K=1e8 --samples 8 --analyses montecarlo --out stiff", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("note: the nominal run of pi diverged:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("RK4 is numerically unstable at this step"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("gnuplot failed"), std::string::npos) << r.output;
  const auto s = nlohmann::json::parse(read(dir / "stiff/summary.json"));
  for (const char* c : {"pi", "smc"}) {
    const auto& cand = s["controllers"][c];
    EXPECT_EQ(cand["monte_carlo"]["divergence_rate"].get<double>(), 1.0) << c;
    EXPECT_NE(cand["nominal"]["message"].get<std::string>().find("simulation.n_sub to 7"), std::string::npos) << c;
    for (const auto& [other, rate] : cand["monte_carlo"]["win_rate_against"].items()) EXPECT_EQ(rate.get<double>(), 0.0) << c << " " << other;
  }
  const std::string md = read(dir / "stiff/report.md");
  EXPECT_NE(md.find("**The nominal run of smc diverged**"), std::string::npos);
  EXPECT_NE(md.find("Every draw of every candidate diverged"), std::string::npos);
  EXPECT_NE(md.find("a draw on which both diverged counts for neither"), std::string::npos);
  EXPECT_EQ(md.find("distributions.svg"), std::string::npos);
  // A plant RK4 integrates: none of it.
  const CommandResult ok = fjtune("robustness --samples 8 --analyses montecarlo --out fine", dir);
  ASSERT_EQ(ok.code, 0) << ok.output;
  EXPECT_EQ(ok.output.find("note: the nominal run"), std::string::npos) << ok.output;
  EXPECT_FALSE(nlohmann::json::parse(read(dir / "fine/summary.json"))["controllers"]["pi"]["nominal"].contains("message"));
}

TEST_F(Cli, RobustnessAnalysesRunsOnlyThoseNamed) {
  const std::string small = " --samples 8 --set robustness.worst_evaluations=20 --set robustness.sweep_points=3";
  CommandResult r = fjtune("robustness" + small + " --out full", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  r = fjtune("robustness --analyses montecarlo" + small + " --out mc", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("cost, worst case"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cost, median"), std::string::npos) << r.output;
  EXPECT_EQ(read(dir / "mc/samples.csv"), read(dir / "full/samples.csv"));
  EXPECT_EQ(read(dir / "mc/envelope.csv"), read(dir / "full/envelope.csv"));
  for (const char* f : {"sweeps.csv", "tornado_cost.csv", "worst"}) EXPECT_FALSE(fs::exists(dir / "mc" / f)) << f;
  auto s = nlohmann::json::parse(read(dir / "mc/summary.json"));
  EXPECT_EQ(s["analyses"], nlohmann::json::array({"montecarlo"}));
  EXPECT_FALSE(nlohmann::json::parse(read(dir / "full/summary.json")).contains("analyses"));
  for (const char* c : {"pi", "smc"}) {
    const auto& cand = s["controllers"][c];
    EXPECT_TRUE(cand.contains("nominal") && cand.contains("monte_carlo")) << c;
    for (const char* k : {"worst_case", "margins", "sweeps"}) EXPECT_FALSE(cand.contains(k)) << c << " " << k;
  }
  std::string md = read(dir / "mc/report.md");
  EXPECT_NE(md.find("## Monte Carlo: metric distributions"), std::string::npos);
  for (const char* h : {"## Worst case", "## Margins", "## One parameter at a time", "smallest spec margin"})
    EXPECT_EQ(md.find(h), std::string::npos) << h;
  EXPECT_NE(md.find("Analyses run (`--analyses`): montecarlo; the others were not run."), std::string::npos) << md.substr(0, 2000);

  // The worst case and the margins without the draws: no samples.csv; the margins are the full run's.
  r = fjtune("robustness --analyses worst,margins" + small + " --out wm", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"samples.csv", "envelope.csv", "sweeps.csv", "dist_itae_theta.csv"}) EXPECT_FALSE(fs::exists(dir / "wm" / f)) << f;
  EXPECT_EQ(r.output.find("samples.csv"), std::string::npos) << r.output;  // it lists only what it wrote
  EXPECT_TRUE(fs::exists(dir / "wm/worst/pi.csv"));
  s = nlohmann::json::parse(read(dir / "wm/summary.json"));
  EXPECT_EQ(s["analyses"], nlohmann::json::array({"worst", "margins"}));
  const auto full = nlohmann::json::parse(read(dir / "full/summary.json"));
  EXPECT_EQ(s["controllers"]["smc"]["margins"], full["controllers"]["smc"]["margins"]);
  EXPECT_FALSE(s["controllers"]["smc"].contains("monte_carlo"));
  md = read(dir / "wm/report.md");
  EXPECT_NE(md.find("## Worst case"), std::string::npos);
  EXPECT_NE(md.find("## Margins"), std::string::npos);
  EXPECT_EQ(md.find("## Monte Carlo"), std::string::npos);
  EXPECT_EQ(md.find("Replay Monte Carlo draw"), std::string::npos);

  // Unknown, repeated or empty names: exit 2, the valid names listed, no folder.
  for (const char* bad : {"sweeps,lqr", "worst,worst", "montecarlo,", ""}) {
    r = fjtune(std::string("robustness --analyses '") + bad + "'" + small + " --out bad", dir);
    EXPECT_EQ(r.code, 2) << bad << ": " << r.output;
    EXPECT_FALSE(fs::exists(dir / "bad")) << bad;
  }
  r = fjtune("robustness --analyses sweeps,lqr --out bad", dir);
  EXPECT_NE(r.output.find("unknown analysis 'lqr' (a comma-separated list of sweeps, montecarlo, worst, margins)"), std::string::npos)
      << r.output;
}

// SIGINT while a command computes: it stops promptly (the tests allow a few seconds for CI and
// the sanitizer build), writes what is complete marked interrupted, leaves no staging or
// temporary file, exits 130, and the folder can be run into again.
struct Interrupted {
  int exit_code = -1;
  long ms_after_signal = -1;
  std::string output;
};

Interrupted interrupt(const std::string& args, double after_s, const fs::path& dir, const std::string& signal = "INT") {
  const CommandResult r = fjtune(args + fmt_interrupt(after_s, signal), dir);
  Interrupted out;
  out.output = r.output;
  const auto e = r.output.find("exit="), t = r.output.find("ms=");
  if (e != std::string::npos) out.exit_code = std::stoi(r.output.substr(e + 5));
  if (t != std::string::npos) out.ms_after_signal = std::stol(r.output.substr(t + 3));
  return out;
}

// No temporary file, staging folder (.NAME.partial-<pid>, beside the folder) or lock is left.
void expect_no_leftovers(const fs::path& folder) {
  for (const auto& entry : fs::recursive_directory_iterator(folder.parent_path())) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(name.find(".tmp-"), std::string::npos) << entry.path();
    EXPECT_EQ(name.find(".partial-"), std::string::npos) << entry.path();
    EXPECT_EQ(name.find(".lock"), std::string::npos) << entry.path();
  }
}

#ifdef FJTUNE_SANITIZED
constexpr long kPromptMs = 20000;
#else
constexpr long kPromptMs = 6000;
#endif

TEST_F(Cli, CtrlCStopsIdentifyRobustnessAndStudyAndTheFolderCanBeReused) {
  // A 20 s experiment (200,000 rows) takes longer to identify than the signal's delay.
  const std::string cfg = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";
  ASSERT_EQ(fjtune("simulate --experiment --config '" + cfg + "' --set simulation.t_end=20 --out exp", dir).code, 0);
  Interrupted r = interrupt("identify --log exp/experiment.csv --out id", 1.5, dir);
  EXPECT_EQ(r.exit_code, 130) << r.output;
  EXPECT_LT(r.ms_after_signal, kPromptMs) << r.output;
  auto j = nlohmann::json::parse(read(dir / "id/identified.json"));
  EXPECT_TRUE(j["interrupted"].get<bool>());
  expect_no_leftovers(dir / "id");

  r = interrupt("robustness --samples 200000 --out rob", 1.0, dir, "TERM");  // SIGTERM alike
  EXPECT_EQ(r.exit_code, 130) << r.output;
  EXPECT_LT(r.ms_after_signal, kPromptMs) << r.output;
  j = nlohmann::json::parse(read(dir / "rob/summary.json"));
  EXPECT_EQ(j["status"], "interrupted");
  expect_no_leftovers(dir / "rob");
  EXPECT_EQ(fjtune("robustness --samples 8 --set robustness.worst_evaluations=20 --set robustness.sweep_points=3 --out rob --force", dir).code, 0);
  EXPECT_EQ(nlohmann::json::parse(read(dir / "rob/summary.json"))["status"], "ok");

  r = interrupt("study --out s", 1.0, dir);
  EXPECT_EQ(r.exit_code, 130) << r.output;
  EXPECT_LT(r.ms_after_signal, kPromptMs) << r.output;
  j = nlohmann::json::parse(read(dir / "s/study.json"));
  EXPECT_EQ(j["status"], "interrupted");
  EXPECT_TRUE(fs::exists(dir / "s/report.md"));
  expect_no_leftovers(dir / "s");
}

// The same command line with 1 and with 2 threads writes byte-identical JSON.
TEST_F(Cli, SameSeedGivesByteIdenticalJsonOnOneAndTwoThreads) {
  const std::string cfg = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";
  ASSERT_EQ(fjtune("simulate --experiment --config '" + cfg + "' --out exp", dir).code, 0);
  for (const char* threads : {"1", "2"}) {  // the same command lines, run in t1/ and t2/
    const std::string env = std::string("FJTUNE_THREADS=") + threads + " ";
    const fs::path cwd = dir / (std::string("t") + threads);
    fs::create_directories(cwd);
    ASSERT_EQ(fjtune("robustness --samples 30 --seed 7 --set robustness.worst_evaluations=30 --out rob", cwd, env).code, 0);
    ASSERT_EQ(fjtune("tune --controller smc --seed 3 --out tune", cwd, env).code, 0);
    ASSERT_EQ(fjtune("identify --log ../exp/experiment.csv --out id", cwd, env).code, 0);
  }
  for (const char* f : {"rob/summary.json", "rob/samples.csv", "tune/gains.json", "id/identified.json"}) {
    const std::string a = read(dir / "t1" / f), b = read(dir / "t2" / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " differs between 1 and 2 threads";
  }
}

// Numerical faults end in a clear status, never an abort, a hang or a NaN in a report.
bool has_nan_text(const std::string& s) {
  static const std::regex word("(^|[^A-Za-z_])(nan|inf|infinity)([^A-Za-z_]|$)", std::regex::icase);
  return std::regex_search(s, word);
}

TEST_F(Cli, NumericalFaultsEndInAClearStatusWithoutNaNs) {
  struct Case {
    std::string args;
    std::string file;
  };
  const std::vector<Case> cases{
      {"simulate --set controller.pi.kp_theta=1e7 --out a", "a/metrics.json"},               // unstable gains
      {"simulate --set plant.Jm=1e-14 --out b", "b/metrics.json"},                           // 1e-9 relative
      {"simulate --set plant.Jm=1e4 --set plant.J1=6.5e6 --out c", "c/metrics.json"},        // 1e9 relative
      {"simulate --set nominal.K=5e10 --controller smc --out d", "d/metrics.json"},          // extreme model
      {"simulate --set simulation.Ts=2.5e-3 --set current_loop.bandwidth_hz=150 --out e", "e/metrics.json"},  // Ts ~ L/R
      {"tune --set nominal.Jm=1e-14 --set plant.Jm=1e-14 --set tuning.starts=1 --set tuning.global_evaluations=20 "
       "--set tuning.local_evaluations=10 --out f", "f/gains.json"},
      {"robustness --samples 6 --set nominal.K=5e10 --set robustness.worst_evaluations=20 --set robustness.sweep_points=3 "
       "--out g", "g/summary.json"},
  };
  for (const Case& c : cases) {
    const CommandResult r = fjtune(c.args, dir);
    EXPECT_TRUE(r.code == 0 || r.code == 1) << c.args << "\n" << r.output;
    ASSERT_TRUE(fs::exists(dir / c.file)) << c.args;
    const std::string text = read(dir / c.file);
    EXPECT_FALSE(has_nan_text(text)) << c.args;
    EXPECT_TRUE(nlohmann::json::accept(text)) << c.args;
  }
  EXPECT_FALSE(has_nan_text(read(dir / "g/report.md")));
  // A constant (all-zero) log: identified.json says nothing is determined, with no NaN.
  std::ofstream log(dir / "zero.csv");
  log << "t,V,I,theta,Omega,q\n";
  for (int k = 0; k < 500; ++k) log << k * 1e-4 << ",0,0,0,0,0\n";
  log.close();
  const CommandResult r = fjtune("identify --log zero.csv --out z", dir);
  EXPECT_TRUE(r.code == 0 || r.code == 1) << r.output;
  const std::string text = read(dir / "z/identified.json");
  EXPECT_FALSE(has_nan_text(text));
  EXPECT_NE(text.find("not identifiable"), std::string::npos);
  // A log with a single NaN is refused, naming the line.
  std::ofstream bad(dir / "nan.csv");
  bad << "t,V,I,theta,Omega\n";
  for (int k = 0; k < 300; ++k) bad << k * 1e-4 << "," << (k == 123 ? "nan" : "1") << ",0,0,0\n";
  bad.close();
  const CommandResult rn = fjtune("identify --log nan.csv --out n", dir);
  EXPECT_EQ(rn.code, 2);
  EXPECT_NE(rn.output.find("nan.csv:125: column 'V': nan is not finite"), std::string::npos) << rn.output;
}

TEST_F(Cli, AnUnusableOutputFolderIsReportedBeforeAnyWork) {
  for (const char* cmd : {"tune --out /dev/null/x", "robustness --out /dev/null/x", "study --out /dev/null/x",
                          "simulate --out /dev/null/x"}) {
    const CommandResult r = fjtune(cmd, dir);
    EXPECT_EQ(r.code, 2) << cmd << "\n" << r.output;
    EXPECT_NE(r.output.find("/dev/null/x"), std::string::npos) << cmd << "\n" << r.output;
    EXPECT_EQ(r.output.find("evaluations"), std::string::npos) << cmd << ": it ran before failing";
  }
}

// FJTUNE_THREADS is read by the command, which passes it down in the configuration (the
// libraries read no environment): the run records it, and a bad value is bad usage.
TEST_F(Cli, FjtuneThreadsIsPassedDownByTheCommand) {
  const std::string small = "--set tuning.starts=1 --set tuning.global_evaluations=10 --set tuning.local_evaluations=5 "
                            "--set simulation.t_end=1.2";
  ASSERT_EQ(fjtune("tune " + small + " --out t", dir, "FJTUNE_THREADS=1 ").code, 0);
  EXPECT_EQ(nlohmann::json::parse(read(dir / "t/run.json"))["threads"], 1);
  EXPECT_NE(read(dir / "t/config.toml").find("threads = 1"), std::string::npos);
  const CommandResult r = fjtune("tune " + small + " --out u", dir, "FJTUNE_THREADS=two ");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("FJTUNE_THREADS"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "u"));
}

TEST_F(Cli, AnalyzeWritesMarginsBodeFiguresAndExplainsSta) {
  const CommandResult r = fjtune("analyze", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path out = dir / "results/analyze/pi";
  for (const char* f : {"margins.json", "bode.csv", "report.md", "run.json", "config.toml", "bode.svg",
                        "sensitivity.svg", "nyquist.svg"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const auto m = nlohmann::json::parse(read(out / "margins.json"));
  EXPECT_TRUE(m["stable"].get<bool>());
  EXPECT_NEAR(m["phase_margin_deg"].get<double>(), 14.04, 0.1);
  EXPECT_TRUE(m["gain_margin_low"].is_null());
  EXPECT_EQ(m["gain_crossovers"].size(), 3u);
  const std::string csv = read(out / "bode.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "f_hz,L_mag,L_db,L_phase_deg,L_re,L_im,S_db,T_db");
  EXPECT_EQ(nlohmann::json::parse(read(out / "run.json"))["provenance"]["fjtune_version"], "0.1.0");

  // The resolved config replays the same margins; a different hold moves them.
  const CommandResult again = fjtune("analyze --config results/analyze/pi/config.toml --out replay", dir);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "replay/margins.json"))["phase_margin_deg"], m["phase_margin_deg"]);
  ASSERT_EQ(fjtune("analyze --at q=0 --out at0", dir).code, 0);
  EXPECT_EQ(nlohmann::json::parse(read(dir / "at0/margins.json"))["q_hold"].get<double>(), 0.0);

  const CommandResult sta = fjtune("analyze --controller sta --out sta", dir);
  EXPECT_EQ(sta.code, 2);
  EXPECT_NE(sta.output.find("super-twisting law has no linearisation"), std::string::npos) << sta.output;
  EXPECT_EQ(fjtune("analyze --at theta=1 --out bad", dir).code, 2);
  // A hold beyond one turn is the same hold as q - 2 pi k: refused, naming the rule (it was analysed).
  const CommandResult far = fjtune("analyze --at q=100 --out bad", dir);
  EXPECT_EQ(far.code, 2);
  EXPECT_NE(far.output.find("|q| <= 2 pi"), std::string::npos) << far.output;
  EXPECT_EQ(fjtune("analyze --at q=6.28 --out at628", dir).code, 0);
  EXPECT_EQ(fjtune("analyze --controller smc --set controller.smc.phi=0 --out bad", dir).code, 2);
  EXPECT_FALSE(fs::exists(dir / "sta"));
  EXPECT_FALSE(fs::exists(dir / "bad"));
  EXPECT_EQ(fjtune("analyze", dir).code, 2);  // the earlier result stays
}

// The arm (docs/model.md section 8) from the command line: tune both joints in one search, replay the
// gains with simulate, tune one joint, and assess the tuned gains with robustness.
TEST_F(Cli, ArmTuneWritesPerJointGainsThatSimulateAndRobustnessReplay) {
  const std::string arm = std::string(" --config '") + FJTUNE_SOURCE_DIR + "/configs/arm2.toml'";
  const std::string small = " --set tuning.starts=1 --set tuning.global_evaluations=30 --set tuning.local_evaluations=20";
  const CommandResult r = fjtune("tune" + arm + small + " --out t", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("not checked: the linear analysis (docs/model.md section 10) is of one joint"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("candidates refused"), std::string::npos) << r.output;  // no claim of stability
  const auto g = nlohmann::json::parse(read(dir / "t/gains.json"));
  EXPECT_EQ(g["joints"], 2);
  EXPECT_EQ(g["joint"], "all");
  ASSERT_EQ(g["gains"]["kp_theta"].size(), 2u);
  EXPECT_EQ(g["nominal"]["K"], nlohmann::json::parse("[50.0, 30.0]"));
  EXPECT_FALSE(g["loop_constraints"]["checked"].get<bool>());
  EXPECT_LT(g["cost"].get<double>(), g["initial"]["assessment"]["cost"].get<double>());
  const std::string history = read(dir / "t/history.csv");
  EXPECT_EQ(history.substr(0, history.find('\n')),
            "index,start,stage,kp_theta_1,kp_theta_2,kp_omega_1,kp_omega_2,ki_omega_1,ki_omega_2,cost,merit,feasible,run_status");

  const CommandResult s = fjtune("simulate" + arm + " --gains t/gains.json --out s", dir);
  ASSERT_EQ(s.code, 0) << s.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "s/metrics.json"))["metrics"], g["metrics"]);  // the same run
  EXPECT_EQ(s.output.find("warning:"), std::string::npos) << s.output;
  // An arm's gains on a single joint: refused, naming the file.
  const CommandResult one = fjtune("simulate --gains t/gains.json --out x", dir);
  EXPECT_EQ(one.code, 2);

  const CommandResult j2 = fjtune("tune" + arm + small + " --joint 2 --out j2", dir);
  ASSERT_EQ(j2.code, 0) << j2.output;
  const auto g2 = nlohmann::json::parse(read(dir / "j2/gains.json"));
  EXPECT_EQ(g2["joint"], 2);
  for (const auto& [name, values] : g2["gains"].items()) EXPECT_EQ(values[0], g2["initial"]["gains"][name][0]) << name;
  const CommandResult j3 = fjtune("tune" + arm + small + " --joint 3 --out j3", dir);
  EXPECT_EQ(j3.code, 2);
  EXPECT_NE(j3.output.find("--joint 3: the arm has plant.joints = 2"), std::string::npos) << j3.output;
  EXPECT_FALSE(fs::exists(dir / "j3"));

  std::string rob = "robustness" + arm + " --controllers pi --gains t/gains.json --samples 4 --set robustness.sweep_points=3"
                    " --set robustness.worst_evaluations=10 --out rob";
  for (const char* p : {"R", "L", "KE", "Jm", "f", "J1", "K"}) rob += std::string(" --set uncertainty.") + p + ".range=0";
  const CommandResult rb = fjtune(rob, dir);
  ASSERT_EQ(rb.code, 0) << rb.output;
  const std::string samples = read(dir / "rob/samples.csv");
  EXPECT_EQ(samples.substr(0, samples.find(",pi_tuned.")), "index,d_m1_1,d_m1_2");
  const auto sum = nlohmann::json::parse(read(dir / "rob/summary.json"));
  EXPECT_TRUE(sum["controllers"]["pi_tuned"]["margins"].contains("m1_2"));
}

// robustness --candidate "LABEL=PATH": gain sets of one controller side by side under their labels;
// the paper's gains under a label give the numbers of a plain run of that controller.
TEST_F(Cli, RobustnessAssessesLabelledCandidatesSideBySide) {
  std::ofstream(dir / "paper.json") << R"({"controller": "pi", "gains": {"kp_theta": 78.5, "kp_omega": 3.66e-3, "ki_omega": 0.287}})";
  std::ofstream(dir / "fast.json") << R"({"controller": "pi", "gains": {"kp_theta": 150, "kp_omega": 5e-3, "ki_omega": 0.5}})";
  std::ofstream(dir / "arm.json") << R"({"controller": "pi", "joints": 2, "gains": {"kp_theta": [78.5, 78.5], "kp_omega": [3.66e-3, 3.66e-3], "ki_omega": [0.287, 0.287]}})";
  const std::string small = " --samples 8 --set robustness.worst_evaluations=20 --set robustness.sweep_points=3";
  CommandResult r = fjtune(R"(robustness --candidate "pi paper=paper.json" --candidate "pi fast=fast.json")" + small + " --out two", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto two = nlohmann::json::parse(read(dir / "two/summary.json"));
  EXPECT_EQ(two["candidates"], nlohmann::json::parse(R"(["pi paper", "pi fast"])"));
  EXPECT_TRUE(fs::exists(dir / "two/candidates/pi paper.toml"));
  EXPECT_TRUE(fs::exists(dir / "two/worst/pi fast.csv"));
  const std::string md = read(dir / "two/report.md");
  EXPECT_NE(md.find("| pi paper | pi | `kp_theta` = 78.5 1/s"), std::string::npos) << md;
  EXPECT_NE(md.find("| pi fast | pi | `kp_theta` = 150 1/s"), std::string::npos) << md;
  EXPECT_NE(r.output.find("robustness of pi paper, pi fast over 8 draws"), std::string::npos) << r.output;
  EXPECT_NE(two["controllers"]["pi fast"]["nominal"], two["controllers"]["pi paper"]["nominal"]);

  r = fjtune("robustness --controllers pi" + small + " --out plain", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto plain = nlohmann::json::parse(read(dir / "plain/summary.json"));
  auto paper = two["controllers"]["pi paper"], pi = plain["controllers"]["pi"];
  for (auto* j : {&paper, &pi}) {  // what names the other candidates or the candidate's own file
    (*j)["monte_carlo"].erase("win_rate_against");
    for (const char* w : {"cost", "margin"}) (*j)["worst_case"][w].erase("replay");
  }
  EXPECT_EQ(paper, pi);

  // With --controllers too, theirs come first; --gains needs --controllers.
  r = fjtune(R"(robustness --controllers smc --candidate "pi paper=paper.json")" + small + " --out mixed", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "mixed/summary.json"))["candidates"], nlohmann::json::parse(R"(["smc", "pi paper"])"));

  // Refusals name the option and the file, exit 2 and create nothing.
  struct Bad { std::string args, message; };
  for (const Bad& b : {Bad{R"(--candidate "a=paper.json" --candidate "a=fast.json")", R"(--candidate "a=fast.json": the label 'a' is used twice)"},
                       Bad{R"(--controllers pi --candidate "pi=paper.json")", R"(--candidate "pi=paper.json": the label 'pi' is used twice)"},
                       Bad{R"(--candidate "a=missing.json")", R"(--candidate "a=missing.json": missing.json: no such file)"},
                       Bad{R"(--candidate "a=arm.json")", R"(--candidate "a=arm.json": arm.json)"},
                       Bad{R"(--candidate "paper.json")", R"(--candidate "paper.json": expected LABEL=PATH)"},
                       Bad{R"(--candidate "a/b=paper.json")", R"(the label 'a/b' may hold letters)"},
                       Bad{R"(--gains paper.json --candidate "a=fast.json")", R"(--gains paper.json: with --candidate)"}}) {
    r = fjtune("robustness " + b.args + small + " --out bad", dir);
    EXPECT_EQ(r.code, 2) << b.args << "\n" << r.output;
    EXPECT_NE(r.output.find(b.message), std::string::npos) << b.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir / "bad")) << b.args;
  }
}

// tune --design bound: Ks from the uncertainty set, held; the record in gains.json and the line
// on the terminal; the PI is refused.
TEST_F(Cli, TuneDesignBoundHoldsTheImpliedKsAndRecordsTheBound) {
  const std::string small = " --set tuning.starts=1 --set tuning.global_evaluations=30 --set tuning.local_evaluations=20";
  CommandResult r = fjtune("tune --controller smc --design bound --set 'uncertainty.set=\"corners\"'" + small + " --out t", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("matched uncertainty bound "), std::string::npos) << r.output;
  const auto g = nlohmann::json::parse(read(dir / "t/gains.json"));
  const auto& d = g["design"];
  EXPECT_EQ(d["kind"], "bound");
  EXPECT_EQ(d["margin"], 1.2);
  EXPECT_EQ(d["scenarios"], 257);  // the default box's 2^8 corners and its centre
  EXPECT_DOUBLE_EQ(d["Ks"].get<double>(), 1.2 * d["bound"].get<double>());
  EXPECT_EQ(g["gains"]["Ks"], d["Ks"]);
  EXPECT_EQ(g["initial"]["gains"]["Ks"], d["Ks"]);
  EXPECT_GT(d["bound"].get<double>(), 0.15);  // where the issue measured it (Design.DefaultBoxBound…)
  EXPECT_LT(d["bound"].get<double>(), 0.21);
  // The config it wrote replays the designed search: Ks held at the value.
  EXPECT_NE(read(dir / "t/config.toml").find("Ks = " + nlohmann::json(d["Ks"]).dump()), std::string::npos);

  r = fjtune("tune --controller pi --design bound" + small + " --out p", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--design bound: the PI controller has no switching gain Ks"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "p"));
  r = fjtune("tune --controller sta --design bound" + small + " --out p", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("super-twisting"), std::string::npos) << r.output;
}

// docs/model.md section 12.11: on the default plant sfb brings the link to its target with Ms <= 2,
// its log has the link measurements and the integral, and analyze gives the section's margins.
TEST_F(Cli, SimulateSfbBringsTheLinkToItsTargetAndAnalyzeGivesMODELsMargins) {
  const CommandResult r = fjtune("simulate --controller sfb", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path out = dir / "results/simulate/sfb";
  const auto m = nlohmann::json::parse(read(out / "metrics.json"));
  EXPECT_EQ(m["controller"], "sfb");
  EXPECT_LE(std::abs(m["metrics"]["final_e_q"].get<double>()), 1e-4);
  EXPECT_TRUE(m["margins"]["stable"].get<bool>());
  EXPECT_LE(m["margins"]["Ms"].get<double>(), 2.0);
  const std::string csv = read(out / "trajectory.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,q_ref,q,w,theta_ref,theta,Omega_ref,Omega,I_ref,I,V,T_ref,q_m,w_m,z");
  EXPECT_NE(r.output.find("linearised loop at the hold: stable"), std::string::npos) << r.output;

  const CommandResult a = fjtune("analyze --controller sfb", dir);
  ASSERT_EQ(a.code, 0) << a.output;
  const auto margins = nlohmann::json::parse(read(dir / "results/analyze/sfb/margins.json"));
  EXPECT_TRUE(margins["stable"].get<bool>());
  EXPECT_NEAR(margins["phase_margin_deg"].get<double>(), 63.8, 0.05);
  EXPECT_NEAR(margins["gain_margin"].get<double>(), 258.0, 0.5);
  EXPECT_NEAR(margins["Ms"].get<double>(), 1.02, 0.005);
  // Explicit gains bypass the design and replay through the resolved config.
  const CommandResult k = fjtune("simulate --controller sfb --set 'controller.sfb.k=[-2.11859, 0.0317709, 0.119104, 7.69410e-4, 99.6153]' --out given", dir);
  ASSERT_EQ(k.code, 0) << k.output;
  EXPECT_NE(read(dir / "given/config.toml").find("k = [-2.11859, 0.0317709, 0.119104, 0.00076941, 99.6153]"), std::string::npos)
      << read(dir / "given/config.toml");
  EXPECT_EQ(fjtune("simulate --controller sfb --set 'controller.sfb.k=[1, 2]' --out bad", dir).code, 2);
}

// docs/model.md section 11 through the command a user runs: the phase columns, the drive's
// metrics, the DC-equivalent's margins, a replayable folder, and refusals that name the key and
// leave no folder behind.
TEST_F(Cli, SimulateRunsTheThreePhaseDrive) {
  const CommandResult r = fjtune("simulate --controller smc --set plant.bldc.enabled=true --out bldc", dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("three-phase drive (averaged, pair sensing, diode commutation)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the DC-equivalent of the three-phase plant"), std::string::npos) << r.output;
  const auto m = nlohmann::json::parse(read(dir / "bldc/metrics.json"));
  EXPECT_EQ(m["status"], "ok");
  EXPECT_NEAR(m["metrics"]["itae_theta"].get<double>(), 1.157e-4, 0.0005e-4);  // docs/model.md 11.8
  EXPECT_NEAR(m["drive"]["torque_ripple6"].get<double>(), 0.01223, 0.000005);
  EXPECT_EQ(m["drive"]["commutations"].get<long>(), 444);
  EXPECT_EQ(m["drive"]["switch_count"].get<long>(), 0);
  EXPECT_TRUE(m["margins"]["available"].get<bool>());
  const std::string csv = read(dir / "bldc/trajectory.csv");
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "t,q_ref,q,w,theta_ref,theta,Omega_ref,Omega,I_ref,I,V,T_ref,S,ia,ib,ic,Te,sector");
  long rows = 0;
  std::set<int> sectors;
  while (std::getline(lines, line)) {
    std::vector<double> v;
    std::istringstream fields(line);
    for (std::string f; std::getline(fields, f, ',');) v.push_back(std::stod(f));
    ASSERT_EQ(v.size(), 18u) << line;
    EXPECT_NEAR(v[13] + v[14] + v[15], 0.0, 1e-9) << "the phase currents sum to zero: " << line;
    sectors.insert(static_cast<int>(v[17]));
    ++rows;
  }
  EXPECT_EQ(rows, 20001);
  EXPECT_EQ(sectors, (std::set<int>{0, 1, 2, 3, 4, 5}));
  // The folder replays itself: its config.toml holds the drive's keys.
  const CommandResult again = fjtune("simulate --config bldc/config.toml --out again", dir);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(read(dir / "again/trajectory.csv"), csv);
  // Refused by key, and nothing written.
  for (const auto& [set, key] : std::vector<std::pair<std::string, std::string>>{
           {"--set simulation.integrator=cvode", "simulation.integrator"},
           {"--set simulation.n_sub=4", "simulation.n_sub"},
           {"--set drive.dead_steps=2", "drive.dead_steps"},
           {"--set plant.bldc.flat_width=3.5", "plant.bldc.flat_width"},
           {"--set plant.bldc.pole_pairs=4", "plant.bldc.pole_pairs"}}) {
    const CommandResult bad = fjtune("simulate --set plant.bldc.enabled=true " + set + " --out refused", dir);
    EXPECT_EQ(bad.code, 2) << set << ": " << bad.output;
    EXPECT_NE(bad.output.find(key), std::string::npos) << bad.output;
    EXPECT_FALSE(fs::exists(dir / "refused")) << set;
  }
}

// tune on the three-phase drive (docs/model.md section 11): searched on its DC-equivalent, the
// result is scored on both plants; the DC-equivalent's score is the search's own (the default drive
// is the default winding split in two phases, exactly), and the three-phase search prints its note.
TEST_F(Cli, TuneOnTheThreePhaseDriveScoresBothPlants) {
  const std::string budget = " --set tuning.starts=1 --set tuning.global_evaluations=20 --set tuning.local_evaluations=10";
  const CommandResult r = fjtune("tune --controller pi --set plant.bldc.enabled=true --set tuning.bldc=dc_equivalent --out t" + budget, dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("searched on the DC-equivalent"), std::string::npos) << r.output;
  const auto scores = nlohmann::json::parse(read(dir / "t/three_phase.json"));
  const auto gains = nlohmann::json::parse(read(dir / "t/gains.json"));
  EXPECT_EQ(scores["searched_on"], "dc_equivalent");
  EXPECT_EQ(scores["dc_equivalent"]["cost"].get<double>(), gains["cost"].get<double>());
  EXPECT_EQ(scores["three_phase"]["drive"]["commutations"].get<long>() > 400, true);
  // On the drive, tv_voltage counts every commutation's transient: orders of magnitude above the winding's.
  EXPECT_GT(scores["three_phase"]["metrics"]["tv_voltage"].get<double>(), 100 * scores["dc_equivalent"]["metrics"]["tv_voltage"].get<double>());
  const CommandResult on_drive = fjtune("tune --controller pi --set plant.bldc.enabled=true --out d" + budget, dir);
  ASSERT_EQ(on_drive.code, 0) << on_drive.output;
  EXPECT_NE(on_drive.output.find("note: on the three-phase plant tv_voltage counts every commutation"), std::string::npos) << on_drive.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "d/three_phase.json"))["three_phase"]["cost"].get<double>(),
            nlohmann::json::parse(read(dir / "d/gains.json"))["cost"].get<double>());
}
