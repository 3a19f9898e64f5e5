// Control laws of docs/model.md section 4 and the reference values of section 6.
#include <gtest/gtest.h>

#include <cmath>

#include "fjtune/config.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

Scenario defaults(ControllerKind c) {
  Scenario s;
  s.controller = c;
  return s;
}

double final_motor_error(const SimResult& r, double N) {
  return std::abs(r.log.back().theta_ref - r.log.back().theta) / N;
}

}  // namespace

TEST(Controllers, DefaultsReproduceMODELTable) {
  struct Row { ControllerKind c; double itae_theta, tv_voltage, final_e_q; };
  for (const Row& row : {Row{kind_of<CascadePi>(), 1.712e-4, 22.46, 0.0502},
                         Row{kind_of<SlidingMode>(), 3.165e-5, 23.62, 0.0496}}) {
    const SimResult r = simulate(defaults(row.c));
    ASSERT_EQ(r.status, RunStatus::Ok);
    EXPECT_EQ(r.samples, 20001);
    // docs/model.md prints four significant figures: 0.1 % of the value, plus half its last digit.
    EXPECT_NEAR(r.metrics.itae_theta, row.itae_theta, 1e-3 * row.itae_theta) << to_string(row.c);
    EXPECT_NEAR(r.metrics.tv_voltage, row.tv_voltage, 1e-3 * row.tv_voltage) << to_string(row.c);
    EXPECT_NEAR(r.metrics.final_e_q, row.final_e_q, 1e-3 * row.final_e_q + 5e-5) << to_string(row.c);
  }
}

TEST(Controllers, LinkKeepsTheStaticDeflectionUnlessCompensated) {
  const PlantParams<double> p;
  const double deflection = p.m1 * kGravity * p.l1 / p.K;  // at qf = pi/2
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    Scenario s = defaults(c);
    s.simulation.t_end = 3.0;
    const SimResult plain = simulate(s);
    EXPECT_NEAR(plain.metrics.final_e_q, deflection, 0.01 * deflection + 3e-3);
    s.gains_of<CascadePi>().deflection_comp = s.gains_of<SlidingMode>().deflection_comp = true;
    const SimResult comp = simulate(s);
    EXPECT_LT(std::abs(comp.metrics.final_e_q), 0.1 * deflection) << to_string(c);
  }
}

TEST(Controllers, SmcWithoutLoadEstimateAndLargeKsStillTracks) {
  Scenario s = defaults(kind_of<SlidingMode>());
  s.gains_of<SlidingMode>().load_comp = false;
  const SimResult weak = simulate(s, {1});
  s.gains_of<SlidingMode>().Ks = 0.2;
  const SimResult strong = simulate(s, {1});
  ASSERT_EQ(strong.status, RunStatus::Ok);
  const SimResult nominal = simulate(defaults(kind_of<SlidingMode>()), {1});
  // Without the load estimate the default Ks cannot hold the load; ten times Ks can.
  EXPECT_GT(final_motor_error(weak, s.plant[0].N), 10 * final_motor_error(strong, s.plant[0].N));
  EXPECT_LT(strong.metrics.itae_theta, 1e-3 * weak.metrics.itae_theta);
  EXPECT_LT(strong.metrics.itae_theta, 10.0 * nominal.metrics.itae_theta);
  EXPECT_LT(strong.metrics.max_abs_e_q, 1.05 * nominal.metrics.max_abs_e_q);
  EXPECT_LT(final_motor_error(strong, s.plant[0].N), 1e-3);
}

TEST(Controllers, SlidingConditionHoldsOutsideTheBoundaryLayer) {
  // Reaching phase: the motor starts 0.2 rad (link side) behind a constant reference.
  const PlantParams<double> p;
  const SlidingMode::Gains g;
  const DriveLimits d;
  const double Ts = 1e-4;
  SlidingMode smc(g, p, d);
  CurrentLoop current(CurrentLoopGains{}, p, d, Ts);
  const MotorReference ref{p.N * 0.2, 0.0, 0.0};
  State x = equilibrium_state(p, 0.0);
  double S_previous = NAN;
  int reaching_samples = 0;
  for (int k = 0; k < 20000; ++k) {
    const Measurement m{x[kQ], x[kTheta], x[kOmega], x[kI]};
    const double T = smc.torque({ref, m, gravity_torque(p, m.theta / p.N), {}, 0.0});
    const double S = smc.surface();
    if (k > 10 && std::abs(S_previous) > g.phi) {  // after the current has built up (1 ms)
      EXPECT_LT(S_previous * (S - S_previous) / Ts, 0.0) << "k = " << k << ", S = " << S;
      ++reaching_samples;
    }
    if (std::abs(S) <= g.phi && k > 10) break;
    S_previous = S;
    rk4_step(x, current.voltage(T / p.Kt, m), Ts, 1, p);
  }
  EXPECT_GT(reaching_samples, 100);
  EXPECT_LE(std::abs(smc.surface()), g.phi);  // and it reached the layer
}

// The PI's speed integral under the clamping rule (docs/model.md section 4), with kp_theta = 0 so
// that e = Omega_ref, a torque limit of 1 N m and ki_omega Ts = 0.2.
TEST(Controllers, ClampingAntiWindupFreezesTheIntegralInSaturation) {
  PlantParams<double> nom;
  const DriveLimits limits{24.0, 1.0 / nom.Kt};
  CascadePi pi({0.0, 5.0, 0.2, false}, nom, limits, 1.0);
  ControlInput in{};
  // Saturated, error pushing further into saturation: the integral stays.
  in.r.Omega = 1.0;
  EXPECT_EQ(pi.torque(in), 1.0);
  EXPECT_EQ(pi.states()[0], 0.0);
  // Saturated (u = -5 + 10) but the error pulls back (e u < 0): the integral moves.
  pi.set_states({10.0});
  in.r.Omega = -1.0;
  EXPECT_EQ(pi.torque(in), 1.0);
  EXPECT_DOUBLE_EQ(pi.states()[0], 9.8);
  // Unsaturated: it integrates.
  pi.set_states({0.0});
  in.r.Omega = 0.1;
  EXPECT_DOUBLE_EQ(pi.torque(in), 0.5);
  EXPECT_DOUBLE_EQ(pi.states()[0], 0.02);
}

TEST(Controllers, MismatchChangesThePlantAndLeavesTheNominalModelAlone) {
  const Scenario s = load_scenario(std::nullopt, {"plant.Jm=2e-5", "controller.type=\"smc\""});
  EXPECT_EQ(s.plant[0].Jm, 2e-5);
  EXPECT_EQ(s.nominal[0].Jm, 1e-5);
  const Scenario n = load_scenario(std::nullopt, {"nominal.m1=1.2"});
  EXPECT_EQ(n.plant[0].m1, 0.8619);
  EXPECT_EQ(n.nominal[0].m1, 1.2);
  const SimResult mismatched = simulate(s);
  const SimResult matched = simulate(defaults(kind_of<SlidingMode>()));
  EXPECT_GT(std::abs(mismatched.metrics.itae_theta - matched.metrics.itae_theta), 1e-3 * matched.metrics.itae_theta);
}
