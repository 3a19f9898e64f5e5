// The fair PI-against-sliding-mode contest (issue 15): the SMC family's friction feedforward at
// the reference speed, the load-torque disturbance on a link, and the residual vibration after
// the move. Truths: static equilibria solved here on their own, RK4 against CVODE, the linear
// analysis against the nonlinear loop, the RMS of a decaying sinusoid.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "fjtune/analysis.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

Scenario with(ControllerKind c) {
  Scenario s;
  s.controller = c;
  return s;
}

// Sets friction_at_reference on every controller of the SMC family.
void friction_at_reference(Scenario& s, bool on) {
  s.gains_of<SlidingMode>().friction_at_reference = on;
  s.gains_of<IntegralSlidingMode>().friction_at_reference = on;
  s.gains_of<SuperTwisting>().friction_at_reference = on;
}

std::string error_of(const std::vector<std::string>& sets) {
  try {
    load_config(std::nullopt, sets);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The root of f on [lo, hi] by bisection (f(lo) and f(hi) of opposite signs).
template <class F>
double bisect(F f, double lo, double hi) {
  double flo = f(lo);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi), fm = f(mid);
    if ((fm < 0) == (flo < 0)) lo = mid, flo = fm;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

// ---- 1. Friction feedforward at the reference speed ---------------------------------------

// Off by default: docs/model.md's u_eq, bit for bit (the reference values stay those of the tables).
TEST(FrictionFeedforward, OffByDefaultAndSchemaKeysExist) {
  const Config c = load_config(std::nullopt, {});
  EXPECT_FALSE(c.scenario.gains_of<SlidingMode>().friction_at_reference);
  EXPECT_FALSE(c.scenario.gains_of<IntegralSlidingMode>().friction_at_reference);
  EXPECT_FALSE(c.scenario.gains_of<SuperTwisting>().friction_at_reference);
  const Config on = load_config(std::nullopt, {"controller.smc.friction_at_reference=true", "controller.ismc.friction_at_reference=true",
                                               "controller.sta.friction_at_reference=true"});
  EXPECT_TRUE(on.scenario.gains_of<SlidingMode>().friction_at_reference);
  EXPECT_TRUE(on.scenario.gains_of<IntegralSlidingMode>().friction_at_reference);
  EXPECT_TRUE(on.scenario.gains_of<SuperTwisting>().friction_at_reference);
  EXPECT_NE(to_toml(on).find("friction_at_reference = true"), std::string::npos);
  EXPECT_NE(error_of({"controller.smc.friction_at_reference=1"}).find("controller.smc.friction_at_reference must be true or false"),
            std::string::npos);
}

// u_eq's friction term: f_nom Omega_m by default, f_nom Omega_ref with the flag; nothing else moves.
TEST(FrictionFeedforward, EquivalentControlUsesTheReferenceSpeed) {
  const PlantParams<double> nom;
  ControlInput in;
  in.r = {3.0, 120.0, 50.0};
  in.m.theta = 2.9;
  in.m.Omega = 100.0;
  in.gravity = 1.3;
  const double e_Om = in.r.Omega - in.m.Omega;
  const double measured = SlidingTerms::equivalent(in, nom, 50.0, e_Om, true, false);
  const double reference = SlidingTerms::equivalent(in, nom, 50.0, e_Om, true, true);
  EXPECT_NEAR(reference - measured, nom.f * (in.r.Omega - in.m.Omega), 1e-15);
}

// With the true friction at 50 % of nominal, the paper-gain SMC that feeds the friction forward
// at the measured speed has a positive speed feedback of gain f_nom - f = 5.8e-4 N m s/rad,
// above its own Jm_nom K1 = 5e-4 outside the boundary layer: the motor runs away from the
// reference (the link turns over, more than 5 rad off by 4 s). At the reference speed the same
// mismatch is a bounded disturbance (f_nom - f) Omega_ref: the error during the move is bounded
// and the link is back at its static deflection (m1 g l1 / K = 0.0507 rad, docs/model.md section 6)
// by t = 4 s. The ISMC and the STA do not run away (their integral terms absorb part of it) but
// are still far off at 4 s with the measured form, and back with the reference form.
TEST(FrictionFeedforward, LowTrueFrictionMakesTheMeasuredFeedforwardRunAway) {
  const Scenario base;
  const double deflection = base.plant[0].m1 * kGravity * base.plant[0].l1 / base.plant[0].K;
  for (ControllerKind c : {kind_of<SlidingMode>(), kind_of<IntegralSlidingMode>(), kind_of<SuperTwisting>()}) {
    Scenario s = with(c);
    s.plant[0].f = 0.5 * s.nominal[0].f;
    s.simulation.t_end = 4.0;
    const SimResult measured = simulate(s);
    friction_at_reference(s, true);
    const SimResult reference = simulate(s);
    ASSERT_EQ(reference.status, RunStatus::Ok) << to_string(c);
    if (c == kind_of<SlidingMode>()) {
      const bool ran_away = measured.status != RunStatus::Ok || measured.metrics.max_abs_e_q > 5.0;
      EXPECT_TRUE(ran_away) << "max |e_q| " << measured.metrics.max_abs_e_q;
      EXPECT_LT(reference.metrics.max_abs_e_q, 0.6);
    } else {
      ASSERT_EQ(measured.status, RunStatus::Ok) << to_string(c);
      EXPECT_GT(std::abs(measured.metrics.final_e_q), 0.2) << to_string(c);
      EXPECT_LT(reference.metrics.max_abs_e_q, 0.5 * measured.metrics.max_abs_e_q) << to_string(c);
    }
    EXPECT_NEAR(reference.metrics.final_e_q, deflection, 0.005) << to_string(c);
  }
}

// With the true friction nominal and ideal sensors the two forms differ only by f_nom e_Om, a
// small fraction of the damping Jm_nom K1 + Ks/phi: the runs agree closely.
TEST(FrictionFeedforward, BothFormsAgreeOnTheNominalPlant) {
  for (ControllerKind c : {kind_of<SlidingMode>(), kind_of<IntegralSlidingMode>(), kind_of<SuperTwisting>()}) {
    Scenario s = with(c);
    const SimResult measured = simulate(s);
    friction_at_reference(s, true);
    const SimResult reference = simulate(s);
    ASSERT_EQ(measured.status, RunStatus::Ok);
    ASSERT_EQ(reference.status, RunStatus::Ok);
    EXPECT_NE(measured.metrics.itae_theta, reference.metrics.itae_theta) << to_string(c);  // the flag acts
    EXPECT_NEAR(reference.metrics.itae_theta, measured.metrics.itae_theta, 0.15 * measured.metrics.itae_theta) << to_string(c);
    EXPECT_NEAR(reference.metrics.final_e_q, measured.metrics.final_e_q, 1e-3) << to_string(c);
    EXPECT_NEAR(reference.metrics.max_abs_e_q, measured.metrics.max_abs_e_q, 0.05 * measured.metrics.max_abs_e_q) << to_string(c);
  }
}

// The linear part at the hold: the flag removes exactly f_nom from dT*/dOmega_m (docs/model.md
// section 10's SMC and ISMC), and the analysis sees the consequence. With a wide boundary layer
// (Ks/phi = 2e-4) and the true friction at 10 % of nominal, the measured feedforward's speed
// loop has the net damping Jm K1 + Ks/phi - (f_nom - f) < 0: the analysis calls the hold
// unstable, and a small perturbation of the hold grows in the nonlinear loop; at the reference
// speed the damping is Jm K1 + Ks/phi + f > 0: stable, and the perturbation dies out.
TEST(FrictionFeedforward, LinearAnalysisHonoursTheFlagAndMatchesTheNonlinearLoop) {
  const PlantParams<double> nom;
  for (ControllerKind c : {kind_of<SlidingMode>(), kind_of<IntegralSlidingMode>()}) {
    Scenario s = with(c);
    std::string why;
    const auto a = analysis::controller_linear_part(s, M_PI / 2, &why);
    friction_at_reference(s, true);
    const auto b = analysis::controller_linear_part(s, M_PI / 2, &why);
    ASSERT_TRUE(a && b) << why;
    EXPECT_DOUBLE_EQ(b->D(0, 0), a->D(0, 0)) << to_string(c);
    EXPECT_NEAR(a->D(0, 1) - b->D(0, 1), nom.f, 1e-18) << to_string(c);
  }

  for (ControllerKind c : {kind_of<SlidingMode>(), kind_of<IntegralSlidingMode>()}) {
    for (bool at_reference : {false, true}) {
      Scenario s = with(c);
      s.trajectory.qi[0] = s.trajectory.qf[0] = 0.0;  // hold hanging: no feedforward saturates
      s.plant[0].f = 0.1 * s.nominal[0].f;
      s.gains_of<SlidingMode>().phi = s.gains_of<IntegralSlidingMode>().phi = 100.0;
      friction_at_reference(s, at_reference);
      const analysis::LoopAnalysis la = analysis::analyze_loop(s);
      ASSERT_TRUE(la.available) << la.why_not;
      EXPECT_EQ(la.stable, at_reference) << to_string(c) << " at_reference " << at_reference << ", slowest mode "
                                         << la.slowest_time_constant << " s";
      s.simulation.t_end = 1.0;
      State x0 = equilibrium_state(s.plant[0], 0.0);
      x0[kOmega] += 1e-3;  // rad/s, well inside the boundary layer
      RunOptions o{1};
      o.initial_state = &x0;
      const SimResult r = simulate(s, o);
      ASSERT_EQ(r.status, RunStatus::Ok);
      double early = 0.0, late = 0.0;
      for (const LogRow& row : r.log) {
        if (row.t < 0.1) early = std::max(early, std::abs(row.Omega));
        if (row.t > 0.9) late = std::max(late, std::abs(row.Omega));
      }
      if (at_reference) EXPECT_LT(late, 0.1 * early) << to_string(c);
      else EXPECT_GT(late, 10.0 * early) << to_string(c);
    }
  }
}

// ---- 2. Load-torque disturbance on the link -----------------------------------------------

// Amplitudes 0 (the default, whatever the other keys say) leave the run bit-identical.
TEST(Disturbance, ZeroAmplitudesChangeNothing) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    Scenario s = with(c);
    const SimResult base = simulate(s);
    s.disturbance.step_time = 0.5;
    s.disturbance.sine_frequency = 7.0;
    s.disturbance.sine_start = 0.2;
    const SimResult same = simulate(s);
    EXPECT_EQ(base.metrics.itae_theta, same.metrics.itae_theta);
    EXPECT_EQ(base.metrics.final_e_q, same.metrics.final_e_q);
    EXPECT_EQ(base.metrics.tv_voltage, same.metrics.tv_voltage);
  }
}

// A step d on the link at the final hold, under a cascade PI whose speed integral holds the
// motor at theta_ref = N qf: the link comes to rest where K (qf - q) - m1 g l1 sin q + d = 0
// (docs/model.md section 1 at rest), solved here by bisection. The link gets some viscous friction b1
// so that it settles (b1 does not move the equilibrium). Both signs of d, both integrators.
TEST(Disturbance, StepMovesTheStaticEquilibriumOfTheLink) {
  for (double d : {0.8, -1.5}) {
    for (IntegratorKind integrator : {IntegratorKind::Rk4, IntegratorKind::Cvode}) {
      Scenario s = with(kind_of<CascadePi>());
      s.plant[0].b1 = 0.05;
      s.simulation.integrator = integrator;
      s.simulation.t_end = integrator == IntegratorKind::Rk4 ? 30.0 : 12.0;
      s.disturbance.step_time = 2.00005;  // between two samples: the integrators split there
      s.disturbance.step_amplitude = d;
      const SimResult r = simulate(s, {100});
      ASSERT_EQ(r.status, RunStatus::Ok) << r.message;
      const PlantParams<double>& p = s.plant[0];
      const double qf = s.trajectory.qf[0];
      const double q_eq = bisect([&](double q) { return p.K * (qf - q) - p.m1 * kGravity * p.l1 * std::sin(q) + d; }, 0.0, 3.0);
      const double q_without = bisect([&](double q) { return p.K * (qf - q) - p.m1 * kGravity * p.l1 * std::sin(q); }, 0.0, 3.0);
      ASSERT_GT(std::abs(q_eq - q_without), 0.01);  // the step moves it measurably
      const LogRow& last = r.log.back();
      EXPECT_NEAR(last.theta, p.N * qf, integrator == IntegratorKind::Rk4 ? 1e-4 : 2e-3);  // the motor is held
      EXPECT_NEAR(last.q, q_eq, integrator == IntegratorKind::Rk4 ? 1e-5 : 1e-4) << "d " << d;
      EXPECT_NEAR(-r.metrics.final_e_q, q_eq - qf, integrator == IntegratorKind::Rk4 ? 1e-5 : 1e-4);
    }
  }
}

// RK4 and CVODE agree with a sine and a step acting: the disturbance enters both right-hand
// sides, at their own times. The step falls between two samples, or on one (1.5 s, which k Ts
// misses by a rounding error).
TEST(Disturbance, Rk4AgreesWithCvodeUnderASineAndAStep) {
  struct Case { ControllerKind c; double step_time; };
  for (const Case& k : {Case{kind_of<CascadePi>(), 1.23456}, Case{kind_of<CascadePi>(), 1.5},
                        Case{kind_of<SlidingMode>(), 1.23456}, Case{kind_of<SlidingMode>(), 1.5}}) {
    Scenario s = with(k.c);
    s.disturbance.sine_amplitude = 0.5;
    s.disturbance.sine_frequency = 7.0;
    s.disturbance.sine_start = 0.3;
    s.disturbance.step_amplitude = -0.3;
    s.disturbance.step_time = k.step_time;
    const SimResult rk4 = simulate(s, {1});
    s.simulation.integrator = IntegratorKind::Cvode;
    const SimResult cvode = simulate(s, {1});
    ASSERT_EQ(cvode.status, RunStatus::Ok) << cvode.message;
    ASSERT_EQ(rk4.log.size(), cvode.log.size());
    double d = 0.0;
    for (std::size_t i = 0; i < rk4.log.size(); ++i) d = std::max(d, std::abs(rk4.log[i].q - cvode.log[i].q));
    EXPECT_LT(d, 1e-7) << to_string(k.c) << " step at " << k.step_time;
    // and the disturbance does act: the link angle moves by far more than that
    const SimResult quiet = simulate(with(k.c), {1});
    double moved = 0.0;
    for (std::size_t i = 0; i < rk4.log.size(); ++i) moved = std::max(moved, std::abs(rk4.log[i].q - quiet.log[i].q));
    EXPECT_GT(moved, 1e-3) << to_string(k.c);
  }
}

// The sine: in the first sample after sine_start the link accelerates by d(t)/J1 on top of its
// undisturbed motion, with phase 0 at sine_start: the difference of w between a disturbed and an
// undisturbed run over one sample of the hold is the integral of d/J1.
TEST(Disturbance, SineStartsWithPhaseZeroAndActsOnTheLink) {
  Scenario s = with(kind_of<CascadePi>());
  s.simulation.t_end = 1.5;
  s.disturbance.sine_amplitude = 2.0;
  s.disturbance.sine_frequency = 50.0;
  s.disturbance.sine_start = 1.2;  // a sample instant
  const SimResult quiet = simulate(with(kind_of<CascadePi>()), {1});
  const SimResult r = simulate(s, {1});
  const long k = std::lround(1.2 / s.simulation.Ts);
  EXPECT_NEAR(r.log[static_cast<std::size_t>(k)].w, quiet.log[static_cast<std::size_t>(k)].w, 1e-14);  // nothing before
  const double Ts = s.simulation.Ts, w = 2 * M_PI * 50.0;
  const double expected = 2.0 * (1 - std::cos(w * Ts)) / w / s.plant[0].J1;  // ∫0^Ts d(t)/J1 dt
  const double got = r.log[static_cast<std::size_t>(k + 1)].w - quiet.log[static_cast<std::size_t>(k + 1)].w;
  EXPECT_NEAR(got, expected, 0.02 * expected);
}

// The arm: the step acts on the joint disturbance.joint names, and the arm's static
// equilibrium under the PI holding both motors is K_j (qf_j - q_j) = G_j(q) - d_j (docs/model.md
// section 8's G for n = 2), solved here by Newton's method.
TEST(Disturbance, ArmJointGetsTheStepAtItsEquilibrium) {
  Scenario s = load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml",
                             {"plant.b1=[0.5, 0.1]", "simulation.t_end=25.0", "disturbance.joint=2",
                              "disturbance.step_amplitude=0.4", "disturbance.step_time=2.0"});
  const SimResult r = simulate(s, {1000});
  ASSERT_EQ(r.status, RunStatus::Ok) << r.message;
  const PlantParams<double>&p1 = s.plant[0], &p2 = s.plant[1];
  const double qf1 = s.trajectory.qf[0], qf2 = s.trajectory.qf[1], d2 = 0.4, g = kGravity;
  auto residual = [&](double q1, double q2, double d) {
    const double G1 = (p1.m1 * p1.l1 + p2.m1 * p1.a) * g * std::sin(q1) + p2.m1 * p2.l1 * g * std::sin(q1 + q2);
    const double G2 = p2.m1 * p2.l1 * g * std::sin(q1 + q2);
    return std::array<double, 2>{p1.K * (qf1 - q1) - G1, p2.K * (qf2 - q2) - G2 + d};
  };
  auto solve = [&](double d) {
    double q1 = qf1, q2 = qf2;
    for (int it = 0; it < 50; ++it) {
      const auto f = residual(q1, q2, d);
      const double h = 1e-7;
      const auto f1 = residual(q1 + h, q2, d), f2 = residual(q1, q2 + h, d);
      const double a = (f1[0] - f[0]) / h, b = (f2[0] - f[0]) / h, c = (f1[1] - f[1]) / h, e = (f2[1] - f[1]) / h;
      const double det = a * e - b * c;
      q1 -= (e * f[0] - b * f[1]) / det;
      q2 -= (a * f[1] - c * f[0]) / det;
    }
    return std::array<double, 2>{q1, q2};
  };
  const auto eq = solve(d2), eq0 = solve(0.0);
  ASSERT_GT(std::abs(eq[1] - eq0[1]), 0.005);
  const LogRow& j1 = r.log[r.log.size() - 2];
  const LogRow& j2 = r.log.back();
  EXPECT_NEAR(j1.q, eq[0], 1e-4);
  EXPECT_NEAR(j2.q, eq[1], 1e-4);

  s.disturbance.joint = 1;  // the same step on the other joint: a different equilibrium
  const SimResult other = simulate(s, {1000});
  EXPECT_GT(std::abs(other.log.back().q - j2.q), 1e-3);
}

TEST(Disturbance, BadValuesAreRefusedNamingTheKey) {
  EXPECT_NE(error_of({"disturbance.joint=2"}).find("disturbance.joint must be in [1, plant.joints = 1], got 2"), std::string::npos);
  EXPECT_NE(error_of({"disturbance.joint=0"}).find("disturbance.joint must be in [1, 6], got 0"), std::string::npos);
  EXPECT_NE(error_of({"disturbance.step_time=-1"}).find("disturbance.step_time must be >= 0, got -1"), std::string::npos);
  EXPECT_NE(error_of({"disturbance.sine_frequency=-2"}).find("disturbance.sine_frequency must be >= 0"), std::string::npos);
  EXPECT_NE(error_of({"disturbance.sine_frequency=6000"}).find("disturbance.sine_frequency must be < the Nyquist frequency"),
            std::string::npos);
  EXPECT_NE(error_of({"disturbance.step_amplitude=nan"}).find("disturbance.step_amplitude must be finite"), std::string::npos);
  EXPECT_NE(error_of({"disturbance.step_amplitude=1", "disturbance.step_time=3"}).find("disturbance.step_time must be <= simulation.t_end"),
            std::string::npos);
  EXPECT_NE(error_of({"disturbance.step_amplitude=\"big\""}).find("disturbance.step_amplitude must be a number"), std::string::npos);
  EXPECT_EQ(error_of({"disturbance.step_time=3"}), "");  // no step: its time is not checked against t_end
}

// The disturbance is part of the scenario: config.toml (to_toml) writes it and reads it back.
TEST(Disturbance, ConfigRoundTripReplaysIt) {
  const Config c = load_config(std::nullopt, {"disturbance.step_amplitude=0.25", "disturbance.step_time=1.5",
                                              "disturbance.sine_amplitude=0.1", "disturbance.sine_frequency=3.5",
                                              "disturbance.sine_start=0.75"});
  const Config back = load_config_text(to_toml(c), "config.toml");
  const LinkDisturbance& d = back.scenario.disturbance;
  EXPECT_EQ(d.step_amplitude, 0.25);
  EXPECT_EQ(d.step_time, 1.5);
  EXPECT_EQ(d.sine_amplitude, 0.1);
  EXPECT_EQ(d.sine_frequency, 3.5);
  EXPECT_EQ(d.sine_start, 0.75);
  EXPECT_EQ(simulate(back.scenario).metrics.itae_theta, simulate(c.scenario).metrics.itae_theta);
}

// ---- 3. Residual vibration -----------------------------------------------------------------

// A lightly damped link swinging freely about q = 0 with its motor held still (a motor inertia
// so large that neither the controller nor the spring moves it): q = a e^{-s t} (cos wd t +
// s/wd sin wd t), s = b1/(2 J1), wd² = (K + m1 g l1)/J1 - s². The metric is the RMS of that
// about its mean over the samples of [tf, t_end], evaluated here from the formula.
TEST(ResidualVibration, FreeDecayingSwingHasTheRmsOfItsFormula) {
  Scenario s = with(kind_of<CascadePi>());
  s.trajectory.qi[0] = s.trajectory.qf[0] = 0.0;
  s.trajectory.tf = 0.5;
  s.plant[0].Jm = 1e4;
  s.plant[0].b1 = 0.01;
  State x0 = equilibrium_state(s.plant[0], 0.0);
  const double a = 0.01;
  x0[kQ] = a;
  RunOptions o;
  o.initial_state = &x0;
  const SimResult r = simulate(s, o);
  ASSERT_EQ(r.status, RunStatus::Ok);
  const PlantParams<double>& p = s.plant[0];
  const double sigma = p.b1 / (2 * p.J1);
  const double wd = std::sqrt((p.K + p.m1 * kGravity * p.l1) / p.J1 - sigma * sigma);
  double sum = 0, sum2 = 0;
  long count = 0;
  const long n = s.sample_count();
  for (long k = std::lround(0.5 / s.simulation.Ts); k <= n; ++k) {
    const double t = static_cast<double>(k) * s.simulation.Ts;
    const double q = a * std::exp(-sigma * t) * (std::cos(wd * t) + sigma / wd * std::sin(wd * t));
    sum += q, sum2 += q * q, ++count;
  }
  const double mean = sum / static_cast<double>(count);
  const double expected = std::sqrt(sum2 / static_cast<double>(count) - mean * mean);
  ASSERT_GT(expected, 1e-3);
  EXPECT_NEAR(r.metrics.residual_vibration, expected, 0.005 * expected);
}

namespace {
// The RMS about the mean, two-pass, over the hold's samples (t >= tf) of a logged signal.
double hold_rms(const SimResult& r, double tf, double (*signal)(const LogRow&)) {
  std::vector<double> hold;
  for (const LogRow& row : r.log)
    if (row.t >= tf - 1e-9) hold.push_back(signal(row));
  double mean = 0;
  for (double v : hold) mean += v;
  mean /= static_cast<double>(hold.size());
  double var = 0;
  for (double v : hold) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(hold.size()));
}
}  // namespace

// The default runs against a two-pass computation from their own trajectory logs. A stiff link
// (K 2000x) no longer rings: it moves as its motor does, q = theta/N, so its residual vibration
// is the motor's own residual motion referred to the link (what is left of the motor's settling,
// the PI's slow integral mode), a few per cent of the flexible link's or less.
TEST(ResidualVibration, MatchesTheLogAndAStiffLinkFollowsItsMotor) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    Scenario s = with(c);
    const double tf = s.trajectory.tf, N = s.plant[0].N;
    const SimResult r = simulate(s, {1});
    const double from_log = hold_rms(r, tf, [](const LogRow& row) { return row.q; });
    EXPECT_NEAR(r.metrics.residual_vibration, from_log, 1e-9 * from_log) << to_string(c);
    EXPECT_GT(from_log, 5e-4) << to_string(c);  // the default link rings (docs/model.md section 6)

    s.plant[0].K = s.nominal[0].K = 1e5;
    const SimResult stiff = simulate(s, {1});
    ASSERT_EQ(stiff.status, RunStatus::Ok) << to_string(c);
    const double motor = hold_rms(stiff, tf, [](const LogRow& row) { return row.theta; }) / N;
    EXPECT_NEAR(stiff.metrics.residual_vibration, motor, 0.01 * motor) << to_string(c);
    EXPECT_LT(stiff.metrics.residual_vibration, 0.05 * r.metrics.residual_vibration) << to_string(c);
  }
}

// An arm's residual vibration is its worst joint's.
TEST(ResidualVibration, ArmTakesTheWorstJoint) {
  const Scenario s = load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml");
  const SimResult r = simulate(s);
  ASSERT_EQ(r.joint_metrics.size(), 2u);
  EXPECT_EQ(r.metrics.residual_vibration,
            std::max(r.joint_metrics[0].residual_vibration, r.joint_metrics[1].residual_vibration));
  EXPECT_GT(r.metrics.residual_vibration, 0.0);
}

// Available as a weight, a constraint and a spec; the defaults leave it out.
TEST(ResidualVibration, IsATuningAndSpecKeyOffByDefault) {
  const std::size_t i = metric_index("residual_vibration");
  ASSERT_LT(i, kMetricInfo.size());
  const Config c = load_config(std::nullopt, {});
  EXPECT_EQ(c.tuning.weights[i], 0.0);
  EXPECT_FALSE(c.tuning.constraints[i]);
  EXPECT_FALSE(c.robustness.spec[i]);
  const Config set = load_config(std::nullopt, {"tuning.cost.residual_vibration=10", "tuning.constraints.residual_vibration=1e-3",
                                                "spec.residual_vibration=2e-3"});
  EXPECT_EQ(set.tuning.weights[i], 10.0);
  EXPECT_EQ(*set.tuning.constraints[i], 1e-3);
  EXPECT_EQ(*set.robustness.spec[i], 2e-3);
  EXPECT_NE(error_of({"spec.residual_vibration=-1"}).find("spec.residual_vibration must be > 0"), std::string::npos);
}
