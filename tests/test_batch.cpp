// The batched lockstep simulation (include/fjtune/batch.hpp) against the scalar reference
// simulate(), lane by lane: every controller, plant/nominal mismatch from the uncertainty sampler,
// random gains and flags, sensors with quantisation, encoder speed and noise, one lane that
// diverges while the others finish, for the single joint and arms of 2, 3 and 6 links: bit for bit, on every
// instruction set the machine runs, and whatever B and the thread count. And the model's sine and
// cosine (sine.hpp) themselves.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <tuple>
#include <vector>

#include "fjtune/batch.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/random.hpp"
#include "fjtune/sine.hpp"
#include "fjtune/uncertainty.hpp"

namespace {

using namespace fjtune;

// `count` scenarios of controller C: draw i of the default uncertainty set as the true plant, each
// with its own gains (scaled by U(0.6, 1.6): the lanes of one vector differ in their gains, as
// a tuning's candidates do), and for every three of them the flags, the current limit and the
// current loop's bandwidth drawn (what the lanes of a batch share: batch.cpp's groups); scenario 3
// a pure sign where the law has a boundary layer, in a group whose others have one; lane
// `diverging` with an RK4-unstable winding.
template <class C>
std::vector<Scenario> random_scenarios(int count, std::uint64_t seed, int diverging = -1) {
  const Config config;
  Rng rng(seed, 11);
  std::vector<Scenario> out;
  Scenario controller = config.scenario;
  for (int i = 0; i < count; ++i) {
    if (i % 3 == 0) {
      controller = config.scenario;
      controller.controller = kind_of<C>();
      for (const auto& flag : C::kFlags) controller.gains_of<C>(0).*flag.member = rng.uniform() < 0.3;
      controller.drive.Imax = 6.0 + 4.0 * rng.uniform();
      controller.current_loop.bandwidth_hz = 400.0 + 200.0 * rng.uniform();
    }
    Scenario s = controller;
    typename C::Gains& g = s.gains_of<C>(0);
    for (const auto& field : C::kGains) g.*field.member *= 0.6 + rng.uniform();
    if constexpr (requires { g.phi; }) {
      if (i == 3) g.phi = 0.0;  // pure sign
    }
    perturb_plant(s.plant, s.nominal, 1, sample_deltas(config.uncertainty, i + static_cast<long>(seed) * 100));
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
  ASSERT_EQ(batch.joint_metrics.size(), scalar.joint_metrics.size()) << what;
  for (std::size_t j = 0; j < batch.joint_metrics.size(); ++j)
    for (const MetricInfo& m : kMetricInfo)
      EXPECT_TRUE(same_bits(batch.joint_metrics[j].*m.member, scalar.joint_metrics[j].*m.member)) << what << " joint " << j << " " << m.name;
  ASSERT_EQ(batch.log.size(), scalar.log.size()) << what;
  for (std::size_t k = 0; k < batch.log.size(); ++k)
    ASSERT_EQ(std::memcmp(&batch.log[k], &scalar.log[k], sizeof(LogRow)), 0) << what << " log row " << k;
}

// Dispatches the batched loop to the machine's best instruction set again at the end of a scope.
struct BestTargetAtExit {
  ~BestTargetAtExit() { dispatch_batch_to(""); }
};

// Scenarios `sc` (lane 4 diverging, most of the others finishing) in batches against their
// scalar runs, bit for bit: on every instruction set this machine runs (AVX-512, AVX2, SSE4, …),
// each with its own vector forms of the sine and cosine, and with B = 16 and 8.
void expect_lanes_are_the_scalar_runs(const std::vector<Scenario>& sc, const std::string& label) {
  for (const Scenario& s : sc) ASSERT_TRUE(batchable(s)) << label;
  std::vector<SimResult> scalar;
  for (const Scenario& s : sc) scalar.push_back(simulate(s, {100}));
  ASSERT_EQ(scalar[4].status, RunStatus::Diverged) << "the diverging lane must diverge in the scalar run";
  long finished = 0;
  for (const SimResult& r : scalar) finished += r.status == RunStatus::Ok;
  EXPECT_GE(finished, 8) << "most lanes finish";
  const BestTargetAtExit restore;
  const std::vector<std::string> targets = batch_targets();
  ASSERT_FALSE(targets.empty());
  for (const std::string& target : targets) {
    ASSERT_TRUE(dispatch_batch_to(target)) << target;
    ASSERT_EQ(batch_target(), target);
    for (int lanes : {16, 8}) {
      BatchOptions o;
      o.lanes = lanes;
      o.log_every = 100;
      const std::vector<SimResult> bits = simulate_many(sc, o);
      for (std::size_t i = 0; i < sc.size(); ++i)
        expect_bit_identical(bits[i], scalar[i], label + " on " + target + ", B = " + std::to_string(lanes) + ", lane " + std::to_string(i));
    }
  }
  std::printf("[ batch    ] %s: every lane bit-identical to simulate() on %zu instruction sets (%s first)\n", label.c_str(),
              targets.size(), targets.front().c_str());
}

std::string sensors_label(const SensorOptions& sensors) { return sensors.ideal() ? "ideal sensors" : "quantised, noisy sensors"; }

template <class C>
void check_controller(const SensorOptions& sensors, std::uint64_t seed) {
  if (!batch_available()) GTEST_SKIP() << "built without the batched loop (no Highway, or an instrumented build): simulate_many runs simulate()";
  std::vector<Scenario> sc = random_scenarios<C>(11, seed, 4);
  for (Scenario& s : sc) s.sensors = sensors;
  expect_lanes_are_the_scalar_runs(sc, std::string(C::kName) + ", " + sensors_label(sensors));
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

// An arm of NJ joints (docs/model.md section 8): configs/arm2.toml's, its outer link repeated for the
// joints beyond two. `count` scenarios of controller C, draw i of the arm's default uncertainty
// set as the true plant (every joint's parameters), every
// joint's gains scaled by U(0.6, 1.6) for every arm and its flags drawn (but deflection compensation,
// the single joint's only) for every three arms, a move of both joints, lane
// `diverging` with an RK4-unstable winding on the outer joint.
template <class C>
std::vector<Scenario> random_arms(int NJ, int count, std::uint64_t seed, int diverging = -1) {
  const Config config = load_config(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml");
  Scenario arm = config.scenario;
  arm.joints = NJ;
  for (std::size_t j = 2; j < static_cast<std::size_t>(NJ); ++j) {
    arm.plant[j] = arm.nominal[j] = arm.plant[1];
    std::get<kind_of<C>().index>(arm.gains)[j] = arm.gains_of<C>(1);
  }
  Rng rng(seed, 12);
  std::vector<Scenario> out;
  Scenario controller = arm;
  for (int i = 0; i < count; ++i) {
    if (i % 3 == 0) {  // the shared settings for every three arms, as random_scenarios
      controller = arm;
      controller.controller = kind_of<C>();
      for (int j = 0; j < NJ; ++j) {
        typename C::Gains& g = controller.gains_of<C>(j);
        for (const auto& flag : C::kFlags) g.*flag.member = rng.uniform() < 0.3;
        g.deflection_comp = false;  // the single joint's only
      }
      controller.drive.Imax = 6.0 + 4.0 * rng.uniform();
    }
    Scenario s = controller;
    for (int j = 0; j < NJ; ++j)
      for (const auto& field : C::kGains) s.gains_of<C>(j).*field.member *= 0.6 + rng.uniform();
    perturb_plant(s.plant, s.nominal, NJ, sample_deltas(config.uncertainty, i + static_cast<long>(seed) * 100, NJ));
    if (i == diverging) s.plant[1].L = 1e-7;
    out.push_back(s);
  }
  // The moves are shared by a batch: one draw for all.
  for (Scenario& s : out) s.trajectory.qf = {1.2, -0.6, 0.4, -0.2, 0.3, 0.1}, s.trajectory.qi = {0.1, 0.3, 0, 0.2, 0, 0};
  return out;
}

template <class C>
void check_arm(const SensorOptions& sensors, std::uint64_t seed, int NJ = 2) {
  if (!batch_available()) GTEST_SKIP() << "built without the batched loop (no Highway, or an instrumented build): simulate_many runs simulate()";
  std::vector<Scenario> sc = random_arms<C>(NJ, 11, seed, 4);
  for (Scenario& s : sc) s.sensors = sensors;
  expect_lanes_are_the_scalar_runs(sc, std::to_string(NJ) + "-link arm, " + std::string(C::kName) + ", " + sensors_label(sensors));
}

// Every controller of the registry, without anyone listing it, in lanes (its own step() on the
// lanes scalar, lanes-inl.h): every run is simulate()'s, bit for bit, on every instruction set, for
// the single joint and a 2-link arm (where the law has an arm form), ideal and real sensors,
// B = 16, 8 and 3.
template <class Tuple>
struct TypesOf;
template <class... C>
struct TypesOf<std::tuple<C...>> {
  using type = ::testing::Types<C...>;
};
template <class C>
class EveryController : public ::testing::Test {};
TYPED_TEST_SUITE(EveryController, TypesOf<ControllerTypes>::type);

TYPED_TEST(EveryController, RunsInLanesBitForBitOnEveryInstructionSet) {
  using C = TypeParam;
  if (!batch_available()) GTEST_SKIP() << "built without the batched loop (no Highway, or an instrumented build): simulate_many runs simulate()";
  for (const SensorOptions& sensors : {SensorOptions{}, real_sensors()}) {
    std::vector<Scenario> sc = random_scenarios<C>(9, 61, 4);
    if constexpr (!kUsesLink<C>) {  // the link-side laws have no arm form yet (docs/model.md 12.9; validate() refuses it)
      const std::vector<Scenario> arms = random_arms<C>(2, 5, 62, 2);
      sc.insert(sc.end(), arms.begin(), arms.end());
    }
    for (Scenario& s : sc) s.sensors = sensors;
    expect_lanes_are_the_scalar_runs(sc, std::string(C::kName) + ", " + sensors_label(sensors));
    BatchOptions o;
    o.lanes = 3;
    o.log_every = 100;
    const std::vector<SimResult> many = simulate_many(sc, o);
    for (std::size_t i = 0; i < sc.size(); ++i)
      expect_bit_identical(many[i], simulate(sc[i], {100}), std::string(C::kName) + ", B = 3, run " + std::to_string(i));
  }
}

TEST(Batch, ArmPiLanesEqualTheScalarRuns) { check_arm<CascadePi>({}, 41); }
TEST(Batch, ArmSmcLanesEqualTheScalarRuns) { check_arm<SlidingMode>({}, 42); }
TEST(Batch, ArmIsmcLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_arm<IntegralSlidingMode>(real_sensors(), 43); }
TEST(Batch, ArmStaLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_arm<SuperTwisting>(real_sensors(), 44); }
TEST(Batch, ArmSmcLanesWithQuantisedNoisySensorsEqualTheScalarRuns) { check_arm<SlidingMode>(real_sensors(), 45); }
// Longer arms: the links' pairs and the Cholesky solve.
TEST(Batch, ThreeLinkArmPiAndSmcLanesEqualTheScalarRuns) {
  check_arm<CascadePi>({}, 46, 3);
  check_arm<SlidingMode>(real_sensors(), 47, 3);
}
TEST(Batch, SixLinkArmIsmcAndStaLanesEqualTheScalarRuns) {
  check_arm<IntegralSlidingMode>({}, 48, 6);
  check_arm<SuperTwisting>(real_sensors(), 49, 6);
}

TEST(Batch, WaypointsAndSubstepsEqualTheScalarRuns) {
  std::vector<Scenario> sc = random_scenarios<SlidingMode>(6, 9);
  for (Scenario& s : sc) {
    s.trajectory.type = TrajectoryType::Waypoints;
    s.trajectory.waypoints = {{0.8, 0.5, 0.3}, {-0.4, 0.6, 0.2}};
    s.simulation.n_sub = 2;
    s.gains_of<SlidingMode>(0).deflection_comp = true;
  }
  const std::vector<SimResult> bits = simulate_many(sc);
  for (std::size_t i = 0; i < sc.size(); ++i) expect_bit_identical(bits[i], simulate(sc[i]), "waypoints lane " + std::to_string(i));
}

// A mixed list: every controller interleaved, 2- and 3-link arms among them, with scenarios the
// batch refuses (CVODE, also on an arm, a load disturbance) that run through simulate(); results in input order, whatever B and threads.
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
  Scenario arm3 = arm;  // a 3-link arm: a group of its own
  arm3.joints = 3;
  arm3.plant[2] = arm3.plant[1];
  arm3.nominal = arm3.plant;
  Scenario cvode_arm = arm;
  cvode_arm.simulation.integrator = IntegratorKind::Cvode;
  EXPECT_FALSE(batchable(cvode));
  EXPECT_FALSE(batchable(loaded));
  EXPECT_FALSE(batchable(cvode_arm));
  EXPECT_EQ(batchable(arm), batch_available());
  EXPECT_EQ(batchable(arm3), batch_available());
  // docs/model.md section 9's friction (truth or model) and current sensor: run one by one.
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
  sc.insert(sc.begin() + 7, arm3);
  sc.insert(sc.begin() + 9, cvode_arm);
  sc.insert(sc.begin() + 2, arm);

  BatchOptions o;
  o.lanes = 8;
  o.threads = 1;
  const std::vector<SimResult> reference = simulate_many(sc, o);
  ASSERT_EQ(reference.size(), sc.size());
  for (std::size_t i = 0; i < sc.size(); ++i) {
    const SimResult one = simulate(sc[i]);
    EXPECT_EQ(reference[i].channels.size(), one.channels.size()) << i;
    expect_bit_identical(reference[i], one, (batchable(sc[i]) ? "lane " : "scalar ") + std::to_string(i));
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

// `f` against the x87's long double `reference` (64-bit significand) over the angles a model
// meets and beyond: within SLEEF's 3.5 ulp of the result (with `skip_zeros`, away from the
// result's zeros, where SLEEF bounds cos's error absolutely); prints the worst error and how
// often `f` differs from glibc's.
void expect_within_ulps(double (*f)(double) noexcept, long double (*reference)(long double), double (*libm)(double),
                        const char* name, std::uint64_t seed, bool skip_zeros) {
  Rng rng(seed, 0);
  long differs_from_libm = 0, n = 0;
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double scale = i % 4 == 0 ? 1e-6 : i % 4 == 1 ? 1.0 : i % 4 == 2 ? 4.0 : 60.0;
    const double x = scale * (2.0 * rng.uniform() - 1.0);
    const long double exact = reference(static_cast<long double>(x));
    const double r = static_cast<double>(exact);
    if (skip_zeros && std::abs(r) < 1e-3) continue;
    const double ulp = std::nextafter(std::abs(r), INFINITY) - std::abs(r);
    const double got = f(x);
    const double error = static_cast<double>(std::abs(static_cast<long double>(got) - exact)) / ulp;
    ASSERT_LE(error, 3.5) << name << "(" << x << ")";
    worst = std::max(worst, error);
    differs_from_libm += got != libm(x);
    ++n;
  }
  std::printf("[ %-8s ] within %.2f ulp over %ld angles; differs from glibc's on %.1f %% of them\n", name, worst, n,
              100.0 * static_cast<double>(differs_from_libm) / static_cast<double>(n));
}

struct Dual {  // a ceres::Jet's shape
  double a = 0.0;
  double v = 0.0;
};

// fjtune::sine and fjtune::cosine: SLEEF's bound, their special values, and a Jet-like type's
// derivative.
TEST(Sine, IsWithinItsUlpBoundAndCarriesItsDerivative) {
  expect_within_ulps(sine, sinl, std::sin, "sine", 5, false);
  EXPECT_EQ(sine(0.0), 0.0);
  EXPECT_TRUE(std::signbit(sine(-0.0)));
  EXPECT_TRUE(std::isnan(sine(NAN)));
  EXPECT_TRUE(std::isnan(sine(INFINITY)));
  EXPECT_EQ(sine(M_PI / 2), 1.0);
  const Dual y = sine(Dual{0.7, 3.0});
  EXPECT_EQ(y.a, sine(0.7));
  EXPECT_DOUBLE_EQ(y.v, std::cos(0.7) * 3.0);
}

TEST(Sine, CosineIsWithinItsUlpBoundAndCarriesItsDerivative) {
  expect_within_ulps(cosine, cosl, std::cos, "cosine", 6, true);
  EXPECT_EQ(cosine(0.0), 1.0);
  EXPECT_EQ(cosine(-0.0), 1.0);
  EXPECT_TRUE(std::isnan(cosine(NAN)));
  EXPECT_TRUE(std::isnan(cosine(INFINITY)));
  EXPECT_EQ(cosine(M_PI), -1.0);
  const Dual y = cosine(Dual{0.7, 3.0});
  EXPECT_EQ(y.a, cosine(0.7));
  EXPECT_DOUBLE_EQ(y.v, -std::sin(0.7) * 3.0);
}

TEST(Batch, RefusesAnInvalidScenarioAsSimulateDoes) {
  std::vector<Scenario> sc = random_scenarios<CascadePi>(3, 31);
  sc[1].plant[0].Jm = -1.0;
  EXPECT_THROW(simulate_many(sc), InputError);
}

}  // namespace
