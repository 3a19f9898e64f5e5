// Identification: the log reader's rules, the Jet Jacobian, recovery of known parameters from
// simulated experiments (clean: to 1 %; noisy and quantised: within three honest standard
// errors over several seeds), identifiability diagnostics, and the tuning round trip.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iterator>
#include <random>
#include <sstream>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/identify.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune::identification {
namespace {

const std::string kExperiment = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";

// The experiment of configs/experiment.toml (true plant 20-40 % off nominal), with `sets`.
Scenario experiment(const std::vector<std::string>& sets = {}) { return load_scenario(kExperiment, sets); }
const std::vector<std::string> kClean{"sensors.current_noise_std=0", "sensors.speed_noise_std=0",
                                      "sensors.motor_counts=0", "sensors.link_counts=0"};

// The log a run writes (experiment.csv), read back by the strict reader.
ExperimentLog log_of(const Scenario& sc, bool with_q = true) {
  const SimResult r = simulate(sc, {1, true});
  EXPECT_EQ(r.status, RunStatus::Ok);
  std::istringstream in(report::experiment_csv(r, with_q));
  return read_log(in, "experiment.csv");
}

std::string message_of(const std::string& csv) {
  std::istringstream in(csv);
  try {
    read_log(in, "log.csv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// A valid log body of n rows at 1e-4 s, printed with `digits` decimals.
std::string rows(int n, int digits = 4, int first = 0) {
  std::string s;
  for (int k = first; k < first + n; ++k) s += fmt::format("{:.{}f},1,0.5,{},0,0\n", k * 1e-4, digits, 0.001 * k);
  return s;
}
const std::string kHeader = "t,V,I,theta,Omega,q\n";

TEST(LogReader, ReadsColumnsByNameInAnyOrderAndIgnoresExtras) {
  std::string csv = "extra,Omega,theta,I,V,t\n";
  for (int k = 0; k < 300; ++k) csv += fmt::format("x,{},{},{},{},{}\n", 2.0 * k, 3.0 * k, 4.0, -1.5, k * 1e-3);
  std::istringstream in(csv);
  const ExperimentLog log = read_log(in, "x.csv");
  ASSERT_EQ(log.size(), 300u);
  EXPECT_FALSE(log.has_q());
  EXPECT_NEAR(log.Ts, 1e-3, 1e-15);
  EXPECT_EQ(log.Omega[10], 20.0);
  EXPECT_EQ(log.theta[10], 30.0);
  EXPECT_EQ(log.I[10], 4.0);
  EXPECT_EQ(log.V[10], -1.5);
}

TEST(LogReader, AcceptsTimesUniformUpToTheirPrintedRounding) {
  // 1e-4 steps printed with 4 decimals are exact to 5e-5; printed with 17 significant digits
  // (k * 1e-4 in binary) they wobble by ulps: both are uniform.
  EXPECT_EQ(message_of(kHeader + rows(300, 4)), "");
  std::string csv = kHeader;
  for (int k = 0; k < 300; ++k) csv += fmt::format("{},1,0,0,0,0\n", k * 1e-4);
  EXPECT_EQ(message_of(csv), "");
}

TEST(LogReader, RefusesEachBrokenRuleNamingFileLineAndRule) {
  EXPECT_EQ(message_of("t,V,I,Omega\n" + rows(300)).rfind("log.csv:1: missing column 'theta'", 0), 0u);
  EXPECT_EQ(message_of("t,V,I,theta,Omega,t\n" + rows(300)), "log.csv:1: column 't' appears twice");
  EXPECT_EQ(message_of(""), "log.csv:1: the file is empty (expected a header row t, V, I, theta, Omega[, q])");
  std::string bad = kHeader + rows(10) + "0.0010,1,abc,0,0,0\n" + rows(300, 4, 11);
  EXPECT_EQ(message_of(bad), "log.csv:12: column 'I': 'abc' is not a number");
  bad = kHeader + rows(10) + "0.0010,nan,0,0,0,0\n" + rows(300, 4, 11);
  EXPECT_EQ(message_of(bad), "log.csv:12: column 'V': nan is not finite");
  bad = kHeader + rows(10) + "0.0010,1,0,0,0\n";
  EXPECT_EQ(message_of(bad), "log.csv:12: expected 6 fields as in the header, found 5");
  bad = kHeader + rows(10) + "0.0009,1,0,0,0,0\n";
  EXPECT_NE(message_of(bad).find("log.csv:12: t must increase strictly"), std::string::npos);
  bad = kHeader + rows(10) + "0.0013,1,0,0,0,0\n";  // 4 decimals: a step may wobble by 1e-4
  EXPECT_NE(message_of(bad).find("log.csv:12: t must be uniform"), std::string::npos);
  // Printed with 3 decimals, 1e-4 steps collapse: a repeated time is refused, not averaged.
  EXPECT_NE(message_of(kHeader + rows(300, 3)).find("log.csv:3: t must increase strictly"), std::string::npos);
  EXPECT_EQ(message_of(kHeader + rows(10) + "\n" + rows(300, 4, 10)), "log.csv:12: blank line inside the data");
  EXPECT_EQ(message_of(kHeader + rows(150)), "log.csv:151: the log holds 150 samples; identification needs at least 200");
  EXPECT_EQ(message_of(kHeader + rows(300) + "\n\n"), "");  // trailing blank lines are fine
}

TEST(LogReader, ReadsWhatSimulateExperimentWrites) {
  const Scenario sc = experiment();
  const SimResult r = simulate(sc, {1, true});
  std::istringstream in(report::experiment_csv(r));
  const ExperimentLog log = read_log(in, "experiment.csv");
  ASSERT_EQ(log.size(), r.log.size());
  EXPECT_GE(log.size(), 30000u);  // 3 s at 10 kHz
  EXPECT_NEAR(log.Ts, sc.simulation.Ts, 1e-15);
  for (std::size_t k : {0ul, 1234ul, log.size() - 1}) {
    EXPECT_EQ(log.V[k], r.log[k].V);
    EXPECT_EQ(log.I[k], r.log[k].I_m);
    EXPECT_EQ(log.theta[k], r.log[k].theta_m);
    EXPECT_EQ(log.q[k], r.log[k].q_m);
  }
}

// The time rule (issue 10), on times as fjtune prints them (the shortest form that reads back:
// the first stamp is "0"): refused at the first offending row, with the numbers and a diagnosis.
std::string stamps(int n, const std::function<double(int)>& t, const std::function<bool(int)>& keep = {}) {
  std::string csv = kHeader;
  for (int k = 0; k < n; ++k)
    if (!keep || keep(k)) csv += fmt::format("{},1,0.5,0,0,0\n", t(k));
  return csv;
}
const auto kGrid = [](int k) { return k * 1e-4; };

TEST(LogReader, TheTimeRuleIsStrictWhateverTheFirstStamp) {
  ASSERT_EQ(stamps(1000, kGrid).substr(kHeader.size(), 2), "0,");
  EXPECT_EQ(message_of(stamps(1000, kGrid)), "");
  // 20 missing rows (300 .. 319): the row after the gap, line 302 (row 320 is the 301st kept).
  std::string m = message_of(stamps(1000, kGrid, [](int k) { return k < 300 || k >= 320; }));
  EXPECT_EQ(m.rfind("log.csv:302: t must be uniform: time step 0.0021 s (t = 0.032 after 0.029900000000000003), "
                    "expected 0.0001 s (the rows before it)", 0), 0u) << m;
  EXPECT_NE(m.find("20 missing rows?"), std::string::npos) << m;
  // Jitter: row 150 stamped 20 us late (a fifth of a step; the stamps print 17 digits' worth).
  m = message_of(stamps(1000, [](int k) { return k * 1e-4 + (k == 150 ? 2e-5 : 0.0); }));
  EXPECT_EQ(m.rfind("log.csv:152: t must be uniform: time step 0.00012 s", 0), 0u) << m;
  EXPECT_NE(m.find("jitter?"), std::string::npos) << m;
  // A rate change: 10 kHz, then 5 kHz from row 400 on.
  m = message_of(stamps(1000, [](int k) { return k < 400 ? k * 1e-4 : 0.0399 + (k - 399) * 2e-4; }));
  EXPECT_EQ(m.rfind("log.csv:402: t must be uniform: time step 0.0002 s", 0), 0u) << m;
  EXPECT_NE(m.find("a change of rate?"), std::string::npos) << m;
  // The first stamp "0" and the first step the odd one (row 1 missing): refused at line 3,
  // against the steps after it.
  m = message_of(stamps(1000, kGrid, [](int k) { return k != 1; }));
  EXPECT_EQ(m.rfind("log.csv:3: t must be uniform: time step 0.0002 s (t = 0.0002 after 0), expected 0.0001 s "
                    "(the steps after it)", 0), 0u) << m;
  EXPECT_NE(m.find("a missing row?"), std::string::npos) << m;
  // Jitter on the first stamp itself: "0" then a late second stamp.
  m = message_of(stamps(1000, [](int k) { return k * 1e-4 + (k == 1 ? 3e-5 : 0.0); }));
  EXPECT_EQ(m.rfind("log.csv:3: t must be uniform", 0), 0u) << m;
  // Within the printed rounding: 30 kHz stamps printed with 5 decimals step 0.00003 or 0.00004.
  std::string csv = kHeader;
  for (int k = 0; k < 3000; ++k) csv += fmt::format("{:.5f},1,0.5,0,0,0\n", k / 30000.0);
  EXPECT_EQ(message_of(csv), "");
  // ... but a stamp 3 units of the last digit off is beyond it.
  csv = kHeader;
  for (int k = 0; k < 3000; ++k) csv += fmt::format("{:.5f},1,0.5,0,0,0\n", k / 30000.0 + (k == 1000 ? 3e-5 : 0.0));
  EXPECT_EQ(message_of(csv).rfind("log.csv:1002: t must be uniform", 0), 0u) << message_of(csv);
}

TEST(LogReader, LongLogsAsFjtunePrintsThemAreUniform) {
  // k Ts printed in the shortest form: the stamps' own rounding never trips the rule, at any
  // length (300,000 rows: 30 s at 10 kHz) or step.
  for (const double Ts : {1e-4, 2.5e-4, 1e-3 / 3, 5e-5}) {
    std::string csv = kHeader;
    csv.reserve(300000 * 30);
    for (int k = 0; k < 300000; ++k) fmt::format_to(std::back_inserter(csv), "{},1,0.5,0,0,0\n", k * Ts);
    std::istringstream in(csv);
    const ExperimentLog log = read_log(in, "long.csv");
    EXPECT_EQ(log.size(), 300000u);
    EXPECT_NEAR(log.Ts, Ts, 1e-12 * Ts);
  }
}

// ---- The verdict on the model: its parts against known answers ----

TEST(Adequacy, ChiSquareQuantilesMatchTheTables) {
  EXPECT_NEAR(chi_square_quantile(0.95, 1), 3.8415, 1e-4);
  EXPECT_NEAR(chi_square_quantile(0.99, 1), 6.6349, 1e-4);
  EXPECT_NEAR(chi_square_quantile(0.5, 10), 9.3418, 1e-4);
  EXPECT_NEAR(chi_square_quantile(0.99, 20), 37.5662, 1e-4);
  EXPECT_NEAR(chi_square_quantile(0.999, 50), 86.6608, 1e-4);
}

TEST(Adequacy, NoiseFloorFromTheRawSignal) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  const int n = 30000;
  const double Ts = 1e-4;
  // White noise on a smooth signal (a few hertz, 20 000 times the noise's scale in amplitude).
  std::vector<double> y(n);
  for (int k = 0; k < n; ++k) y[k] = 400 * std::sin(2 * M_PI * 3 * k * Ts) + 0.02 * normal(rng);
  NoiseFloor f = noise_floor(y);
  EXPECT_NEAR(f.value, 0.02, 0.03 * 0.02) << f.method;
  EXPECT_NE(f.method.find("MAD of the second differences"), std::string::npos);
  // An encoder's angle moving several counts a sample: its rounding error, step / sqrt(12).
  const double step = 2 * M_PI / 16384;
  for (int k = 0; k < n; ++k) y[k] = std::floor((30.0 * k * Ts + 5 * std::sin(7.0 * k * Ts)) / step) * step;
  f = noise_floor(y);
  EXPECT_NEAR(f.value, step / std::sqrt(12.0), 0.05 * step / std::sqrt(12.0)) << f.method;
  EXPECT_NE(f.method.find("quantised"), std::string::npos);
  // ... and the same angle at 116 rad and faster (up to about 60 counts a sample), as another tool
  // prints it, to 9 significant digits (1e-6 rad): still on the lattice (issue 24: the smallest
  // change alone put changes of more than about 8 counts off it, and the floor fell back to a MAD
  // of second differences, 182 times too small where the motor stuck).
  for (int k = 0; k < n; ++k) {
    const double angle = std::floor((116.0 + 38.0 * (k * Ts) * (k * Ts) + 0.5 * std::sin(7.0 * k * Ts)) / step) * step;
    y[k] = std::stod(fmt::format("{:.9g}", angle));
  }
  f = noise_floor(y);
  EXPECT_NE(f.method.find("quantised"), std::string::npos) << f.method;
  EXPECT_NEAR(f.value, step / std::sqrt(12.0), 0.05 * step / std::sqrt(12.0)) << f.method;
  // ... or mostly at rest (most second differences zero): still the rounding error.
  for (int k = 0; k < n; ++k) y[k] = std::floor(0.01 * std::sin(2.0 * k * Ts) / step) * step;
  f = noise_floor(y);
  EXPECT_NEAR(f.value, step / std::sqrt(12.0), 1e-9 * step) << f.method;
  // Noise of 5 steps before the quantiser: the noise and the rounding together.
  for (int k = 0; k < n; ++k) y[k] = std::floor((std::sin(2.0 * k * Ts) + 5 * step * normal(rng)) / step) * step;
  f = noise_floor(y);
  const double both = std::sqrt(25 * step * step + step * step / 12);
  EXPECT_NEAR(f.value, both, 0.05 * both) << f.method;
}

TEST(Adequacy, LjungBoxAcceptsWhiteAndRefusesCorrelatedResiduals) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  const int n = 30000;
  int refused = 0;
  std::vector<double> e(n), ar(n), diff(n);
  for (int seed = 0; seed < 20; ++seed) {
    for (double& v : e) v = normal(rng);
    const Whiteness w = whiteness(e, 20, 0.01);
    ASSERT_EQ(w.autocorrelation.size(), 20u);
    EXPECT_NEAR(w.threshold, 37.5662, 1e-3);
    refused += !w.white;
    for (double rho : w.autocorrelation) EXPECT_LT(std::abs(rho), 5 / std::sqrt(n));
  }
  EXPECT_LE(refused, 2);  // 1 % significance: 0.2 of 20 expected; 3 or more has probability 1e-3
  ar[0] = e[0];
  for (int k = 1; k < n; ++k) ar[k] = 0.2 * ar[k - 1] + e[k];
  Whiteness w = whiteness(ar, 20, 0.01);
  EXPECT_FALSE(w.white);
  EXPECT_NEAR(w.autocorrelation[0], 0.2, 0.02);
  EXPECT_NEAR(w.autocorrelation[1], 0.04, 0.02);
  for (int k = 1; k < n; ++k) diff[k] = e[k] - e[k - 1];  // an encoder difference's error: -1/2 at lag 1
  w = whiteness(diff, 20, 0.01);
  EXPECT_FALSE(w.white);
  EXPECT_NEAR(w.autocorrelation[0], -0.5, 0.02);
}

TEST(Adequacy, AChannelIsInadequateOnlyWellAboveItsFloorAndNotWhite) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  const AdequacyRule rule;
  std::vector<double> white(20000), slow(20000);
  for (double& v : white) v = 3.0 * normal(rng);  // 3 x a floor of 1, white
  for (std::size_t k = 0; k < slow.size(); ++k) slow[k] = 3.0 * std::sin(0.01 * k);  // 3 x, a slow misfit
  const NoiseFloor floor{1.0, "given"};
  ChannelAdequacy a = assess_channel(floor, white, rule);
  EXPECT_NEAR(a.floor_ratio, 3.0, 0.1);
  EXPECT_NEAR(a.unexplained_fraction, 1 - 1 / 9.0, 0.02);
  EXPECT_TRUE(a.whiteness.white);
  EXPECT_TRUE(a.adequate);  // more noise than the floor says, but nothing left for a model to explain
  a = assess_channel(floor, slow, rule);
  EXPECT_FALSE(a.whiteness.white);
  EXPECT_FALSE(a.adequate);
  for (double& v : slow) v /= 2.5;  // 1.2 x: near the noise, correlated (an encoder's rounding)
  a = assess_channel(floor, slow, rule);
  EXPECT_FALSE(a.whiteness.white);
  EXPECT_TRUE(a.adequate);
}

TEST(IdentifyOptions, RefusesWhatCannotBeIdentified) {
  const PlantParams<double> nominal;
  IdentifyOptions o;
  o.free = parse_free_list("R,N", "--free", {}, true);
  EXPECT_THROW(o.validate(nominal), InputError);
  o.free = parse_free_list("R,Ds", "--free", {}, true);  // Ds nominal is 0: searched from 0 on a linear scale
  EXPECT_NO_THROW(o.validate(nominal));
  PlantParams<double> zero_L = nominal;  // L must be > 0: no scale starts it from 0
  zero_L.L = 0;
  o.free = parse_free_list("R,L", "--free", {}, true);
  try {
    o.validate(zero_L);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--free L: its nominal value is 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_free_list("R,Jx", "--free", {}, true), InputError);
  o.free = parse_free_list("R,L,KE,Jm,f,K,m1", "--fix", IdentifyOptions::default_free(), false);
  EXPECT_THROW(o.validate(nominal), InputError);  // nothing left free
  o = IdentifyOptions{};
  o.segment_samples = 5;
  EXPECT_THROW(o.validate(nominal), InputError);
}

TEST(Identify, JetJacobianOfTheResidualsMatchesFiniteDifferences) {
  // The experiment's plant and model with Coulomb and Stribeck friction, so that every friction
  // parameter acts (derivatives through the tanh and the exp, and RK4).
  const std::vector<std::string> friction{"plant.Tc=0.01", "plant.Tst=0.005", "nominal.Tc=0.01", "nominal.Tst=0.005"};
  const ExperimentLog log = log_of(experiment(friction));
  const Scenario sc = experiment(friction);
  IdentifyOptions o;
  std::array<double, kParamInfo.size()> z{};
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = 0.03 * std::sin(1.0 + i);  // off nominal, every parameter
  Eigen::Matrix<double, 5, 1> x0;
  const long begin = 4000, count = 300;
  x0 << log.theta[begin] / sc.nominal[0].N, 0.1, log.theta[begin], log.Omega[begin], log.I[begin];
  const SegmentJacobian j = segment_jacobian(log, sc.nominal[0], o, begin, count, z, x0);
  ASSERT_EQ(j.d_z.cols(), static_cast<long>(kParamInfo.size()));
  double worst = 0;
  for (int i = 0; i < static_cast<int>(kParamInfo.size()); ++i) {
    // Nominal 0: no effect; Kt follows KE by default.
    if (kParamInfo[i].name == "Ds" || kParamInfo[i].name == "b1" || kParamInfo[i].name == "Kt" || kParamInfo[i].has(kArmOnly)) continue;
    auto zp = z, zm = z;
    const double h = 1e-6;
    zp[i] += h;
    zm[i] -= h;
    const Eigen::VectorXd fd = (segment_jacobian(log, sc.nominal[0], o, begin, count, zp, x0).residuals -
                                segment_jacobian(log, sc.nominal[0], o, begin, count, zm, x0).residuals) / (2 * h);
    const double scale = std::max(1.0, j.d_z.col(i).cwiseAbs().maxCoeff());
    worst = std::max(worst, (fd - j.d_z.col(i)).cwiseAbs().maxCoeff() / scale);
    // omega_c acts only while |Omega| is within a few omega_c of 0, which this segment never is.
    if (kParamInfo[i].name != "omega_c") {
      EXPECT_GT(j.d_z.col(i).norm(), 0.0) << kParamInfo[i].name;
    }
  }
  EXPECT_LT(worst, 1e-5);
  for (int i = 0; i < 5; ++i) {
    auto xp = x0, xm = x0;
    const double h = 1e-6 * std::max(1.0, std::abs(x0[i]));
    xp[i] += h;
    xm[i] -= h;
    const Eigen::VectorXd fd = (segment_jacobian(log, sc.nominal[0], o, begin, count, z, xp).residuals -
                                segment_jacobian(log, sc.nominal[0], o, begin, count, z, xm).residuals) / (2 * h);
    const double scale = std::max(1.0, j.d_x0.col(i).cwiseAbs().maxCoeff());
    EXPECT_LT((fd - j.d_x0.col(i)).cwiseAbs().maxCoeff() / scale, 1e-5) << "state " << i;
  }
}

void expect_within(const IdentifyResult& r, const PlantParams<double>& truth, double rel) {
  for (int i : r.free_index) {
    const double t = truth.*kParamInfo[i].member;
    EXPECT_NEAR(r.parameters[i].value, t, rel * t) << kParamInfo[i].name;
    EXPECT_TRUE(r.parameters[i].determined) << kParamInfo[i].name;
  }
}

// Issue 24: an interrupted fit (Ctrl-C) is not assessed: its residuals are those of a cut-short fit,
// so no "NOT ADEQUATE" and no advice to add friction; identified.json's "adequate" is null.
TEST(Identify, AnInterruptedFitIsNotAssessed) {
  const Scenario sc = experiment();
  IdentifyOptions o;
  int polls = 0;
  o.should_stop = [&polls] { return ++polls > 3; };
  const ExperimentLog log = log_of(sc);
  const IdentifyResult r = identify(log, sc.nominal[0], o);
  EXPECT_TRUE(r.interrupted);
  EXPECT_TRUE(r.inadequacy.empty()) << ::testing::PrintToString(r.inadequacy);
  const std::string summary = report::identification_summary(r);
  EXPECT_NE(summary.find("model: not assessed: the fit was interrupted"), std::string::npos) << summary;
  EXPECT_EQ(summary.find("NOT ADEQUATE"), std::string::npos) << summary;
  const nlohmann::ordered_json j = report::identified_json(log, o, r, {}, nlohmann::ordered_json::object());
  EXPECT_TRUE(j["adequate"].is_null());
  EXPECT_TRUE(j["standard_errors_honest"].is_null());
  for (const auto& [name, channel] : j["fit"].items()) EXPECT_TRUE(channel["adequacy"]["adequate"].is_null()) << name;
  EXPECT_EQ(summary.find("NOT EXPLAINED"), std::string::npos) << summary;
  EXPECT_EQ(report::identification_table(r, std::optional<PlantParams<double>>{}, false).find("not honest"), std::string::npos);
  // A fit that runs to its end has its verdict: Identify.CleanLogGivesEveryFreeParameterWithinOnePercent
  // and the CLI's identify tests (a full fit here is a minute under the sanitizers).
}

TEST(Identify, CleanLogGivesEveryFreeParameterWithinOnePercent) {
  const Scenario sc = experiment(kClean);
  // The true plant is 20-40 % off the nominal the search starts from.
  for (int i : {0, 1, 2, 3, 8, 10, 11}) {
    const double ratio = sc.plant[0].*kParamInfo[i].member / (sc.nominal[0].*kParamInfo[i].member);
    EXPECT_GE(std::abs(ratio - 1), 0.199) << kParamInfo[i].name;
  }
  for (bool with_q : {true, false}) {
    const IdentifyResult r = identify(log_of(sc, with_q), sc.nominal[0], IdentifyOptions{});
    EXPECT_TRUE(r.solver.converged) << r.solver.message;
    expect_within(r, sc.plant[0], 0.01);
    EXPECT_NEAR(r.identified.Kt, sc.plant[0].Kt, 0.01 * sc.plant[0].Kt);  // Kt = KE
    for (const ChannelFit& c : r.fit) EXPECT_LT(c.nrmse, 1e-6) << c.name;
    EXPECT_TRUE(r.adequate) << ::testing::PrintToString(r.inadequacy);  // residuals far below any floor
  }
}

TEST(Identify, ConvergesFromTheNominalValuesWithoutTheEquationErrorStart) {
  const Scenario sc = experiment(kClean);
  IdentifyOptions o;
  o.equation_error_start = false;
  const IdentifyResult r = identify(log_of(sc), sc.nominal[0], o);
  EXPECT_TRUE(r.solver.converged) << r.solver.message;
  expect_within(r, sc.plant[0], 0.01);
}

TEST(Identify, EquationErrorAloneGetsTheWindingWithinTwoPercentOnACleanLog) {
  const Scenario sc = experiment(kClean);
  const EquationErrorEstimate ee = equation_error(log_of(sc), sc.nominal[0], IdentifyOptions{});
  EXPECT_NEAR(ee.params.R, sc.plant[0].R, 0.02 * sc.plant[0].R);
  EXPECT_NEAR(ee.params.L, sc.plant[0].L, 0.02 * sc.plant[0].L);
  EXPECT_NEAR(ee.params.KE, sc.plant[0].KE, 0.02 * sc.plant[0].KE);
  EXPECT_NEAR(ee.params.K, sc.plant[0].K, 0.05 * sc.plant[0].K);
}

TEST(Identify, NoisyQuantisedLogsGiveHonestStandardErrorsOverSeeds) {
  // Each free parameter within three of its standard errors, seed by seed; and over all of
  // them the normalised errors have an RMS near 1 (not far above: dishonest, not far below:
  // needlessly pessimistic).
  double sum2 = 0;
  int count = 0;
  for (int seed : {1, 2, 3, 4}) {
    const Scenario sc = experiment({fmt::format("sensors.seed={}", seed), fmt::format("experiment.seed={}", seed)});
    const IdentifyResult r = identify(log_of(sc), sc.nominal[0], IdentifyOptions{});
    EXPECT_TRUE(r.solver.converged) << r.solver.message;
    for (int i : r.free_index) {
      const ParameterEstimate& e = r.parameters[i];
      const double t = sc.plant[0].*kParamInfo[i].member;
      ASSERT_TRUE(e.determined && e.std_error > 0) << kParamInfo[i].name;
      const double normalised = (e.value - t) / e.std_error;
      EXPECT_LT(std::abs(normalised), 3.0) << kParamInfo[i].name << " seed " << seed;
      EXPECT_LT(std::abs(e.value - t), 0.01 * t) << kParamInfo[i].name;
      sum2 += normalised * normalised;
      ++count;
    }
    // The link encoder truncates: its mean error, half a count, is found as an offset. (The
    // motor encoder's offset trades against the link's through gravity only: a nuisance, not
    // checked.)
    EXPECT_NEAR(r.q_offset, -M_PI / sc.sensors.link_counts, 0.2 * M_PI / sc.sensors.link_counts);
    EXPECT_TRUE(r.adequate) << "seed " << seed << ::testing::PrintToString(r.inadequacy);
  }
  const double rms = std::sqrt(sum2 / count);
  EXPECT_GT(rms, 0.3);
  EXPECT_LT(rms, 1.6);
}

TEST(Identify, TheScalingOfEtaKJ1AndM1IsReportedUnidentifiable) {
  // Scaling eta, K, J1 and m1 together leaves every logged signal unchanged.
  const Scenario sc = experiment();
  IdentifyOptions o;
  o.free = parse_free_list("eta,J1", "--free", IdentifyOptions::default_free(), true);
  const IdentifyResult r = identify(log_of(sc), sc.nominal[0], o);
  bool named = false;
  for (const std::string& w : r.warnings)
    named = named || (w.find("not identifiable") != std::string::npos && w.find("log eta") != std::string::npos &&
                      w.find("log K") != std::string::npos && w.find("log J1") != std::string::npos &&
                      w.find("log m1") != std::string::npos);
  EXPECT_TRUE(named);
  for (const char* name : {"eta", "K", "J1", "m1"}) {
    EXPECT_FALSE(r.parameters[param_index(name)].determined) << name;
    EXPECT_TRUE(std::isnan(r.parameters[param_index(name)].std_error)) << name;
  }
  for (const char* name : {"R", "L", "KE"}) {  // the winding is still well determined
    const ParameterEstimate& e = r.parameters[param_index(name)];
    EXPECT_TRUE(e.determined) << name;
    EXPECT_LT(e.std_error, 0.01 * e.value) << name;
  }
}

TEST(Identify, AConstantLogIsReportedNotCrashed) {
  std::string csv = kHeader;
  for (int k = 0; k < 1000; ++k) csv += fmt::format("{},0,0,0,0,0\n", k * 1e-4);
  std::istringstream in(csv);
  const ExperimentLog log = read_log(in, "zero.csv");
  const IdentifyResult r = identify(log, PlantParams<double>{}, IdentifyOptions{});
  EXPECT_FALSE(r.warnings.empty());
  for (int i : r.free_index) {
    EXPECT_TRUE(std::isfinite(r.parameters[i].value)) << kParamInfo[i].name;
    EXPECT_FALSE(r.parameters[i].determined && r.parameters[i].std_error < 0.5 * r.parameters[i].value)
        << kParamInfo[i].name << ": a zero log cannot determine it";
  }
}

TEST(Identify, HuberLossResistsOutliers) {
  const Scenario sc = experiment();
  const SimResult run = simulate(sc, {1, true});
  std::istringstream in(report::experiment_csv(run));
  ExperimentLog log = read_log(in, "experiment.csv");
  for (std::size_t k = 37; k < log.size(); k += 50) log.I[k] += 2.0;  // 2 % of samples, 100 sigma, one-sided
  IdentifyOptions plain, huber;
  huber.loss = Loss::Huber;
  const IdentifyResult a = identify(log, sc.nominal[0], plain), b = identify(log, sc.nominal[0], huber);
  double err_plain = 0, err_huber = 0;
  for (int i : a.free_index) {
    const double t = sc.plant[0].*kParamInfo[i].member;
    err_plain = std::max(err_plain, std::abs(a.parameters[i].value / t - 1));
    err_huber = std::max(err_huber, std::abs(b.parameters[i].value / t - 1));
  }
  EXPECT_LT(err_huber, 0.5 * err_plain) << "plain " << err_plain << ", huber " << err_huber;
  EXPECT_LT(err_huber, 0.01);
}

// ---- The verdict on the model (issue 10): no false alarm, and each fault flagged ----

// Whether the model is judged adequate, and the channels judged not explained.
std::vector<std::string> unexplained(const IdentifyResult& r) {
  std::vector<std::string> out;
  for (const ChannelFit& c : r.fit)
    if (!c.adequacy.adequate) out.push_back(c.name);
  return out;
}

TEST(Identify, EachFaultLogIsFlaggedNamingTheChannel) {
  // One experiment (configs/experiment.toml: noise, quantised encoders), read as written, then
  // with one fault each, fitted with the default free set. Each fault is something the fit
  // model cannot represent: a current sensor with an offset and a gain error, a current column
  // two samples late, a 10 kHz loop logged at 1 kHz (every 10th row: V is not held between rows).
  const Scenario sc = experiment();
  const SimResult run = simulate(sc, {1, true});
  const std::string csv = report::experiment_csv(run);
  const auto read_csv = [](const std::string& text) {
    std::istringstream in(text);
    return read_log(in, "experiment.csv");
  };
  const ExperimentLog clean = read_csv(csv);
  const IdentifyResult ok = identify(clean, sc.nominal[0], IdentifyOptions{});
  EXPECT_TRUE(ok.adequate) << ::testing::PrintToString(ok.inadequacy);
  EXPECT_TRUE(ok.standard_errors_honest);
  EXPECT_NE(report::identification_summary(ok).find("model: adequate"), std::string::npos);
  EXPECT_EQ(report::identification_table(ok, std::nullopt, false).find("not honest"), std::string::npos);

  ExperimentLog offset = clean, delayed = clean;
  for (double& I : offset.I) I = 1.02 * I + 0.05;
  for (std::size_t k = 0; k < delayed.size(); ++k) delayed.I[k] = clean.I[k >= 2 ? k - 2 : 0];
  std::string every_10th;
  std::istringstream lines(csv);
  std::string line;
  for (long k = -1; std::getline(lines, line); ++k)
    if (k < 0 || k % 10 == 0) every_10th += line + "\n";
  const ExperimentLog decimated = read_csv(every_10th);
  ASSERT_NEAR(decimated.Ts, 10 * sc.simulation.Ts, 1e-12);

  const std::vector<std::pair<const ExperimentLog*, std::vector<std::string>>> faults{
      {&offset, {"I"}}, {&delayed, {"I"}}, {&decimated, {"Omega", "theta", "q"}}};
  for (const auto& [log, channels] : faults) {
    const IdentifyResult r = identify(*log, sc.nominal[0], IdentifyOptions{});
    EXPECT_FALSE(r.adequate) << channels[0];
    EXPECT_FALSE(r.standard_errors_honest);
    EXPECT_EQ(unexplained(r), channels);
    for (const ChannelFit& c : r.fit) {
      if (c.adequacy.adequate) continue;
      EXPECT_GT(c.adequacy.floor_ratio, r.adequacy_rule.max_floor_ratio) << c.name;
      EXPECT_GT(c.adequacy.unexplained_fraction, 0.5) << c.name;
      EXPECT_FALSE(c.adequacy.whiteness.white) << c.name;
    }
    const std::string summary = report::identification_summary(r);
    EXPECT_NE(summary.find("model: NOT ADEQUATE"), std::string::npos) << summary;
    EXPECT_NE(summary.find("channel " + channels[0] + ": the residual RMS"), std::string::npos) << summary;
    EXPECT_NE(summary.find("try: log at the control rate"), std::string::npos) << summary;
    EXPECT_NE(report::identification_table(r, std::nullopt, false).find("* not honest"), std::string::npos);
  }
}

TEST(Identify, CleanLogsStayAdequateOverSeedsAndIntegrators) {
  // No false alarm: the logs the model explains (noise, quantised encoders, a speed from encoder
  // differences, a plant integrated more finely than the fit's RK4 at the log's step, or by
  // CVODE, with or without q) are adequate, seed by seed.
  const std::vector<std::vector<std::string>> cases{
      {"sensors.seed=1", "experiment.seed=1"},
      {"sensors.seed=2", "experiment.seed=2"},
      {"sensors.seed=3", "experiment.seed=3", "experiment.log_q=false"},
      {"sensors.seed=4", "experiment.seed=4", "sensors.speed=encoder_difference"},
      {"sensors.seed=5", "experiment.seed=5", "simulation.n_sub=8"},
      {"sensors.seed=6", "experiment.seed=6", "simulation.integrator=cvode"}};
  for (const auto& sets : cases) {
    const Scenario sc = experiment(sets);
    const IdentifyResult r = identify(log_of(sc, sc.experiment.log_q), sc.nominal[0], IdentifyOptions{});
    EXPECT_TRUE(r.adequate) << ::testing::PrintToString(sets) << ::testing::PrintToString(r.inadequacy);
    for (const ChannelFit& c : r.fit) EXPECT_LT(c.adequacy.floor_ratio, 1.2) << c.name << " " << ::testing::PrintToString(sets);
  }
}

// The round trip of the issue: tuning on the identified model lands closer to the true-plant
// optimum than tuning on the wrong datasheet does.
TEST(Identify, TuningOnTheIdentifiedModelBeatsTuningOnTheDatasheet) {
  const Scenario truth = experiment();
  const IdentifyResult r = identify(log_of(truth), truth.nominal[0], IdentifyOptions{});
  auto tuned_cost_on_truth = [&](const PlantParams<double>& design) {
    Config design_config;  // the paper's move, designed with plant = nominal = `design`
    design_config.scenario.plant[0] = design_config.scenario.nominal[0] = design;
    const tuning::Problem design_problem(design_config, kind_of<CascadePi>(), false);
    const tuning::TuneResult t = tuning::tune(design_problem);
    Config check = design_config;  // the same controller on the true plant
    check.scenario.plant[0] = truth.plant[0];
    return tuning::Problem(check, kind_of<CascadePi>(), false).assess(t.gains).cost;
  };
  const double optimum = tuned_cost_on_truth(truth.plant[0]);
  const double datasheet = tuned_cost_on_truth(truth.nominal[0]);
  const double identified = tuned_cost_on_truth(r.identified);
  EXPECT_LT(std::abs(identified - optimum), 0.25 * std::abs(datasheet - optimum))
      << "optimum " << optimum << ", datasheet " << datasheet << ", identified " << identified;
}

}  // namespace
}  // namespace fjtune::identification

namespace fjtune::identification {
namespace {

// docs/model.md section 9's extensions, freed: each fault log (made by simulate with n_sub = 8, so
// not by the fit's own RK4 at the log's step) is flagged with the default free set and, once its
// term is free, adequate again, with every parameter within 2 % (5 % for K and m1) and within
// three standard errors of the truth.
void expect_recovered(const IdentifyResult& r, const PlantParams<double>& truth, const std::string& what) {
  EXPECT_TRUE(r.solver.converged) << what << ": " << r.solver.message;
  EXPECT_TRUE(r.adequate) << what << ": " << ::testing::PrintToString(r.inadequacy);
  for (int i : r.free_index) {
    const std::string name(kParamInfo[static_cast<std::size_t>(i)].name);
    const double t = truth.*kParamInfo[static_cast<std::size_t>(i)].member, v = r.parameters[static_cast<std::size_t>(i)].value;
    const double se = r.parameters[static_cast<std::size_t>(i)].std_error;
    ASSERT_TRUE(std::isfinite(se)) << what << ": " << name;
    const double tolerance = name == "K" || name == "m1" ? 0.05 : name == "Tc" || name == "Tst" ? 0.10 : 0.02;
    EXPECT_NEAR(v, t, tolerance * std::abs(t)) << what << ": " << name;
    EXPECT_LT(std::abs(v - t), 3 * se) << what << ": " << name << " " << v << " +- " << se << " (true " << t << ")";
  }
}

const std::vector<std::string> kFine{"simulation.n_sub=8"};
std::vector<std::string> plus(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
IdentifyOptions freeing(const std::string& names) {
  IdentifyOptions o;
  const std::string plant = take_current_sensor_terms(names, o.current);
  o.free = parse_free_list(plant, "--free", {}, true);
  return o;
}
const std::string kDefaultFree = "R,L,KE,Jm,f,K,m1";

TEST(IdentifyExtensions, CoulombAndStribeckFrictionIsFlaggedThenRecoveredFromZero) {
  const Scenario sc = experiment(plus(kFine, {"plant.Tc=0.01", "plant.Tst=0.005"}));
  ASSERT_EQ(sc.nominal[0].Tc, 0.0);
  const ExperimentLog log = log_of(sc);
  const IdentifyResult plain = identify(log, sc.nominal[0], IdentifyOptions{});
  EXPECT_FALSE(plain.adequate) << "Coulomb friction the model lacks must not pass";
  const IdentifyResult r = identify(log, sc.nominal[0], freeing(kDefaultFree + ",Tc,Tst"));
  expect_recovered(r, sc.plant[0], "friction");
}

TEST(IdentifyExtensions, CurrentSensorOffsetAndGainAreFlaggedThenRecovered) {
  const Scenario sc = experiment(plus(kFine, {"sensors.current_offset=0.05", "sensors.current_gain=1.02"}));
  const ExperimentLog log = log_of(sc);
  EXPECT_FALSE(identify(log, sc.nominal[0], IdentifyOptions{}).adequate);
  const IdentifyResult r = identify(log, sc.nominal[0], freeing(kDefaultFree + ",current_offset,current_gain"));
  expect_recovered(r, sc.plant[0], "current sensor");
  const CurrentSensorEstimate& c = r.current_sensor;
  ASSERT_TRUE(c.fitted && c.offset_free && c.gain_free);
  EXPECT_NEAR(c.offset, 0.05, 0.02 * 0.05);
  EXPECT_NEAR(c.gain, 1.02, 0.02 * 1.02);
  EXPECT_LT(std::abs(c.offset - 0.05), 3 * c.offset_std_error) << c.offset << " +- " << c.offset_std_error;
  EXPECT_LT(std::abs(c.gain - 1.02), 3 * c.gain_std_error) << c.gain << " +- " << c.gain_std_error;
}

TEST(IdentifyExtensions, TheCurrentSensorsDelayIsFoundExactly) {
  const Scenario sc = experiment(plus(kFine, {"sensors.current_delay=2"}));
  const ExperimentLog log = log_of(sc);
  EXPECT_FALSE(identify(log, sc.nominal[0], IdentifyOptions{}).adequate);
  const IdentifyResult r = identify(log, sc.nominal[0], freeing(kDefaultFree + ",current_delay"));
  EXPECT_EQ(r.current_sensor.delay, 2) << ::testing::PrintToString(r.current_sensor.delay_costs);
  ASSERT_EQ(r.current_sensor.delay_costs.size(), 6u);
  expect_recovered(r, sc.plant[0], "delay");
}

TEST(IdentifyOptions, CurrentSensorTermsAreNamedInTheFreeListAndRefusedOnAnArm) {
  CurrentSensorFit fit;
  EXPECT_EQ(take_current_sensor_terms("R, current_offset,L,current_delay", fit), "R,L");
  EXPECT_TRUE(fit.offset && fit.search_delay && !fit.gain);
  IdentifyOptions o = freeing("current_gain");  // the sensor alone is something to identify
  EXPECT_NO_THROW(o.validate(PlantParams<double>{}));
  o.current.delay = SensorOptions::kMaxCurrentDelay + 1;
  EXPECT_THROW(o.validate(PlantParams<double>{}), InputError);
  IdentifyOptions arm = freeing("R,current_offset");
  try {
    arm.validate(std::vector<PlantParams<double>>(2));
    ADD_FAILURE() << "an arm's current sensor terms were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("single joint"), std::string::npos) << e.what();
  }
  // A parameter that may be 0 is freed from 0; one that must be > 0 is not.
  EXPECT_NO_THROW(freeing("Tc,Ds").validate(PlantParams<double>{}));
  PlantParams<double> zero_R;
  zero_R.R = 0;
  EXPECT_THROW(freeing("R").validate(zero_R), InputError);
}

}  // namespace
}  // namespace fjtune::identification
