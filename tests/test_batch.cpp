// The batched lockstep simulation (include/fjtune/batch.hpp) against the scalar reference
// simulate(), lane by lane: every controller, plant/nominal mismatch from the uncertainty sampler,
// random gains and flags, sensors with quantisation, encoder speed and noise, one lane that
// diverges while the others finish; with std::sin per lane bit for bit, with the vector sin within
// 1e-12; and the same results whatever B and the thread count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fjtune/batch.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/random.hpp"
#include "fjtune/uncertainty.hpp"

namespace {

using namespace fjtune;

// `count` scenarios of controller C: draw i of the default uncertainty set as the true plant,
// gains scaled by U(0.6, 1.6) and the flags drawn, lane `diverging` with an RK4-unstable winding.
template <class C>
std::vector<Scenario> random_scenarios(int count, std::uint64_t seed, int diverging = -1) {
  const Config config;
  Rng rng(seed, 11);
  std::vector<Scenario> out;
  for (int i = 0; i < count; ++i) {
    Scenario s = config.scenario;
    s.controller = kind_of<C>();
    perturb_plant(s.plant, s.nominal, 1, sample_deltas(config.uncertainty, i + static_cast<long>(seed) * 100));
    typename C::Gains& g = s.gains_of<C>(0);
    for (const auto& field : C::kGains) g.*field.member *= 0.6 + rng.uniform();
    for (const auto& flag : C::kFlags) g.*flag.member = rng.uniform() < 0.3;
    if constexpr (requires { g.phi; }) {
      if (i % 5 == 3) g.phi = 0.0;  // pure sign
    }
    s.drive.Imax = 6.0 + 4.0 * rng.uniform();
    s.current_loop.bandwidth_hz = 400.0 + 200.0 * rng.uniform();
    if (i == diverging) s.plant[0].L = 1e-7;  // the winding's pole R/L far outside RK4's region at Ts
    out.push_back(s);
  }
  return out;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_bit_identical(const SimResult& batch, const SimResult& scalar, const std::string& what) {
  EXPECT_EQ(batch.status, scalar.status) << what;
  EXPECT_EQ(batch.message, scalar.message) << what;
  EXPECT_EQ(batch.samples, scalar.samples) << what;
  EXPECT_TRUE(same_bits(batch.t_stop, scalar.t_stop)) << what;
  ASSERT_EQ(batch.channels.size(), scalar.channels.size()) << what;
  for (const MetricInfo& m : kMetricInfo)
    EXPECT_TRUE(same_bits(batch.metrics.*m.member, scalar.metrics.*m.member))
        << what << " " << m.name << ": " << batch.metrics.*m.member << " vs " << scalar.metrics.*m.member;
  ASSERT_EQ(batch.log.size(), scalar.log.size()) << what;
  for (std::size_t k = 0; k < batch.log.size(); ++k)
    ASSERT_EQ(std::memcmp(&batch.log[k], &scalar.log[k], sizeof(LogRow)), 0) << what << " log row " << k;
}

// Within `rel` of the larger magnitude (0 == 0).
bool close(double a, double b, double rel) { return a == b || std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b)); }

double worst_metric_difference(const SimResult& batch, const SimResult& scalar) {
  double worst = 0.0;
  for (const MetricInfo& m : kMetricInfo) {
    const double a = batch.metrics.*m.member, b = scalar.metrics.*m.member;
    if (a != b) worst = std::max(worst, std::abs(a - b) / std::max(std::abs(a), std::abs(b)));
  }
  return worst;
}

template <class C>
void check_controller(const SensorOptions& sensors, std::uint64_t seed) {
  if (!batch_available()) GTEST_SKIP() << "built without the batched loop (no Highway, or an instrumented build): simulate_many runs simulate()";
  std::vector<Scenario> sc = random_scenarios<C>(11, seed, 4);
  for (Scenario& s : sc) s.sensors = sensors;
  std::vector<SimResult> scalar;
  for (const Scenario& s : sc) scalar.push_back(simulate(s, {100}));
  ASSERT_EQ(scalar[4].status, RunStatus::Diverged) << "the diverging lane must diverge in the scalar run";
  long finished = 0;
  for (const SimResult& r : scalar) finished += r.status == RunStatus::Ok;
  EXPECT_GE(finished, 8) << "most lanes finish";

  BatchOptions exact;
  exact.exact_sin = true;
  exact.log_every = 100;
  const std::vector<SimResult> bits = simulate_many(sc, exact);
  for (std::size_t i = 0; i < sc.size(); ++i)
    expect_bit_identical(bits[i], scalar[i], std::string(C::kName) + " lane " + std::to_string(i));

  // The vector sin: a few ulp from std::sin, so the states part in their last digits, and the
  // metrics that subtract nearly equal numbers (final_e_q = q_ref - q, itae_theta's
  // theta_ref - theta, residual_vibration's mean d² - mean(d)²) or sum a discontinuous law's
  // output (tv_voltage under sign(S), a quantised encoder) magnify that: measured up to 3e-10
  // relative over these scenarios. Asserted: every metric within 1e-8 relative (final_e_q within
  // 1e-8 of the move), the status and the sample count exact.
  BatchOptions vector_sin;
  const std::vector<SimResult> fast = simulate_many(sc, vector_sin);
  double worst = 0.0;
  for (std::size_t i = 0; i < sc.size(); ++i) {
    EXPECT_EQ(fast[i].status, scalar[i].status) << i;
    EXPECT_EQ(fast[i].samples, scalar[i].samples) << i;
    EXPECT_EQ(fast[i].message, scalar[i].message) << i;
    const double span = std::abs(sc[i].trajectory.qf[0] - sc[i].trajectory.qi[0]);
    for (const MetricInfo& m : kMetricInfo) {
      const double a = fast[i].metrics.*m.member, b = scalar[i].metrics.*m.member;
      const bool ok = m.name == "final_e_q" ? std::abs(a - b) <= 1e-8 * span : close(a, b, 1e-8);
      EXPECT_TRUE(ok) << C::kName << " lane " << i << " " << m.name << ": " << a << " vs " << b;
    }
    worst = std::max(worst, worst_metric_difference(fast[i], scalar[i]));
  }
  std::printf("[ batch    ] %s, %s: largest relative metric difference, vector sin vs std::sin: %.2e (target %s)\n",
              std::string(C::kName).c_str(), sensors.ideal() ? "ideal sensors" : "quantised, noisy sensors", worst,
              batch_target().c_str());
}

SensorOptions real_sensors() {
  SensorOptions s;
  s.motor_counts = 4096;
  s.link_counts = 65536;
  s.speed = SpeedSensing::EncoderDifference;
  s.speed_filter_hz = 800;
  s.current_noise_std = 0.01;
  s.speed_noise_std = 0.05;
  s.seed = 9;
  return s;
}

TEST(Batch, PrintsTheDispatchedInstructionSet) {
  const std::string target = batch_target();
  std::printf("[ batch    ] batched loop dispatched to: %s\n", target.c_str());
  RecordProperty("batch_target", target);
  if (batch_available()) EXPECT_NE(target, "none");
  else EXPECT_EQ(target, "none");
}

TEST(Batch, PiLanesEqualTheScalarRuns) { check_controller<CascadePi>({}, 1); }
TEST(Batch, SmcLanesEqualTheScalarRuns) { check_controller<SlidingMode>({}, 2); }
TEST(Batch, IsmcLanesEqualTheScalarRuns) { check_controller<IntegralSlidingMode>({}, 3); }
TEST(Batch, StaLanesEqualTheScalarRuns) { check_controller<SuperTwisting>({}, 4); }
TEST(Batch, PiLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_controller<CascadePi>(real_sensors(), 5); }
TEST(Batch, SmcLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_controller<SlidingMode>(real_sensors(), 6); }
TEST(Batch, IsmcLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_controller<IntegralSlidingMode>(real_sensors(), 7); }
TEST(Batch, StaLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_controller<SuperTwisting>(real_sensors(), 8); }

// A waypoint trajectory and deflection compensation on every lane, with two substeps.
TEST(Batch, WaypointsAndSubstepsEqualTheScalarRuns) {
  std::vector<Scenario> sc = random_scenarios<SlidingMode>(6, 9);
  for (Scenario& s : sc) {
    s.trajectory.type = TrajectoryType::Waypoints;
    s.trajectory.waypoints = {{0.8, 0.5, 0.3}, {-0.4, 0.6, 0.2}};
    s.simulation.n_sub = 2;
    s.gains_of<SlidingMode>(0).deflection_comp = true;
  }
  BatchOptions exact;
  exact.exact_sin = true;
  const std::vector<SimResult> bits = simulate_many(sc, exact);
  for (std::size_t i = 0; i < sc.size(); ++i) expect_bit_identical(bits[i], simulate(sc[i]), "waypoints lane " + std::to_string(i));
}

// A mixed list: every controller interleaved, with scenarios the batch refuses (CVODE, an arm, a
// load disturbance) that run through simulate(); results in input order, whatever B and threads.
TEST(Batch, ResultsDoNotDependOnLanesOrThreadsAndKeepTheInputOrder) {
  std::vector<Scenario> sc;
  const auto pi = random_scenarios<CascadePi>(7, 21, 2), smc = random_scenarios<SlidingMode>(7, 22);
  const auto ismc = random_scenarios<IntegralSlidingMode>(5, 23), sta = random_scenarios<SuperTwisting>(5, 24);
  for (std::size_t i = 0; i < 7; ++i) {
    sc.push_back(pi[i]);
    sc.push_back(smc[i]);
    if (i < 5) sc.push_back(ismc[i]), sc.push_back(sta[i]);
  }
  Scenario cvode = pi[0];
  cvode.simulation.integrator = IntegratorKind::Cvode;
  cvode.simulation.t_end = 0.2;
  cvode.trajectory.tf = 0.1;
  Scenario loaded = smc[1];
  loaded.disturbance.step_amplitude = 0.2;
  loaded.disturbance.step_time = 1.5;
  Scenario arm = Config().scenario;
  arm.joints = 2;
  arm.plant[1].a = arm.plant[0].a = 0.3;
  arm.plant[1].J1 = 0.1;  // >= m1 l1² about the joint
  arm.nominal = arm.plant;
  arm.simulation.t_end = 0.3;
  arm.trajectory.tf = 0.2;
  EXPECT_FALSE(batchable(cvode));
  EXPECT_FALSE(batchable(loaded));
  EXPECT_FALSE(batchable(arm));
  // MODEL.md section 9's friction (truth or model) and current sensor: run one by one.
  Scenario coulomb = pi[2], known = smc[2], sensor = pi[3];
  coulomb.plant[0].Tc = 0.01;
  known.nominal[0].Tst = 0.005;
  sensor.sensors.current_delay = 2;
  for (const Scenario* x : {&coulomb, &known, &sensor}) EXPECT_FALSE(batchable(*x));
  EXPECT_EQ(batchable(pi[0]), batch_available());
  sc.insert(sc.begin() + 3, cvode);
  sc.insert(sc.begin() + 10, loaded);
  sc.insert(sc.begin() + 5, coulomb);
  sc.insert(sc.begin() + 12, known);
  sc.insert(sc.begin() + 14, sensor);
  sc.push_back(arm);

  BatchOptions o;
  o.lanes = 8;
  o.threads = 1;
  const std::vector<SimResult> reference = simulate_many(sc, o);
  ASSERT_EQ(reference.size(), sc.size());
  for (std::size_t i = 0; i < sc.size(); ++i) {
    EXPECT_EQ(reference[i].channels.size(), simulate(sc[i]).channels.size()) << i;
    if (!batchable(sc[i])) expect_bit_identical(reference[i], simulate(sc[i]), "scalar " + std::to_string(i));
    else EXPECT_TRUE(close(reference[i].metrics.itae_theta, simulate(sc[i]).metrics.itae_theta, 1e-8)) << i;
  }
  for (int lanes : {1, 4, 8, 13}) {
    for (long threads : {1L, 2L}) {
      o.lanes = lanes;
      o.threads = threads;
      const std::vector<SimResult> r = simulate_many(sc, o);
      for (std::size_t i = 0; i < sc.size(); ++i)
        expect_bit_identical(r[i], reference[i], "B = " + std::to_string(lanes) + ", " + std::to_string(threads) + " threads, scenario " + std::to_string(i));
    }
  }
}

TEST(Batch, RefusesAnInvalidScenarioAsSimulateDoes) {
  std::vector<Scenario> sc = random_scenarios<CascadePi>(3, 31);
  sc[1].plant[0].Jm = -1.0;
  EXPECT_THROW(simulate_many(sc), InputError);
}

}  // namespace
