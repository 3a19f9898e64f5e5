// Identification's input, validation and scale (issue 10): logs from other tools (--columns:
// names and units), several logs in one fit, validation on held-out logs, long logs fit on
// windows. The logs are simulate --experiment's (configs/experiment.toml: the true plant 20-40 %
// off the nominal set), shortened where the point allows.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune::identification {
namespace {

const std::string kExperiment = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";
constexpr double kPi = std::numbers::pi;

Scenario experiment(const std::vector<std::string>& sets = {}) { return load_scenario(kExperiment, sets); }

std::string csv_of(const Scenario& sc) {
  const SimResult r = simulate(sc, {1, true});
  EXPECT_EQ(r.status, RunStatus::Ok);
  return report::experiment_csv(r, true);
}

ExperimentLog read(const std::string& csv, const std::string& name = "experiment.csv", const ColumnMap& map = {}) {
  std::istringstream in(csv);
  return read_log(in, name, map);
}

std::string message_of(const std::string& csv, const ColumnMap& map) {
  try {
    read(csv, "log.csv", map);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
std::string parse_message(const std::string& text, double counts_per_rev = 0.0) {
  try {
    parse_columns(text, counts_per_rev);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The same log as another tool would write it: columns renamed and reordered, time in ms,
// current in mA, the motor angle in degrees, the speed in rpm, the link angle in encoder counts.
constexpr double kLinkCounts = 131072;
std::string as_another_tool(const std::string& csv) {
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,V,I,theta,Omega,q");
  std::string out = "speed_rpm,time_ms,pos_deg,iq_mA,u_volts,link_counts,note\n";
  while (std::getline(in, line)) {
    double t, V, I, theta, Omega, q;
    EXPECT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &t, &V, &I, &theta, &Omega, &q), 6);
    out += fmt::format("{},{},{},{},{},{},x\n", Omega * 60 / (2 * kPi), t * 1e3, theta * 180 / kPi, I * 1e3, V,
                       q * kLinkCounts / (2 * kPi));
  }
  return out;
}
const std::string kMapping = "t=time_ms:ms,V=u_volts,I=iq_mA:mA,theta=pos_deg:deg,Omega=speed_rpm:rpm,q=link_counts:counts";

TEST(LogColumns, UnitsHaveTheirFactorsToSI) {
  const ColumnMap m = parse_columns("t=a:ms,V=b:mV,I=c:mA,theta=d:deg,Omega=e:rpm,q=f:counts/4096", 0.0);
  ASSERT_EQ(m.columns.size(), 6u);
  const std::vector<double> factors{1e-3, 1e-3, 1e-3, kPi / 180, 2 * kPi / 60, 2 * kPi / 4096};
  for (std::size_t i = 0; i < factors.size(); ++i) EXPECT_DOUBLE_EQ(m.columns[i].factor, factors[i]) << m.columns[i].name;
  EXPECT_EQ(m.columns[3].column, "d");
  EXPECT_EQ(m.columns[3].unit, "deg");
  // A bare :counts takes --counts-per-rev; no unit is SI; an arm's names carry their joint.
  EXPECT_DOUBLE_EQ(parse_columns("theta=enc:counts", 16384).columns[0].factor, 2 * kPi / 16384);
  EXPECT_EQ(parse_columns("I=iq", 0).columns[0].factor, 1.0);
  EXPECT_DOUBLE_EQ(parse_columns("Omega_2=w2:rev/s", 0).columns[0].factor, 2 * kPi);
}

TEST(LogColumns, BadMappingsAreRefusedWithTheRule) {
  EXPECT_NE(parse_message("Iq=iq").find("'Iq' is not one of fjtune's columns"), std::string::npos) << parse_message("Iq=iq");
  EXPECT_NE(parse_message("I=iq:deg").find("unit 'deg' is of another kind; I is a current: use one of A, mA"),
            std::string::npos) << parse_message("I=iq:deg");
  EXPECT_NE(parse_message("Omega=w:furlongs").find("unit 'furlongs' is unknown"), std::string::npos);
  EXPECT_NE(parse_message("q=enc:counts").find("'counts' needs the counts per revolution"), std::string::npos);
  EXPECT_NE(parse_message("q=enc:counts/zero").find("must be a number > 0"), std::string::npos);
  EXPECT_NE(parse_message("I=a,I=b").find("'I' is mapped twice"), std::string::npos);
  EXPECT_NE(parse_message("I=a,V=a").find("the file's column 'a' is already read as I"), std::string::npos);
  EXPECT_NE(parse_message("I").find("expected NAME=COLUMN[:UNIT]"), std::string::npos);
  EXPECT_EQ(parse_message("I=a").size(), 0u);
  // Against the file: a mapped column the header lacks names the file, its line and the column.
  std::string csv = "t,V,current,theta,Omega\n";
  for (int k = 0; k < 300; ++k) csv += fmt::format("{},1,{},0,0\n", k * 1e-4, k == 150 ? "abc" : "5");
  EXPECT_EQ(message_of(csv, parse_columns("I=iq:mA", 0)).rfind("log.csv:1: --columns I=iq: the header has no column 'iq' "
                                                                "(found: t, V, current, theta, Omega)", 0),
            0u)
      << message_of(csv, parse_columns("I=iq:mA", 0));
  // A bad number names the file's column and fjtune's.
  EXPECT_EQ(message_of(csv, parse_columns("I=current:mA", 0)), "log.csv:152: column 'current' (I): 'abc' is not a number");
  // Mapped away, fjtune's own name is an extra column: the log then lacks I.
  EXPECT_NE(message_of("t,V,I,theta,Omega,x\n" + std::string("0,1,2,3,4,5\n"), parse_columns("I=iq", 0))
                .find("the header has no column 'iq'"), std::string::npos);
}

TEST(LogColumns, ALogOfAnotherToolIdentifiesToTheSameParameters) {
  const Scenario sc = experiment();
  const std::string csv = csv_of(sc);
  const ExperimentLog original = read(csv);
  const ExperimentLog other = read(as_another_tool(csv), "other.csv", parse_columns(kMapping, kLinkCounts));
  ASSERT_EQ(other.size(), original.size());
  EXPECT_NEAR(other.Ts, original.Ts, 1e-15);
  for (std::size_t k = 0; k < original.size(); k += 97) {
    EXPECT_NEAR(other.I[k], original.I[k], 1e-14 * std::max(1.0, std::abs(original.I[k])));
    EXPECT_NEAR(other.theta[k], original.theta[k], 1e-14 * std::max(1.0, std::abs(original.theta[k])));
    EXPECT_NEAR(other.Omega[k], original.Omega[k], 1e-13 * std::max(1.0, std::abs(original.Omega[k])));
    EXPECT_NEAR(other.q[k], original.q[k], 1e-14 * std::max(1.0, std::abs(original.q[k])));
    EXPECT_EQ(other.V[k], original.V[k]);
  }
  EXPECT_EQ(other.columns.size(), 6u);
  const IdentifyResult a = identify(original, sc.nominal[0], IdentifyOptions{});
  const IdentifyResult b = identify(other, sc.nominal[0], IdentifyOptions{});
  ASSERT_TRUE(a.solver.converged && b.solver.converged);
  for (int i : a.free_index) {
    const ParameterEstimate &x = a.parameters[static_cast<std::size_t>(i)], &y = b.parameters[static_cast<std::size_t>(i)];
    EXPECT_NEAR(y.value, x.value, 1e-9 * std::abs(x.value)) << parameter_name(static_cast<std::size_t>(i), 1);
    EXPECT_NEAR(y.std_error, x.std_error, 1e-6 * x.std_error) << parameter_name(static_cast<std::size_t>(i), 1);
    // And both are the truth within 1 %.
    EXPECT_NEAR(x.value, sc.plant[0].*kParamInfo[static_cast<std::size_t>(i)].member,
                0.01 * sc.plant[0].*kParamInfo[static_cast<std::size_t>(i)].member);
  }
}

TEST(IdentifyLogs, TwoLogsOfOnePlantGiveSmallerStandardErrorsThanEither) {
  // The same plant, different excitation (PRBS seed and amplitude) and sensor noise.
  const Scenario a_sc = experiment();
  const Scenario b_sc = experiment({"experiment.seed=2", "sensors.seed=2", "experiment.prbs_amplitude=0.8"});
  const ExperimentLog a = read(csv_of(a_sc), "a.csv"), b = read(csv_of(b_sc), "b.csv");
  const IdentifyOptions options;
  const IdentifyResult ra = identify(a, a_sc.nominal[0], options), rb = identify(b, a_sc.nominal[0], options);
  const IdentifyResult both = identify(std::vector<const ExperimentLog*>{&a, &b}, {a_sc.nominal[0]}, options);
  ASSERT_TRUE(both.solver.converged) << both.solver.message;
  ASSERT_EQ(both.logs.size(), 2u);
  EXPECT_EQ(both.logs[1].source, "b.csv");
  EXPECT_EQ(both.fit.size(), 8u);  // I, Omega, theta, q of each log
  EXPECT_EQ(both.fit[4].log, 1);
  EXPECT_EQ(both.solver.segments, ra.solver.segments + rb.solver.segments);
  EXPECT_TRUE(both.adequate) << ::testing::PrintToString(both.inadequacy);
  for (int i : both.free_index) {
    const std::size_t at = static_cast<std::size_t>(i);
    const std::string name = parameter_name(at, 1);
    const double truth = a_sc.plant[0].*kParamInfo[at].member, se = both.parameters[at].std_error;
    EXPECT_LT(se, ra.parameters[at].std_error) << name;
    EXPECT_LT(se, rb.parameters[at].std_error) << name;
    EXPECT_NEAR(both.parameters[at].value, truth, 0.01 * truth) << name;
    EXPECT_LT(std::abs(both.parameters[at].value - truth), 4 * se) << name;
  }
  // Each log keeps its own encoder offsets and noise levels.
  EXPECT_NE(both.logs[0].theta_offsets[0], both.logs[1].theta_offsets[0]);
  EXPECT_NE(both.fit[0].noise_std, both.fit[4].noise_std);
}

TEST(IdentifyLogs, FitPercentIsTheMatlabFormula) {
  const std::vector<double> y{0, 1, 2, 3};
  EXPECT_DOUBLE_EQ(fit_percent(y, y), 100.0);
  EXPECT_DOUBLE_EQ(fit_percent(y, {1.5, 1.5, 1.5, 1.5}), 0.0);  // the mean explains nothing
  // An error of norm 1 against a spread of norm sqrt(5): 100 (1 - 1 / sqrt 5).
  EXPECT_DOUBLE_EQ(fit_percent(y, {0, 1, 2, 4}), 100.0 * (1.0 - 1.0 / std::sqrt(5.0)));
}

TEST(IdentifyLogs, AHeldOutLogValidatesAndAnotherPlantDoesNot) {
  const Scenario sc = experiment();
  const IdentifyResult r = identify(read(csv_of(sc)), sc.nominal[0], IdentifyOptions{});
  ASSERT_TRUE(r.solver.converged);
  // Held out: the same plant, another excitation and noise; then a plant with K 30 % lower.
  const ExperimentLog same = read(csv_of(experiment({"experiment.seed=4", "sensors.seed=4"})), "same.csv");
  const ExperimentLog other = read(csv_of(experiment({"experiment.seed=4", "sensors.seed=4", "plant.K=26.25"})), "other.csv");
  const Validation vs = validate_model(same, r.identified_joints, IdentifyOptions{});
  const Validation vo = validate_model(other, r.identified_joints, IdentifyOptions{});
  ASSERT_TRUE(vs.finite && vo.finite);
  ASSERT_EQ(vs.channels.size(), 4u);
  EXPECT_EQ(vs.I_sim.size(), same.size());
  for (std::size_t c = 0; c < vs.channels.size(); ++c) {
    EXPECT_GT(vs.channels[c].fit_percent, 95.0) << vs.channels[c].name;
    EXPECT_NEAR(vs.channels[c].fit_percent,
                fit_percent(c == 0 ? same.I : c == 1 ? same.Omega : c == 2 ? same.theta : same.q,
                            c == 0 ? vs.I_sim : c == 1 ? vs.Omega_sim : c == 2 ? vs.theta_sim : vs.q_sim), 1e-9);
    EXPECT_GT(vo.channels[c].nrmse, vs.channels[c].nrmse) << vs.channels[c].name;
  }
  // The link angle shows the wrong spring most: its error several times the held-out log's.
  EXPECT_GT(vo.channels[3].nrmse, 10 * vs.channels[3].nrmse);
  EXPECT_LT(vo.channels[3].fit_percent, vs.channels[3].fit_percent - 2.0);
}

TEST(IdentifyLogs, ALongLogIsFitOnWindowsSpreadOverIt) {
  const Scenario sc = experiment();
  const ExperimentLog log = read(csv_of(sc));
  IdentifyOptions options;
  options.max_samples = 10000;
  options.windows = 4;
  const IdentifyResult r = identify(log, sc.nominal[0], options);
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  ASSERT_EQ(r.logs.size(), 1u);
  const IdentifyResult::FittedLog& f = r.logs[0];
  EXPECT_TRUE(f.windowed());
  ASSERT_EQ(f.window_begin.size(), 4u);
  const long n = static_cast<long>(log.size());
  EXPECT_EQ(f.window_begin.front(), 0);
  EXPECT_EQ(f.window_begin.back() + f.window_count.back(), n);  // the last window ends at the last row
  for (std::size_t w = 0; w < 4; ++w) EXPECT_EQ(f.window_count[w], 2500);
  EXPECT_EQ(r.I_sim.size(), 10000u);
  EXPECT_EQ(r.solver.segments, 4 * 5);  // 2,500 samples = five segments of 500, untied across windows
  for (int i : r.free_index) {
    const double truth = sc.plant[0].*kParamInfo[static_cast<std::size_t>(i)].member;
    EXPECT_NEAR(r.parameters[static_cast<std::size_t>(i)].value, truth, 0.01 * truth) << parameter_name(static_cast<std::size_t>(i), 1);
  }
  EXPECT_TRUE(r.adequate) << ::testing::PrintToString(r.inadequacy);
  // A log shorter than max_samples is fit whole, as before.
  options.max_samples = 200000;
  EXPECT_FALSE(identify(log, sc.nominal[0], options).logs[0].windowed());
  // Windows must hold a segment each.
  options.max_samples = 1000;
  EXPECT_THROW(options.validate(sc.nominal[0]), InputError);
}

}  // namespace
}  // namespace fjtune::identification
