// The link-side laws on the n-joint arm, docs/model.md section 12.9: the arm's inverses against the
// single joint's (n = 1), against finite differences in time and against section 8's equilibrium;
// the sfb's design model; the closed loop holding and moving the default arm (configs/arm2.toml)
// where the motor-side laws sag by the gravity deflection; what is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "fjtune/batch.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/link_controllers.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune {
namespace {

Scenario default_arm(const std::vector<std::string>& sets = {}) {
  return load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml", sets);
}

std::array<PlantParams<double>, 2> arm_nominal() {
  const Scenario sc = default_arm();
  return {sc.nominal[0], sc.nominal[1]};
}

// Composite gains that hold the default arm (a link-cost tune of it, rounded). The single joint's
// defaults do not: their slow loop (omega = 30 rad/s) sits on the shoulder's joint mode
// (sqrt(K (1/A_11 + 1/(eta N² Jm))), about 39 rad/s), with no time-scale separation left.
const std::vector<std::string> kArmComposite{"controller.type=\"composite\"", "controller.composite.kp_q=[119.4, 9.106]",
                                             "controller.composite.kd_q=[0.6011, 560.2]", "controller.composite.ki_q=[54.04, 54.66]",
                                             "controller.composite.Kf=[3.081e-5, 2.895e-3]"};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

double max_abs_final_error(const SimResult& r) {
  double e = 0.0;
  for (const Metrics& m : r.joint_metrics) e = std::max(e, std::abs(m.final_e_q));
  return e;
}

// Relative closeness with a floor: |a - b| <= tol (|b| + floor).
::testing::AssertionResult close(double a, double b, double tol, double floor = 1.0) {
  if (std::abs(a - b) <= tol * (std::abs(b) + floor)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " vs " << b << " (difference " << a - b << ")";
}

TEST(ArmLinkControl, TheOneJointArmsInversesAreTheSingleJointsOwn) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  PlantParams<double> nom;
  nom.Tc = 0.01, nom.Tst = 0.005;  // the whole friction law of section 9 in the feedforward
  for (int trial = 0; trial < 50; ++trial) {
    const ReferenceSample r{u(rng), u(rng), 10 * u(rng), 100 * u(rng), 1000 * u(rng)};
    const FlatReference flat = arm_inverse<1>(ArmReference::Flat, {nom}, {r})[0];
    const FlatReference quasi = arm_inverse<1>(ArmReference::QuasiStatic, {nom}, {r})[0];
    const FlatReference f = flat_inverse(r, nom), d = quasi_static_inverse(r, nom);
    EXPECT_TRUE(close(flat.theta, f.theta, 1e-13)) << trial;
    EXPECT_TRUE(close(flat.Omega, f.Omega, 1e-13)) << trial;
    EXPECT_TRUE(close(flat.dOmega, f.dOmega, 1e-13)) << trial;
    EXPECT_TRUE(close(flat.torque, f.torque, 1e-13)) << trial;
    EXPECT_TRUE(close(quasi.theta, d.theta, 1e-13)) << trial;
    EXPECT_TRUE(close(quasi.Omega, d.Omega, 1e-13)) << trial;
    EXPECT_TRUE(close(quasi.dOmega, d.dOmega, 1e-13)) << trial;
    EXPECT_TRUE(close(quasi.torque, d.torque, 1e-13)) << trial;
  }
}

// Along septic moves of both joints (jerk and snap non-zero): Omega is theta's time derivative
// and dOmega Omega's (central differences), and the torque feedforward is section 8's
// A(q) a + c(q, w) + G(q) + b∘w from mass_matrix, coriolis and gravity (not links(), which the
// inverse uses).
TEST(ArmLinkControl, TheArmsInversesAreTimeDerivativesOfTheArmsModel) {
  const auto nom = arm_nominal();
  TrajectorySpec spec;
  spec.type = TrajectoryType::Septic;
  spec.tf = 1.25;
  spec.qi[0] = -0.3, spec.qi[1] = 0.4;
  spec.qf[0] = 1.4, spec.qf[1] = -0.9;
  const Trajectory t1(spec.joint(0)), t2(spec.joint(1));
  const auto at = [&](ArmReference kind, double t) { return arm_inverse<2>(kind, nom, {t1.at(t), t2.at(t)}); };
  const double h = 1e-5;
  for (const ArmReference kind : {ArmReference::Flat, ArmReference::QuasiStatic}) {
    for (const double t : {0.21, 0.55, 0.83, 1.1}) {
      const auto mid = at(kind, t), lo = at(kind, t - h), hi = at(kind, t + h);
      for (std::size_t j = 0; j < 2; ++j) {
        EXPECT_TRUE(close((hi[j].theta - lo[j].theta) / (2 * h), mid[j].Omega, 1e-7, 10.0)) << t << " joint " << j;
        EXPECT_TRUE(close((hi[j].Omega - lo[j].Omega) / (2 * h), mid[j].dOmega, 1e-6, 100.0)) << t << " joint " << j;
      }
      // The feedforward's spring torque from the model's own pieces.
      const ReferenceSample r1 = t1.at(t), r2 = t2.at(t);
      const Eigen::Vector2d q(r1.q, r2.q), w(r1.w, r2.w), a(r1.a, r2.a);
      const Eigen::Vector2d tau = ArmPlant<2>::mass_matrix<double>(nom, q) * a + ArmPlant<2>::coriolis<double>(nom, q, w) +
                                  ArmPlant<2>::gravity<double>(nom, q) + Eigen::Vector2d(nom[0].b1 * w[0], nom[1].b1 * w[1]);
      for (std::size_t j = 0; j < 2; ++j) {
        const PlantParams<double>& p = nom[j];
        const double feedforward = mid[j].torque - p.Jm * mid[j].dOmega - motor_friction(p, mid[j].Omega);
        EXPECT_TRUE(close(feedforward * p.eta * p.N, tau[static_cast<Eigen::Index>(j)], 1e-12)) << t << " joint " << j;
      }
    }
  }
}

// At rest at q both inverses are section 8's static equilibrium: theta = N (q + G(q)/K), and the
// feedforward is the torque Kt I of the equilibrium's current.
TEST(ArmLinkControl, AtRestTheArmsInversesAreItsEquilibrium) {
  const auto nom = arm_nominal();
  const Eigen::Vector2d q(1.2, -0.7);
  const auto x = ArmPlant<2>::equilibrium<double>(nom, q);
  for (const ArmReference kind : {ArmReference::Flat, ArmReference::QuasiStatic}) {
    const auto f = arm_inverse<2>(kind, nom, {ReferenceSample{q[0]}, ReferenceSample{q[1]}});
    for (int j = 0; j < 2; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      EXPECT_TRUE(close(f[jj].theta, x[ArmPlant<2>::index(kTheta, j)], 1e-14)) << j;
      EXPECT_EQ(f[jj].Omega, 0.0);
      EXPECT_TRUE(close(f[jj].torque, nom[jj].Kt * x[ArmPlant<2>::index(kI, j)], 1e-13)) << j;
    }
  }
}

// The sfb's design model of each joint (12.9): the arm's mass-matrix diagonal and gravity
// stiffness at the targets (a central difference of gravity()); for one joint, the joint's own J1
// and m1 g l1 cos q0, and the same LQR gains bit for bit.
TEST(ArmLinkControl, TheSfbDesignsEachJointOnTheArmsDiagonalAtTheTargets) {
  const auto nom = arm_nominal();
  const std::array<double, 2> q0{M_PI / 2, M_PI / 4};
  const auto models = arm_design_models<2>(nom, q0);
  const Eigen::Vector2d q(q0[0], q0[1]);
  const Eigen::Matrix2d A = ArmPlant<2>::mass_matrix<double>(nom, q);
  const double h = 1e-6;
  for (int j = 0; j < 2; ++j) {
    Eigen::Vector2d up = q, down = q;
    up[j] += h, down[j] -= h;
    const double stiffness = (ArmPlant<2>::gravity<double>(nom, up)[j] - ArmPlant<2>::gravity<double>(nom, down)[j]) / (2 * h);
    EXPECT_TRUE(close(models[static_cast<std::size_t>(j)].J1, A(j, j), 1e-14)) << j;
    EXPECT_TRUE(close(models[static_cast<std::size_t>(j)].gravity_stiffness, stiffness, 1e-8)) << j;
  }
  // The shoulder carries the elbow: more inertia and, at q1 = pi/2, q2 = pi/4, a negative
  // stiffness (the elbow's weight past the vertical) where its own link alone has none.
  EXPECT_GT(models[0].J1, nom[0].J1);
  EXPECT_LT(models[0].gravity_stiffness, 0.0);

  const PlantParams<double> one;
  const auto single = arm_design_models<1>({one}, {0.7});
  EXPECT_TRUE(close(single[0].J1, one.J1, 1e-15));
  EXPECT_TRUE(close(single[0].gravity_stiffness, one.m1 * kGravity * one.l1 * std::cos(0.7), 1e-14));
  const JointDesignModel exact{one.J1, one.m1 * kGravity * one.l1 * std::cos(0.7)};
  EXPECT_EQ(sfb_lqr_gains(one, exact, 1e-4, {}), sfb_lqr_gains(one, 0.7, 1e-4, {}));
}

// Held at rest at the target (qi = qf away from the hanging pose): pdg (its regulator, Ki_q = 0),
// sfb and composite keep the links where they are, to the current loop's start-up transient,
// because their references (composite: its rigid torque at the measured angles) hold the whole
// arm's gravity (a joint's own link alone would leave the shoulder about 0.05 rad low); the
// motor-side PI, which places the motor at N q, lets the links sag.
TEST(ArmLinkControl, TheLinkSideLawsHoldTheArmWhereTheMotorSidePiSags) {
  const std::vector<std::string> hold{"trajectory.qi=[1.2, -0.7]", "trajectory.qf=[1.2, -0.7]"};
  for (const std::string& controller : {std::string("pdg"), std::string("sfb"), std::string("composite")}) {
    std::vector<std::string> sets = controller == "composite" ? with(hold, kArmComposite) : hold;
    if (controller != "composite") sets.push_back("controller.type=\"" + controller + "\"");
    if (controller == "pdg") sets.push_back("controller.pdg.Ki_q=0");
    const SimResult r = simulate(default_arm(sets));
    ASSERT_EQ(r.status, RunStatus::Ok) << controller << ": " << r.message;
    EXPECT_LT(r.metrics.max_abs_e_q, 5e-4) << controller;  // a hundredth of the sag
  }
  std::vector<std::string> sets = hold;
  sets.push_back("controller.type=\"pi\"");
  EXPECT_GT(simulate(default_arm(sets)).metrics.max_abs_e_q, 0.05);
}

// The composite's arm form is 12.9's law, recomputed here from the log of every sample's
// measurements: v_j = a + kd_q (w - w_m) + kp_q (q - q_m) + ki_q z (z of the sample before), the
// rigid arm's torque A(q_m) v + c(q_m, w_m) + G(q_m) from section 8's mass_matrix, coriolis and
// gravity (the loop uses links()), T_s = Jm N v + F(Omega_d) + (rigid + b1 w)/(eta N), T_f =
// Kf ((N w_m - Omega_m) - (N w - Omega_d)), T* = sat(T_s + T_f).
TEST(ArmLinkControl, TheCompositesArmFormIsTheRigidArmsComputedTorque) {
  const Scenario sc = default_arm(kArmComposite);
  const SimResult r = simulate(sc, {1});
  ASSERT_EQ(r.status, RunStatus::Ok) << r.message;
  const auto nom = arm_nominal();
  const Trajectory t1(sc.trajectory.joint(0)), t2(sc.trajectory.joint(1));
  int checked = 0;
  for (const long k : {50L, 2500L, 6000L, 9000L, 12000L, 19999L}) {
    const auto row = [&](long sample, int j) { return r.log[static_cast<std::size_t>(2 * sample + j)]; };
    const std::array<ReferenceSample, 2> ref{t1.at(row(k, 0).t), t2.at(row(k, 0).t)};
    const auto d = arm_inverse<2>(ArmReference::QuasiStatic, nom, ref);
    Eigen::Vector2d q_m, w_m, v;
    for (int j = 0; j < 2; ++j) {
      const Composite::Gains& g = sc.gains_of<Composite>(j);
      const ReferenceSample& rj = ref[static_cast<std::size_t>(j)];
      q_m[j] = row(k, j).q_m, w_m[j] = row(k, j).w_m;
      v[j] = rj.a + g.kd_q * (rj.w - w_m[j]) + g.kp_q * (rj.q - q_m[j]) + g.ki_q * row(k - 1, j).channels[0];
    }
    const Eigen::Vector2d rigid = ArmPlant<2>::mass_matrix<double>(nom, q_m) * v + ArmPlant<2>::coriolis<double>(nom, q_m, w_m) +
                                  ArmPlant<2>::gravity<double>(nom, q_m);
    for (int j = 0; j < 2; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const PlantParams<double>& p = nom[jj];
      const Composite::Gains& g = sc.gains_of<Composite>(j);
      const double slow = p.Jm * p.N * v[j] + motor_friction(p, d[jj].Omega) + (rigid[j] + p.b1 * ref[jj].w) / (p.eta * p.N);
      const double fast = g.Kf * ((p.N * w_m[j] - row(k, j).Omega_m) - (p.N * ref[jj].w - d[jj].Omega));
      const double limit = p.Kt * sc.drive.Imax;
      const double expected = std::clamp(slow + fast, -limit, limit);
      EXPECT_TRUE(close(row(k, j).T_ref, expected, 1e-10, 1e-3)) << "sample " << k << " joint " << j;
      checked += std::abs(slow + fast) < limit;
    }
  }
  EXPECT_GE(checked, 10);  // all but the start of the move unsaturated: the law's value, not the limit's
}

// The default move (docs/model.md section 8's arm, true = nominal): the sfb brings both links to
// their targets (the link integral ends the last of the error), the motor-side PI leaves the
// shoulder 0.14 rad short.
TEST(ArmLinkControl, TheSfbMovesTheArmToItsTargets) {
  const SimResult sfb = simulate(default_arm({"controller.type=\"sfb\"", "simulation.t_end=6"}));
  ASSERT_EQ(sfb.status, RunStatus::Ok) << sfb.message;
  EXPECT_LT(max_abs_final_error(sfb), 1e-4);
  EXPECT_LT(sfb.metrics.max_abs_e_q, 0.03);
  const SimResult pi = simulate(default_arm({"controller.type=\"pi\"", "simulation.t_end=6"}));
  EXPECT_GT(max_abs_final_error(pi), 0.1);
}

// The arm's link-side runs are not batched (batchable(): the scalar loop), so a batch of them is
// simulate() of each, bit for bit.
TEST(ArmLinkControl, ABatchOfArmRunsIsTheScalarLoops) {
  std::vector<Scenario> scenarios{default_arm({"controller.type=\"sfb\""}), default_arm({"controller.type=\"pdg\""})};
  scenarios[1].plant[0].m1 *= 1.1;
  for (const Scenario& s : scenarios) EXPECT_FALSE(batchable(s));
  const std::vector<SimResult> batch = simulate_many(scenarios);
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const SimResult scalar = simulate(scenarios[i]);
    for (const MetricInfo& m : kMetricInfo)
      EXPECT_EQ(std::memcmp(&(batch[i].metrics.*m.member), &(scalar.metrics.*m.member), sizeof(double)), 0) << i << " " << m.name;
  }
}

TEST(ArmLinkControl, TheSfbsOneJointKeysAreRefusedOnAnArmByName) {
  const auto refused = [](const std::vector<std::string>& sets, const std::string& key) {
    try {
      default_arm(sets);
      return ::testing::AssertionFailure() << "accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      if (what.find(key) != std::string::npos && what.find("12.9") != std::string::npos) return ::testing::AssertionSuccess();
      return ::testing::AssertionFailure() << what;
    }
  };
  EXPECT_TRUE(refused({"controller.type=\"sfb\"", "controller.sfb.design_q=1.0"}, "controller.sfb.design_q"));
  EXPECT_TRUE(refused({"controller.type=\"sfb\"", "controller.sfb.k=[-2, 0.03, 0.1, 8e-4, 100]"}, "controller.sfb.k"));
  // A one-joint key of a law the run does not use is no reason to refuse.
  EXPECT_NO_THROW(default_arm({"controller.type=\"pi\"", "controller.sfb.design_q=1.0"}));
}

}  // namespace
}  // namespace fjtune
