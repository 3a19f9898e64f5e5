// Link-side control, docs/model.md section 12: the sfb's LQR design against the section's printed
// gains, the link-speed estimate, the flat inverse at rest, the laws' linear parts from their own
// sample maps, the reference values of 12.11 (runs and margins), and the batches.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "fjtune/analysis.hpp"
#include "fjtune/batch.hpp"
#include "fjtune/simulator.hpp"
#include "printed.hpp"

using namespace fjtune;

namespace {

Scenario link_scenario(ControllerKind kind) {
  Scenario sc;
  sc.controller = kind;
  return sc;
}

Scenario pdg_scenario(double Ki_q = 30.0) {
  Scenario sc = link_scenario(kind_of<PdGravity>());
  sc.gains_of<PdGravity>().Ki_q = Ki_q;
  return sc;
}

void mismatch(Scenario& sc) {  // docs/model.md 12.11: the true plant K -25 %, m1 +30 %, f -30 %
  sc.plant[0].K *= 0.75;
  sc.plant[0].m1 *= 1.3;
  sc.plant[0].f *= 0.7;
}

void print_run(const char* label, const SimResult& r, const analysis::LoopAnalysis& a) {
  std::printf("[ link     ] %s: final_e_q %.6g, itae_q %.6g, residual_vibration %.6g, tv_voltage %.6g, peak_current %.6g; "
              "PM %.6g deg, GM %.6g, Ms %.6g\n",
              label, r.metrics.final_e_q, r.metrics.itae_q, r.metrics.residual_vibration, r.metrics.tv_voltage,
              r.metrics.peak_current, a.phase_margin_deg.value_or(NAN), a.gain_margin.value_or(NAN), a.Ms);
}

struct Row {
  const char *final_e_q, *itae_q, *residual_vibration, *tv_voltage, *peak_current, *pm, *gm, *ms;
};

void expect_row(const Scenario& sc, const Row& row, const std::string& label) {
  const SimResult r = simulate(sc);
  ASSERT_EQ(r.status, RunStatus::Ok) << r.message;
  const analysis::LoopAnalysis a = analysis::analyze_loop(sc);
  ASSERT_TRUE(a.available) << a.why_not;
  print_run(label.c_str(), r, a);
  EXPECT_TRUE(a.stable) << label;
  expect_printed(r.metrics.final_e_q, row.final_e_q, label + " final_e_q");
  expect_printed(r.metrics.itae_q, row.itae_q, label + " itae_q");
  expect_printed(r.metrics.residual_vibration, row.residual_vibration, label + " residual_vibration");
  expect_printed(r.metrics.tv_voltage, row.tv_voltage, label + " tv_voltage");
  expect_printed(r.metrics.peak_current, row.peak_current, label + " peak_current");
  ASSERT_TRUE(a.phase_margin_deg && a.gain_margin) << label;
  expect_printed(*a.phase_margin_deg, row.pm, label + " PM", 1e-3);
  expect_printed(*a.gain_margin, row.gm, label + " GM", 1e-3);
  expect_printed(a.Ms, row.ms, label + " Ms", 1e-3);
}

}  // namespace

TEST(LinkControl, SfbLqrGainsAreMODELsPrintedOnes) {
  const PlantParams<double> nom;
  const std::array<double, 5> at_half_pi = sfb_lqr_gains(nom, M_PI / 2, 1e-4, {});
  const std::array<double, 5> expected{-2.11859, 0.0317709, 0.119104, 7.69410e-4, 99.6153};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(at_half_pi[i], expected[i], 5e-6 * std::abs(expected[i])) << "k[" << i << "]";
  const std::array<double, 5> at_3pi_4 = sfb_lqr_gains(nom, 3 * M_PI / 4, 1e-4, {});
  const std::array<double, 5> expected_3pi_4{-2.04708, 0.0342163, 0.122716, 7.87987e-4, 99.6060};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(at_3pi_4[i], expected_3pi_4[i], 5e-6 * std::abs(expected_3pi_4[i])) << "k[" << i << "]";
  // q_z = 0: the 4-state design, no integral gain.
  LqrWeights no_integral;
  no_integral.q_z = 0.0;
  EXPECT_EQ(sfb_lqr_gains(nom, M_PI / 2, 1e-4, no_integral)[4], 0.0);
  // The joint-torque reading of 12.5: -k_q/K = 0.042 N m per link N m.
  EXPECT_NEAR(-at_half_pi[0] / nom.K, 0.042, 5e-4);
}

TEST(LinkControl, TheDesignPointDefaultsToTheTargetAndExplicitGainsBypassIt) {
  const PlantParams<double> nom;
  StateFeedback::Gains g;
  const JointTarget target{3 * M_PI / 4, std::nullopt};
  EXPECT_EQ(StateFeedback::resolved_gains(g, nom, 1e-4, target), sfb_lqr_gains(nom, 3 * M_PI / 4, 1e-4, {}));
  g.design_q = M_PI / 2;
  EXPECT_EQ(StateFeedback::resolved_gains(g, nom, 1e-4, target), sfb_lqr_gains(nom, M_PI / 2, 1e-4, {}));
  g.k = std::array<double, 5>{1, 2, 3, 4, 5};
  EXPECT_EQ(StateFeedback::resolved_gains(g, nom, 1e-4, target), (std::array<double, 5>{1, 2, 3, 4, 5}));
}

TEST(LinkControl, LinkSpeedEstimateStartsAtRestAndFollowsARamp) {
  const double Ts = 1e-4;
  LinkSpeedEstimate est(100.0, Ts);
  EXPECT_DOUBLE_EQ(est.gain(), 1.0 - std::exp(-2.0 * M_PI * 100.0 * Ts));
  EXPECT_EQ(est.update(0.7), 0.0);  // q_m,-1 = q_m,0, w_m,-1 = 0
  double w = 0.0;
  for (int k = 1; k <= 2000; ++k) w = est.update(0.7 + 2.0 * k * Ts);  // a ramp of 2 rad/s
  EXPECT_NEAR(w, 2.0, 1e-9);
  est.reset();
  EXPECT_EQ(est.update(5.0), 0.0);
}

TEST(LinkControl, TheFlatInverseAtRestIsTheStaticEquilibrium) {
  const PlantParams<double> nom;
  for (double q : {0.0, 0.4, M_PI / 2, 2.5}) {
    const ReferenceSample rest{q, 0, 0, 0, 0};
    const State x = equilibrium_state(nom, q);
    for (const FlatReference& f : {flat_inverse(rest, nom), quasi_static_inverse(rest, nom)}) {
      EXPECT_NEAR(f.theta, x[kTheta], 1e-12 * std::abs(x[kTheta]) + 1e-15);
      EXPECT_EQ(f.Omega, 0.0);
      EXPECT_EQ(f.dOmega, 0.0);
      EXPECT_NEAR(f.torque, nom.Kt * x[kI], 1e-15 + 1e-12 * std::abs(nom.Kt * x[kI]));
    }
  }
  // Along the move, the quasi-static inverse is the flat one without the inertial deflection.
  const ReferenceSample r = Trajectory(TrajectorySpec{}).at(0.3);
  const FlatReference f = flat_inverse(r, nom), d = quasi_static_inverse(r, nom);
  EXPECT_NEAR(f.theta - d.theta, nom.N * nom.J1 * r.a / nom.K, 1e-12);
}

TEST(LinkControl, LinearPartsFromTheLawsOwnSampleMapsAreTheHandDerivedOnes) {
  // pdg: T* = -Kp theta - Kd Omega + Ki_q z, z+ = z - Ts q (inputs q, theta, Omega); without
  // the integral no state at all.
  Scenario sc = pdg_scenario();
  const PdGravity::Gains& g = sc.gains_of<PdGravity>();
  std::string why;
  const auto pdg = analysis::controller_linear_part(sc, M_PI / 2, &why);
  ASSERT_TRUE(pdg) << why;
  ASSERT_EQ(pdg->states(), 1);
  EXPECT_NEAR(pdg->A(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(pdg->B(0, 0), -sc.simulation.Ts, 1e-18);
  EXPECT_EQ(pdg->B(0, 1), 0.0);
  EXPECT_EQ(pdg->B(0, 2), 0.0);
  EXPECT_NEAR(pdg->C(0, 0), g.Ki_q, 1e-12);
  EXPECT_EQ(pdg->D(0, 0), 0.0);
  EXPECT_NEAR(pdg->D(0, 1), -g.Kp, 1e-15);
  EXPECT_NEAR(pdg->D(0, 2), -g.Kd, 1e-15);
  EXPECT_EQ(analysis::controller_linear_part(pdg_scenario(0.0), M_PI / 2, &why)->states(), 0);

  // sfb: w_m = (1 - a) w_prev + (a/Ts)(q - q_prev); T* = -k_q q - k_w w_m - k_th theta - k_Om Omega + k_z z.
  Scenario s = link_scenario(kind_of<StateFeedback>());
  const auto k = StateFeedback::resolved_gains(s.gains_of<StateFeedback>(), s.nominal[0], s.simulation.Ts, {M_PI / 2, std::nullopt});
  const auto c = analysis::controller_linear_part(s, M_PI / 2, &why);
  ASSERT_TRUE(c) << why;
  ASSERT_EQ(c->states(), 3);  // q_m,k-1, w_m,k-1, z
  const double Ts = s.simulation.Ts, a = 1.0 - std::exp(-2.0 * M_PI * 100.0 * Ts);
  Eigen::MatrixXd A(3, 3), B(3, 3), C(1, 3), D(1, 3);
  A << 0, 0, 0, -a / Ts, 1 - a, 0, 0, 0, 1;
  B << 1, 0, 0, a / Ts, 0, 0, -Ts, 0, 0;
  C << k[1] * a / Ts, -k[1] * (1 - a), k[4];
  D << -k[0] - k[1] * a / Ts, -k[2], -k[3];
  EXPECT_LT((c->A - A).norm(), 1e-9 * A.norm());
  EXPECT_LT((c->B - B).norm(), 1e-9 * B.norm());
  EXPECT_LT((c->C - C).norm(), 1e-9 * C.norm());
  EXPECT_LT((c->D - D).norm(), 1e-9 * D.norm());

  // composite (12.6, 12.8): T* = J_r (-kd_q w_m - kp_q q + ki_q z) + g'(qf)/(eta N) q + Kf (N w_m - Omega),
  // the same filter states; g(q_m) contributes g'(qf)/(eta N) on q.
  Scenario sp = link_scenario(kind_of<Composite>());
  const Composite::Gains& gc = sp.gains_of<Composite>();
  const PlantParams<double>& nom = sp.nominal[0];
  for (double q_hold : {M_PI / 2, 1.0}) {
    const auto cc = analysis::controller_linear_part(sp, q_hold, &why);
    ASSERT_TRUE(cc) << why;
    ASSERT_EQ(cc->states(), 3);
    const double J_r = nom.Jm * nom.N + nom.J1 / (nom.eta * nom.N);
    const double dw = -J_r * gc.kd_q + gc.Kf * nom.N;  // dT*/dw_m
    const double dg = nom.m1 * kGravity * nom.l1 * std::cos(q_hold) / (nom.eta * nom.N);
    Eigen::MatrixXd Cc(1, 3), Dc(1, 3);
    Cc << -dw * a / Ts, dw * (1 - a), J_r * gc.ki_q;
    Dc << dw * a / Ts - J_r * gc.kp_q + dg, 0.0, -gc.Kf;
    EXPECT_LT((cc->A - A).norm(), 1e-9 * A.norm());
    EXPECT_LT((cc->B - B).norm(), 1e-9 * B.norm());
    EXPECT_LT((cc->C - Cc).norm(), 1e-9 * Cc.norm()) << cc->C;
    EXPECT_LT((cc->D - Dc).norm(), 1e-9 * Dc.norm()) << cc->D;
  }
}

// docs/model.md 12.11, the table's rows of the laws built here.
TEST(LinkControl, PdgReproducesMODELsReferenceRow) {
  expect_row(pdg_scenario(), {"-4.94e-6", "4.19e-4", "4.18e-4", "24.2", "6.39", "70.4", "4.1", "1.33"}, "pdg");
}

TEST(LinkControl, PdgWithoutTheIntegralReproducesMODELsReferenceRow) {
  expect_row(pdg_scenario(0.0), {"-1.85e-5", "5.58e-4", "3.15e-4", "24.1", "6.40", "84.2", "501", "1.13"}, "pdg, Ki_q = 0");
}

TEST(LinkControl, SfbReproducesMODELsReferenceRow) {
  expect_row(link_scenario(kind_of<StateFeedback>()), {"-1.5e-8", "1.10e-4", "2.52e-4", "28.3", "6.39", "63.8", "258", "1.02"}, "sfb");
}

TEST(LinkControl, CompositeReproducesMODELsReferenceRow) {
  expect_row(link_scenario(kind_of<Composite>()), {"-1.39e-4", "2.10e-3", "1.23e-3", "25.9", "6.40", "39.3", "6.6", "1.70"},
             "composite");
}

// 12.6: the gain margin sits at 7.3 Hz (12.11); with the 100 Hz speed filter the least-damped
// closed-loop mode has a damping ratio of 0.13; without Kf the link PD is unstable
// (non-collocated), and the linear analysis and the nonlinear loop agree on it.
TEST(LinkControl, CompositeNeedsItsFastPartAndItsLeastDampedModeIsMODELs) {
  Scenario sc = link_scenario(kind_of<Composite>());
  const analysis::LoopAnalysis a = analysis::analyze_loop(sc);
  ASSERT_TRUE(a.available) << a.why_not;
  ASSERT_TRUE(a.phase_crossover_hz);
  EXPECT_NEAR(*a.phase_crossover_hz, 7.3, 0.05);
  const Eigen::VectorXcd z = a.closed_loop.eigenvalues();
  double least = 1.0;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    const std::complex<double> s = std::log(z(i)) / sc.simulation.Ts;  // the continuous-time pole
    if (std::abs(s.imag()) < 1e-9 || std::abs(z(i)) < 1e-6) continue;  // real, or a delay state at the origin
    least = std::min(least, -s.real() / std::abs(s));
  }
  EXPECT_NEAR(least, 0.13, 0.005);
  sc.gains_of<Composite>().Kf = 0.0;
  EXPECT_FALSE(analysis::analyze_loop(sc).stable);
  const SimResult r = simulate(sc);
  EXPECT_GT(r.metrics.residual_vibration, 100 * 1.23e-3);  // it rings instead of settling
}

TEST(LinkControl, WhatAnImplementationMustReachAtTheDefaults) {
  for (const Scenario& sc : {pdg_scenario(), link_scenario(kind_of<StateFeedback>())}) {
    const SimResult r = simulate(sc);
    const analysis::LoopAnalysis a = analysis::analyze_loop(sc);
    const std::string name = to_string(sc.controller);
    EXPECT_LE(std::abs(r.metrics.final_e_q), 1e-4) << name;
    EXPECT_LE(r.metrics.itae_q, 1e-3) << name;
    EXPECT_LE(r.metrics.residual_vibration, 5e-4) << name;
    EXPECT_TRUE(a.stable) << name;
    EXPECT_LE(a.Ms, 2.0) << name;
  }
  // composite: |final_e_q| <= 1e-3 with Ms <= 2.
  const Scenario sc = link_scenario(kind_of<Composite>());
  EXPECT_LE(std::abs(simulate(sc).metrics.final_e_q), 1e-3);
  const analysis::LoopAnalysis a = analysis::analyze_loop(sc);
  EXPECT_TRUE(a.stable);
  EXPECT_LE(a.Ms, 2.0);
}

TEST(LinkControl, UnderTheMismatchTheLinkStillReachesItsTarget) {
  struct Case {
    Scenario sc;
    const char *final_e_q, *ms;
  };
  std::vector<Case> cases{{pdg_scenario(), "1.1e-5", "1.68"},
                          {pdg_scenario(0.0), "0.041", "1.22"},
                          {link_scenario(kind_of<StateFeedback>()), "-2e-11", "1.07"},
                          {link_scenario(kind_of<Composite>()), "1.2e-5", "1.94"}};
  for (Case& c : cases) {
    mismatch(c.sc);
    const SimResult r = simulate(c.sc);
    const analysis::LoopAnalysis a = analysis::analyze_loop(c.sc);
    const std::string label = to_string(c.sc.controller) + (c.sc.controller == kind_of<PdGravity>() && c.sc.gains_of<PdGravity>().Ki_q == 0.0 ? ", Ki_q = 0" : "") + ", mismatch";
    print_run(label.c_str(), r, a);
    ASSERT_EQ(r.status, RunStatus::Ok) << label;
    expect_printed(r.metrics.final_e_q, c.final_e_q, label + " final_e_q");
    expect_printed(a.Ms, c.ms, label + " Ms", 1e-3);
    if (std::string(c.final_e_q) != "0.041") {  // the regulator without integral keeps an error
      EXPECT_LE(std::abs(r.metrics.final_e_q), 1e-3) << label;
      EXPECT_LE(a.Ms, 2.0) << label;
    }
  }
}

TEST(LinkControl, QuantisedEncodersKeepTheLinkErrorsSmall) {
  struct Case {
    Scenario sc;
    const char *final_e_q, *tv_voltage;
  };
  std::vector<Case> cases{{pdg_scenario(), "-3.3e-5", "27"},
                          {link_scenario(kind_of<StateFeedback>()), "-7.8e-6", "453"},
                          {link_scenario(kind_of<Composite>()), nullptr, "2807"}};
  for (Case& c : cases) {
    // docs/model.md's "16384 / 131072 counts" are the motor's and the link's: the other way round
    // gives final_e_q -2.2e-4 and tv_voltage 4303 V for sfb.
    c.sc.sensors.motor_counts = 16384;
    c.sc.sensors.link_counts = 131072;
    const SimResult r = simulate(c.sc);
    const analysis::LoopAnalysis a = analysis::analyze_loop(c.sc);
    const std::string label = to_string(c.sc.controller) + ", quantised";
    print_run(label.c_str(), r, a);
    ASSERT_EQ(r.status, RunStatus::Ok) << label;
    expect_printed(r.metrics.tv_voltage, c.tv_voltage, label + " tv_voltage", 1e-3);
    if (!c.final_e_q) continue;  // 12.11 prints no quantised final_e_q for the composite law
    expect_printed(r.metrics.final_e_q, c.final_e_q, label + " final_e_q", 1e-3);
    EXPECT_LE(std::abs(r.metrics.final_e_q), 1e-4) << label;
  }
}

TEST(LinkControl, SepticTrajectoryKeepsTheMotorReferencesContinuous) {
  // 12.1: with the septic the flat inverse's theta_r and Omega_r do not step at the ends.
  const PlantParams<double> nom;
  TrajectorySpec spec;
  spec.type = TrajectoryType::Septic;
  spec.tf = 1.25;
  const Trajectory tr(spec);
  const double h = 1e-9;
  for (double t : {0.0, spec.tf}) {
    const FlatReference before = flat_inverse(tr.at(t - h), nom), after = flat_inverse(tr.at(t + h), nom);
    EXPECT_NEAR(before.theta, after.theta, 1e-6);
    EXPECT_NEAR(before.Omega, after.Omega, 1e-5);
  }
  Scenario sc = link_scenario(kind_of<StateFeedback>());
  sc.trajectory = spec;
  const SimResult r = simulate(sc);
  ASSERT_EQ(r.status, RunStatus::Ok);
  EXPECT_LE(r.metrics.peak_current, sc.drive.Imax);
  EXPECT_LE(std::abs(r.metrics.final_e_q), 1e-4);
}

TEST(LinkControl, TheLogCarriesTheLinkMeasurementsAndTheIntegral) {
  Scenario sc = link_scenario(kind_of<StateFeedback>());
  const SimResult r = simulate(sc, {1});
  ASSERT_EQ(r.status, RunStatus::Ok);
  EXPECT_TRUE(r.link_measurements);
  ASSERT_EQ(r.channels.size(), 1u);
  EXPECT_EQ(r.channels[0].name, "z");
  EXPECT_EQ(r.log[0].w_m, 0.0);  // at rest
  // w_m follows the link speed during the move (the 100 Hz filter lags by about 1.6 ms).
  const LogRow& mid = r.log[5000];
  EXPECT_NEAR(mid.w_m, mid.w, 0.01 * std::abs(mid.w));
  EXPECT_EQ(mid.q_m, mid.q);
  EXPECT_FALSE(simulate(Scenario{}).link_measurements);
}

TEST(LinkControl, BatchesOfTheLinkLawsAreTheScalarRunsBitForBit) {
  std::vector<Scenario> sc;
  for (int i = 0; i < 6; ++i) {
    Scenario s = i % 3 == 1 ? pdg_scenario(10.0 * i) : link_scenario(i % 3 ? kind_of<Composite>() : kind_of<StateFeedback>());
    s.simulation.t_end = 1.2;
    s.plant[0].K *= 1.0 - 0.05 * i;
    if (i == 4) s.sensors.motor_counts = 16384, s.sensors.link_counts = 131072;
    sc.push_back(s);
  }
  const std::vector<SimResult> batch = simulate_many(sc, {.lanes = 4, .threads = 1, .log_every = 50});
  ASSERT_EQ(batch.size(), sc.size());
  for (std::size_t i = 0; i < sc.size(); ++i) {
    EXPECT_EQ(batchable(sc[i]), batch_available());  // in lanes where the build has them: the law's own step()
    const SimResult scalar = simulate(sc[i], {50});
    EXPECT_EQ(batch[i].status, scalar.status);
    for (const MetricInfo& m : kMetricInfo)
      EXPECT_EQ(std::memcmp(&(batch[i].metrics.*m.member), &(scalar.metrics.*m.member), sizeof(double)), 0) << i << " " << m.name;
    ASSERT_EQ(batch[i].log.size(), scalar.log.size());
    for (std::size_t k = 0; k < scalar.log.size(); ++k)
      ASSERT_EQ(std::memcmp(&batch[i].log[k], &scalar.log[k], sizeof(LogRow)), 0) << i << " row " << k;
  }
}
