// Linear analysis of the sampled loop (docs/model.md section 10): reference values, and cross-checks
// against the nonlinear loop of section 4 (finite differences, a small injected sine, the gain
// margin at qf = 0).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "fjtune/analysis.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;
using namespace fjtune::analysis;

namespace {

Scenario defaults(ControllerKind c) {
  Scenario s;
  s.controller = c;
  return s;
}

// The study's PI gains that minimise the default 2 s cost (docs/model.md section 10).
Scenario tuned_pi() {
  Scenario s = defaults(kind_of<CascadePi>());
  s.gains_of<CascadePi>().kp_theta = 541.5;
  s.gains_of<CascadePi>().kp_omega = 0.0135;
  s.gains_of<CascadePi>().ki_omega = 7.151;
  return s;
}

// docs/model.md prints the values rounded: 0.1 % of the value plus half the last printed digit.
void expect_value(double got, double printed, double last_digit, const char* what) {
  EXPECT_NEAR(got, printed, 1e-3 * std::abs(printed) + 0.5 * last_digit) << what;
}

}  // namespace

TEST(Analysis, AutoDiffPlantLinearisationMatchesTheHandJacobian) {
  const PlantParams<double> p;
  for (double q : {0.0, 0.7, M_PI / 2}) {
    const ContinuousPlant lin = linearise_plant(p, q);
    const Eigen::Matrix<double, 5, 5> hand = plant_jacobian(equilibrium_state(p, q), p);
    EXPECT_LT((lin.A - hand).cwiseAbs().maxCoeff(), 1e-9 * hand.cwiseAbs().maxCoeff()) << q;
    EXPECT_DOUBLE_EQ(lin.B(kI), 1.0 / p.L);
    EXPECT_EQ(lin.B.head<4>().cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(Analysis, ZeroOrderHoldOfAnIntegratorIsExact) {
  // x' = a x + b u: Ad = exp(a Ts), Bd = b (exp(a Ts) - 1)/a.
  const Eigen::MatrixXd A = Eigen::MatrixXd::Constant(1, 1, -3.0), B = Eigen::MatrixXd::Constant(1, 1, 2.0);
  const StateSpace d = zero_order_hold(A, B, 0.1);
  EXPECT_NEAR(d.A(0, 0), std::exp(-0.3), 1e-15);
  EXPECT_NEAR(d.B(0, 0), 2.0 * (std::exp(-0.3) - 1.0) / -3.0, 1e-15);
}

TEST(Analysis, PiDefaultsReproduceMODELSection10) {
  const LoopAnalysis a = analyze_loop(defaults(kind_of<CascadePi>()));
  ASSERT_TRUE(a.available);
  ASSERT_TRUE(a.phase_margin_deg && a.gain_margin);
  EXPECT_NEAR(*a.phase_margin_deg, 14.04, 0.1);
  expect_value(*a.crossover_hz, 13.78, 0.01, "crossover_hz");
  expect_value(*a.gain_margin, 54.57, 0.01, "gain_margin");
  expect_value(*a.phase_crossover_hz, 1280.2, 0.1, "phase_crossover_hz");
  expect_value(a.Ms, 4.25, 0.01, "Ms");
  EXPECT_TRUE(a.stable);
  expect_value(a.slowest_time_constant, 3.5, 0.1, "slowest_time_constant");
  expect_value(a.resonance_hz, 14.391, 0.001, "resonance_hz");
  expect_value(a.antiresonance_hz, 13.959, 0.001, "antiresonance_hz");
}

TEST(Analysis, SmcDefaultsReproduceMODELSection10) {
  const LoopAnalysis a = analyze_loop(defaults(kind_of<SlidingMode>()));
  ASSERT_TRUE(a.available);
  ASSERT_TRUE(a.phase_margin_deg && a.gain_margin);
  EXPECT_NEAR(*a.phase_margin_deg, 62.92, 0.1);
  expect_value(*a.crossover_hz, 13.86, 0.01, "crossover_hz");
  expect_value(*a.gain_margin, 21.94, 0.01, "gain_margin");
  expect_value(*a.phase_crossover_hz, 1299.9, 0.1, "phase_crossover_hz");
  expect_value(a.Ms, 1.199, 0.001, "Ms");
  EXPECT_TRUE(a.stable);
  expect_value(a.resonance_hz, 14.391, 0.001, "resonance_hz");
  expect_value(a.antiresonance_hz, 13.959, 0.001, "antiresonance_hz");
}

TEST(Analysis, TunedPiOfTheDefaultCostIsUnstableAtTheHold) {
  const LoopAnalysis a = analyze_loop(tuned_pi());
  ASSERT_TRUE(a.available);
  EXPECT_FALSE(a.stable);
  EXPECT_GT(a.spectral_radius, 1.0);
  expect_value(a.slowest_time_constant, -85.0, 1.0, "slowest_time_constant");
}

TEST(Analysis, SmcWithoutBoundaryLayerHasNoLinearisation) {
  Scenario s = defaults(kind_of<SlidingMode>());
  s.gains_of<SlidingMode>().phi = 0.0;
  const LoopAnalysis a = analyze_loop(s);
  EXPECT_FALSE(a.available);
  EXPECT_NE(a.why_not.find("phi"), std::string::npos);
}

namespace {

// The controllers' linear parts derived by hand from their equations (docs/model.md section 10):
// until the analysis differentiated the laws' own sample maps, these were its linear parts.
// Inputs (theta_m, Omega_m), output T*.
// PI: state xi; e = -kp_theta theta_m - Omega_m, T* = kp_omega e + xi, xi+ = xi + ki_omega Ts e.
StateSpace pi_by_hand(const CascadePi::Gains& g, double Ts) {
  const Eigen::RowVector2d de(-g.kp_theta, -1.0);
  StateSpace c;
  c.A = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.B = g.ki_omega * Ts * de;
  c.C = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.D = g.kp_omega * de;
  return c;
}
// SMC inside its boundary layer, no state: S = -K1 theta_m - Omega_m,
// T* = -Jm K1 Omega_m + F'(0) Omega_m + c theta_m + (Ks/phi) S, c = m1 g l1 cos(q_hold)/(eta N^2)
// with the load estimate, F'(0) = f + (Tc + Tst)/omega_c unless friction_at_reference.
StateSpace smc_by_hand(double K1, double Ks, double phi, bool load_comp, bool at_reference, const PlantParams<double>& nom,
                       double q_hold) {
  const double df = at_reference ? 0.0 : nom.f + (nom.Tc + nom.Tst) / nom.omega_c;  // the friction law's slope at rest
  const double c = load_comp ? nom.m1 * kGravity * nom.l1 * std::cos(q_hold) / (nom.eta * nom.N * nom.N) : 0.0;
  const double ks = Ks / phi;
  StateSpace p;
  p.A = Eigen::MatrixXd::Zero(0, 0);
  p.B = Eigen::MatrixXd::Zero(0, 2);
  p.C = Eigen::MatrixXd::Zero(1, 0);
  p.D = Eigen::MatrixXd(1, 2);
  p.D << c - ks * K1, -nom.Jm * K1 + df - ks;
  return p;
}
// ISMC: the SMC's plus state z, z+ = z - Ts theta_m, S += K0 z, T* += -Jm K0 theta_m + (Ks/phi) K0 z.
StateSpace ismc_by_hand(const IntegralSlidingMode::Gains& g, const PlantParams<double>& nom, double Ts, double q_hold) {
  const StateSpace base = smc_by_hand(g.K1, g.Ks, g.phi, g.load_comp, g.friction_at_reference, nom, q_hold);
  StateSpace c;
  c.A = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.B = Eigen::MatrixXd(1, 2);
  c.B << -Ts, 0.0;
  c.C = Eigen::MatrixXd::Constant(1, 1, g.Ks / g.phi * g.K0);
  c.D = base.D;
  c.D(0, 0) -= nom.Jm * g.K0;
  return c;
}

// Each matrix entry within 1e-9 of the matrix's largest entry.
void expect_same_part(const StateSpace& generated, const StateSpace& by_hand, const std::string& what) {
  const std::pair<const Eigen::MatrixXd*, const Eigen::MatrixXd*> pairs[] = {
      {&generated.A, &by_hand.A}, {&generated.B, &by_hand.B}, {&generated.C, &by_hand.C}, {&generated.D, &by_hand.D}};
  const char* names = "ABCD";
  for (int k = 0; k < 4; ++k) {
    const Eigen::MatrixXd& g = *pairs[k].first;
    const Eigen::MatrixXd& h = *pairs[k].second;
    ASSERT_EQ(g.rows(), h.rows()) << what << " " << names[k];
    ASSERT_EQ(g.cols(), h.cols()) << what << " " << names[k];
    if (h.size() == 0) continue;
    const double scale = h.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < h.rows(); ++i)
      for (Eigen::Index j = 0; j < h.cols(); ++j)
        EXPECT_NEAR(g(i, j), h(i, j), 1e-9 * scale) << what << " " << names[k] << "(" << i << "," << j << ")";
  }
}

}  // namespace

// The linear parts the analysis generates from the laws' own sample maps (AutoDiffScalar) are the
// hand-derived ones, for the PI, SMC and ISMC over their flags, the nominal Coulomb and Stribeck
// friction and several holds, to 1e-9; the super-twisting law and a pure-sign SMC have none.
TEST(Analysis, GeneratedLinearPartsAreTheHandDerivedOnes) {
  for (double q_hold : {M_PI / 2, 1.0, 0.0}) {
    for (bool coulomb : {false, true}) {
      Scenario s;
      if (coulomb) s.nominal[0].Tc = 0.01, s.nominal[0].Tst = 0.005, s.nominal[0].omega_c = 0.05;
      const PlantParams<double>& nom = s.nominal[0];
      const double Ts = s.simulation.Ts;
      const std::string at = " at q_hold " + std::to_string(q_hold) + (coulomb ? " with Coulomb friction" : "");
      std::string why;
      for (const CascadePi::Gains& g : {CascadePi::Gains{}, CascadePi::Gains{541.5, 0.0135, 7.151, false}}) {
        s.controller = kind_of<CascadePi>();
        s.gains_of<CascadePi>() = g;
        const auto c = controller_linear_part(s, q_hold, &why);
        ASSERT_TRUE(c) << why;
        expect_same_part(*c, pi_by_hand(g, Ts), "PI" + at);
      }
      for (bool load_comp : {true, false}) {
        for (bool at_reference : {false, true}) {
          const std::string flags = at + (load_comp ? "" : ", no load estimate") + (at_reference ? ", friction at reference" : "");
          SlidingMode::Gains g{149.6, 0.2648, 5.898, load_comp, false, at_reference};
          s.controller = kind_of<SlidingMode>();
          s.gains_of<SlidingMode>() = g;
          const auto c = controller_linear_part(s, q_hold, &why);
          ASSERT_TRUE(c) << why;
          expect_same_part(*c, smc_by_hand(g.K1, g.Ks, g.phi, load_comp, at_reference, nom, q_hold), "SMC" + flags);
          IntegralSlidingMode::Gains gi{149.6, 700.0, 0.2648, 5.898, load_comp, false, at_reference};
          s.controller = kind_of<IntegralSlidingMode>();
          s.gains_of<IntegralSlidingMode>() = gi;
          const auto ci = controller_linear_part(s, q_hold, &why);
          ASSERT_TRUE(ci) << why;
          expect_same_part(*ci, ismc_by_hand(gi, nom, Ts, q_hold), "ISMC" + flags);
        }
      }
    }
  }
  Scenario s;
  std::string why;
  s.controller = kind_of<SuperTwisting>();
  EXPECT_FALSE(controller_linear_part(s, M_PI / 2, &why));
  EXPECT_NE(why.find("sqrt(|S|)"), std::string::npos) << why;
  s.controller = kind_of<IntegralSlidingMode>();
  s.gains_of<IntegralSlidingMode>().phi = 0.0;
  EXPECT_FALSE(controller_linear_part(s, M_PI / 2, &why));
  EXPECT_NE(why.find("controller.ismc.phi"), std::string::npos) << why;
}

namespace {

// A scenario holding still at q (references constant), limits out of the way.
Scenario hold_at(ControllerKind c, double q, bool wide_limits) {
  Scenario s = defaults(c);
  s.trajectory.qi[0] = s.trajectory.qf[0] = q;
  s.trajectory.tf = s.simulation.Ts;  // qi = qf: the reference is constant anyway
  if (wide_limits) {
    s.drive.Vdc = 1e6;
    s.drive.Imax = 1e6;
  }
  return s;
}

Eigen::Matrix<double, 5, 1> log_state(const LogRow& r) {
  Eigen::Matrix<double, 5, 1> x;
  x << r.q, r.w, r.theta, r.Omega, r.I;
  return x;
}

// Least-squares amplitude of exp(j 2 pi f t) in y over the samples from index `from`, the
// regressors sin, cos and a quadratic trend (what is left of slow transients).
std::complex<double> phasor(const std::vector<double>& t, const std::vector<double>& y, std::size_t from, double f) {
  const Eigen::Index n = static_cast<Eigen::Index>(t.size() - from);
  Eigen::MatrixXd X(n, 5);
  Eigen::VectorXd Y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double ti = t[from + i], w = 2.0 * M_PI * f * ti, tr = ti - t[from];
    X.row(i) << std::cos(w), std::sin(w), 1.0, tr, tr * tr;
    Y(i) = y[from + i];
  }
  const Eigen::VectorXd c = X.colPivHouseholderQr().solve(Y);
  return {c(0), -c(1)};  // y = Re(A exp(j w t)) = Re A cos - Im A sin
}

}  // namespace

// The linearised closed loop against central differences of the nonlinear sampled loop (the
// simulator, RK4 with 4 substeps): the plant block of A_cl^m is d x_m / d x_0 for m = 1, 2, 3
// (integrators start at their value; no limit active). docs/model.md linearises the SMC's load estimate
// at cos(qf), the nonlinear law at cos(theta/N) = cos(qf + deflection): 5e-5 of dT*/dtheta apart
// at q = 1 rad, nothing at q = 0.
// Every law of the registry that has a linearisation at its defaults, at two holds; a law without
// one must say why.
TEST(Analysis, LinearisationMatchesFiniteDifferencesOfTheNonlinearLoop) {
  struct Case { ControllerKind c; double q0, relative; };
  std::vector<Case> cases;
  for_each_controller([&](auto tag) {
    using C = typename decltype(tag)::type;
    if (!C::no_linearisation(typename C::Gains{}).empty()) {
      EXPECT_FALSE(analyze_loop(defaults(kind_of<C>())).available) << C::kName;
      return;
    }
    cases.push_back({kind_of<C>(), 0.0, 1e-6});
    cases.push_back({kind_of<C>(), 1.0, C::kUsesLoadEstimate ? 1e-4 : 1e-6});
  });
  ASSERT_GE(cases.size(), 8u);
  for (const Case& k : cases) {
    const ControllerKind c = k.c;
    const double q0 = k.q0;
    Scenario s = hold_at(c, q0, true);
    s.gains_of<CascadePi>().deflection_comp = s.gains_of<SlidingMode>().deflection_comp =
        s.gains_of<IntegralSlidingMode>().deflection_comp = true;  // theta_ref = theta at the hold: S = 0
    s.simulation.n_sub = 4;
    s.simulation.t_end = 3 * s.simulation.Ts;
    const LoopAnalysis a = analyze_loop(s);
    ASSERT_TRUE(a.available) << to_string(c) << ": " << a.why_not;
    const State x0 = equilibrium_state(s.plant[0], q0);
    const double scale[5] = {1e-6, 1e-5, 1e-4, 1e-3, 1e-5};
    Eigen::MatrixXd Am = Eigen::MatrixXd::Identity(a.closed_loop.rows(), a.closed_loop.cols());
    for (int m = 1; m <= 3; ++m) {
      Am = a.closed_loop * Am;
      for (int j = 0; j < 5; ++j) {
        State xp = x0, xm = x0;
        xp[j] += scale[j];
        xm[j] -= scale[j];
        RunOptions op{1}, om{1};
        op.initial_state = &xp;
        om.initial_state = &xm;
        const SimResult rp = simulate(s, op), rm = simulate(s, om);
        ASSERT_EQ(rp.log.size(), 4u);
        const Eigen::Matrix<double, 5, 1> fd =
            (log_state(rp.log[m]) - log_state(rm.log[m])) / (2.0 * scale[j]);
        // The loop's link-speed estimate starts with q_m,k-1 = the first q_m (sensors.hpp): a link-side
        // law's delay state (x+ = q_m, no other term) starts perturbed with q.
        Eigen::VectorXd dx = Eigen::VectorXd::Unit(a.closed_loop.rows(), j);
        const Eigen::Index np = a.plant.states();
        for (Eigen::Index i = 0; i < a.controller.states(); ++i)
          if (j == kQ && a.controller.B.cols() == 3 && a.controller.A.row(i).isZero() &&
              a.controller.B.row(i) == Eigen::RowVector3d(1.0, 0.0, 0.0))
            dx(np + i) = 1.0;
        const Eigen::Matrix<double, 5, 1> lin = (Am * dx).head<5>();
        for (int i = 0; i < 5; ++i)
          EXPECT_NEAR(fd[i], lin[i], k.relative * std::abs(lin[i]) + 1e-6 * scale[i] / scale[j] + 1e-12)
              << to_string(c) << " q " << q0 << " m " << m << " d x" << i << "/d x" << j;
      }
    }
  }
}

namespace {

// A small sine injected at T* in the nonlinear loop of `s`: the controller's answer over what
// enters the current loop is -L(e^{j w Ts}); amplitude within 1 %, phase within 1 deg.
void expect_simulated_sine_matches_L(Scenario s, const std::string& what) {
  const LoopAnalysis a = analyze_loop(s);
  ASSERT_TRUE(a.available) << what;
  for (double f : {5.0, 30.0, 300.0}) {
    const double amplitude = 1e-3, ramp = 1.0;  // N·m, s
    s.simulation.t_end = 6.0;
    RunOptions o{1};
    o.torque_injection = [&](double t) {
      const double w = t < ramp ? 0.5 * (1.0 - std::cos(M_PI * t / ramp)) : 1.0;
      return amplitude * w * std::sin(2.0 * M_PI * f * t);
    };
    const SimResult r = simulate(s, o);
    ASSERT_EQ(r.status, RunStatus::Ok) << what;
    std::vector<double> t, applied, controller;
    for (const LogRow& row : r.log) {
      t.push_back(row.t);
      applied.push_back(row.T_ref);
      controller.push_back(row.T_ref - o.torque_injection(row.t));
    }
    const std::size_t from = t.size() - 20000;  // the last 2 s, whole periods of every f
    const std::complex<double> L_sim = -phasor(t, controller, from, f) / phasor(t, applied, from, f);
    const std::complex<double> L_lin = frequency_response(a.loop, a.Ts, f);
    EXPECT_NEAR(std::abs(L_sim) / std::abs(L_lin), 1.0, 0.01) << what << " at " << f << " Hz";
    EXPECT_NEAR(std::arg(L_sim / L_lin) * 180.0 / M_PI, 0.0, 1.0) << what << " at " << f << " Hz";
  }
}

// The sensors with a linear part (docs/model.md sections 4 and 9): a current sensor of gain 0.95
// delayed one sample, the motor speed from (unquantised) angle differences through a 300 Hz filter.
SensorOptions sensors_with_dynamics() {
  SensorOptions o;
  o.current_gain = 0.95;
  o.current_delay = 1;
  o.speed = SpeedSensing::EncoderDifference;
  o.speed_filter_hz = 300.0;
  return o;
}

}  // namespace

// At qf = 0, where the loop is linear up to the limits.
TEST(Analysis, FrequencyResponseMatchesASimulatedSineAtTStar) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>(), kind_of<IntegralSlidingMode>()})
    expect_simulated_sine_matches_L(hold_at(c, 0.0, false), to_string(c));
}

// The same with the current sensor's gain and delay and the filtered speed difference: the
// linearisation carries their states (torque_to_measurement), so L still matches the loop.
TEST(Analysis, FrequencyResponseWithSensorDynamicsMatchesASimulatedSine) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    Scenario s = hold_at(c, 0.0, false);
    s.sensors = sensors_with_dynamics();
    EXPECT_EQ(analyze_loop(s).plant.states(), 6 + 1 + 2) << to_string(c);
    expect_simulated_sine_matches_L(s, to_string(c) + " with sensor dynamics");
  }
}

// Issue 26's case: five samples of current-sensor delay make the default PI's current loop
// limit-cycle. The linearised verdict says unstable (it said "stable, PM 14 deg" when the
// linearisation took the sensors as ideal), and without the delay the same loop holds still.
TEST(Analysis, ACurrentSensorDelayThatDestabilisesTheLoopIsSeenByTheLinearisation) {
  const auto current_spread = [](const Scenario& s) {
    const SimResult r = simulate(s, RunOptions{1});
    double sum = 0, sum2 = 0;
    int n = 0;
    for (const LogRow& row : r.log)
      if (row.t > s.simulation.t_end - 0.2) sum += row.I, sum2 += row.I * row.I, ++n;
    return std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
  };
  Scenario s = defaults(kind_of<CascadePi>());
  s.simulation.t_end = 2.0;
  const LoopAnalysis ideal = analyze_loop(s);
  EXPECT_TRUE(ideal.stable);
  EXPECT_LT(current_spread(s), 0.05);
  s.sensors.current_delay = 5;
  const LoopAnalysis delayed = analyze_loop(s);
  EXPECT_EQ(delayed.plant.states(), 6 + 5);
  EXPECT_FALSE(delayed.stable) << "spectral radius " << delayed.spectral_radius;
  EXPECT_GT(current_spread(s), 1.0);
  // Its verdict does not call the crossings of an unstable loop margins; a stable one's has no such words.
  EXPECT_NE(summary_line(delayed).find(std::string("UNSTABLE (slowest mode ") + "-"), std::string::npos) << summary_line(delayed);
  EXPECT_NE(summary_line(delayed).find(kUnstableCrossings), std::string::npos) << summary_line(delayed);
  EXPECT_EQ(summary_line(ideal).find(kUnstableCrossings), std::string::npos) << summary_line(ideal);
}

// The longest delay the sensors take (64 samples) with the filtered speed difference and a link-side
// law: 6 + 64 + 2 plant states and the law's, more than the frequency kernel's stack work space. The
// analysis still runs to its margins (by the dense solve), and gives what the dense solve gives. On
// a coarse grid: each point is a dense solve of some 75 states (minutes under the sanitizers at
// analyze's 4,000 points; the grid's own refinement is tested above).
TEST(Analysis, TheLongestCurrentDelayIsAnalysed) {
  AnalysisOptions coarse;
  coarse.grid_points = 100;
  coarse.refine_points = 4;
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<Composite>()}) {
    Scenario s = defaults(c);
    s.sensors.current_delay = SensorOptions::kMaxCurrentDelay;
    s.sensors.speed = SpeedSensing::EncoderDifference;
    LoopAnalysis a;
    ASSERT_NO_THROW(a = analyze_loop(s, coarse)) << to_string(c);
    ASSERT_TRUE(a.available && a.has_frequency_response) << to_string(c);
    EXPECT_GE(a.loop.states(), 6 + SensorOptions::kMaxCurrentDelay + 2) << to_string(c);
    EXPECT_TRUE(std::isfinite(a.Ms) || !a.stable) << to_string(c);
    if (a.crossover_hz) {
      const std::complex<double> L = frequency_response(a.loop, a.Ts, *a.crossover_hz);
      EXPECT_NEAR(std::abs(L), 1.0, 1e-6) << to_string(c);
    }
  }
}

// The gain margin in the nonlinear loop at qf = 0 (no feedforward saturates): with the loop gain
// at 0.9x the margin a small perturbation of the hold dies out, at 1.1x it grows. The mode at the
// phase crossover (about 1.3 kHz) is watched through the sample-to-sample change of T*, which the
// slow modes (the integrators, the link) hardly move; the perturbation is small enough that no
// limit is reached within the 50 ms watched. Also with the sensors' dynamics (a delayed, scaled
// current and the filtered speed difference), which the linearisation carries.
TEST(Analysis, GainMarginMatchesTheNonlinearLoop) {
  for (const bool with_sensors : {false, true})
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    Scenario s = hold_at(c, 0.0, false);
    if (with_sensors) s.sensors = sensors_with_dynamics();
    const LoopAnalysis a = analyze_loop(s);
    ASSERT_TRUE(a.available && a.gain_margin);
    s.simulation.t_end = 0.05;
    State x0 = equilibrium_state(s.plant[0], 0.0);
    x0[kI] += 1e-9;
    const auto growth = [&](double factor) {
      RunOptions o{1};
      o.initial_state = &x0;
      o.loop_gain = factor * *a.gain_margin;
      const SimResult r = simulate(s, o);
      EXPECT_EQ(r.status, RunStatus::Ok);
      double first = 0.0, last = 0.0;
      for (std::size_t k = 1; k < r.log.size(); ++k) {
        const double change = std::abs(r.log[k].T_ref - r.log[k - 1].T_ref);
        if (r.log[k].t < 0.005) first = std::max(first, change);
        if (r.log[k].t > s.simulation.t_end - 0.005) last = std::max(last, change);
      }
      return last / first;
    };
    const std::string what = to_string(c) + (with_sensors ? " with sensor dynamics" : "");
    EXPECT_LT(growth(0.9), 0.1) << what << ", gain margin " << *a.gain_margin;
    EXPECT_GT(growth(1.1), 10.0) << what << ", gain margin " << *a.gain_margin;
  }
}

namespace {

// |1/(1 + L)| of the loop's state space at f, solved here (not by frequency_response).
double sensitivity_magnitude(const StateSpace& L, double Ts, double f) {
  const std::complex<double> z = std::polar(1.0, 2.0 * M_PI * f * Ts);
  const Eigen::Index n = L.A.rows();
  const Eigen::MatrixXcd M = z * Eigen::MatrixXcd::Identity(n, n) - L.A.cast<std::complex<double>>();
  const Eigen::VectorXcd x = M.fullPivLu().solve(L.B.cast<std::complex<double>>());
  const std::complex<double> l = (L.C.cast<std::complex<double>>() * x)(0) + L.D(0, 0);
  return 1.0 / std::abs(1.0 + l);
}

// The default PI with its speed loop (kp_omega and ki_omega, so all of C) scaled to `fraction`
// of its gain margin: a closed-loop pole just inside the unit circle at the phase crossover.
Scenario pi_near_its_gain_margin(double fraction) {
  Scenario s = defaults(kind_of<CascadePi>());
  const double gm = *analyze_loop(s).gain_margin;
  s.gains_of<CascadePi>().kp_omega *= fraction * gm;
  s.gains_of<CascadePi>().ki_omega *= fraction * gm;
  return s;
}

}  // namespace

// A nearly undamped loop: |S| peaks at the phase crossover in a spike far narrower than a log
// grid's spacing. A log grid of analyze's size misses most of it; the Ms of every grid the code
// uses (analyze's, tuning's, the Monte Carlo's coarse one) is the peak of a brute-force sweep
// (uniform, 1 mHz, across the crossover) to 0.1 %.
TEST(Analysis, TheSharpSensitivityPeakOfANearlyUndampedLoopIsFound) {
  const Scenario s = pi_near_its_gain_margin(0.999);
  const LoopAnalysis a = analyze_loop(s);
  ASSERT_TRUE(a.available && a.stable && a.phase_crossover_hz);
  const double nyquist = 0.5 / a.Ts;
  // Brute force: the whole band every 0.5 Hz, and 1 mHz steps within ±20 Hz of the crossover.
  double brute = 0.0, brute_hz = 0.0;
  const auto visit = [&](double f) {
    const double v = sensitivity_magnitude(a.loop, a.Ts, f);
    if (v > brute) brute = v, brute_hz = f;
  };
  for (double f = 0.25; f < nyquist; f += 0.5) visit(f);
  for (double f = *a.phase_crossover_hz - 20.0; f < *a.phase_crossover_hz + 20.0; f += 1e-3) visit(f);
  ASSERT_GT(brute, 100.0);  // a spike: the loop is 0.1 % from its gain margin
  // A log grid alone (4000 points from 1 mHz to Nyquist, analyze's default size) misses it.
  double coarse = 0.0;
  for (int i = 0; i < 4000; ++i) coarse = std::max(coarse, sensitivity_magnitude(a.loop, a.Ts, 1e-3 * std::pow(nyquist * (1 - 1e-9) / 1e-3, i / 3999.0)));
  EXPECT_LT(coarse, 0.5 * brute);
  // The refined search: every grid finds the spike; never below a sample the brute force saw.
  for (int points : {4000, 1500, 600, 300}) {  // (300: the Monte Carlo's, robustness::monte_carlo_grid)
    AnalysisOptions o;
    o.grid_points = points;
    o.refine_points = points == 600 ? 12 : points == 300 ? 10 : 60;
    const LoopAnalysis r = analyze_loop(s, o);
    EXPECT_GE(r.Ms, brute * (1 - 1e-12)) << points;
    EXPECT_LE(r.Ms, brute * 1.001) << points;
    EXPECT_NEAR(r.Ms_hz, brute_hz, 2e-3) << points;
    EXPECT_NEAR(r.Ms, sensitivity_magnitude(r.loop, r.Ts, r.Ms_hz), 1e-9 * r.Ms) << points;
  }
}
