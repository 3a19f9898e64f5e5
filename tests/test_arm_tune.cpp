// Tuning and robustness on the n-joint arm (docs/model.md section 8): one search over every joint's
// gains lowers the arm's cost, which is the joints' costs summed; --joint tunes one joint and
// leaves the others' gains exactly as configured; an arm's gains.json round-trips to the bit;
// the uncertainty draws are per joint, independent, within their ranges and thread independent.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/report/gains_file.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune {
namespace {

const std::string kArm = std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml";

// The default arm with a small search budget.
Config arm_config(std::vector<std::string> sets = {}) {
  for (const char* s : {"tuning.starts=1", "tuning.global_evaluations=40", "tuning.local_evaluations=30"}) sets.emplace_back(s);
  return load_config(kArm, sets);
}

// The default cost (docs/model.md section 6) of each joint's own metrics, summed.
double cost_summed_over_joints(const SimResult& r) {
  double sum = 0;
  for (const Metrics& m : r.joint_metrics) sum += m.itae_theta + 1e-6 * m.tv_voltage;
  return sum;
}

TEST(ArmTune, OneSearchOverEveryJointsGainsLowersTheSummedCost) {
  const Config c = arm_config();
  const tuning::Problem p(c, kind_of<CascadePi>(), false);
  ASSERT_EQ(p.joints(), 2);
  ASSERT_EQ(p.dimension(), 2 * CascadePi::kGains.size());  // every gain of both joints
  EXPECT_EQ(p.gain_label(0), std::string(CascadePi::kGains[0].name) + "_1");
  EXPECT_EQ(p.gain_label(1), std::string(CascadePi::kGains[0].name) + "_2");
  const tuning::TuneResult r = tuning::tune(p);
  ASSERT_EQ(r.status, tuning::TuneStatus::Ok) << r.message;
  EXPECT_LT(r.best.cost, 0.9 * r.initial.cost);
  // The tuned gains run, and the arm's cost is the joints' default costs summed.
  const SimResult before = simulate(p.scenario_with(p.initial_gains()));
  const SimResult after = simulate(p.scenario_with(r.gains));
  ASSERT_EQ(after.status, RunStatus::Ok);
  ASSERT_EQ(after.joint_metrics.size(), 2u);
  EXPECT_NEAR(r.initial.cost, cost_summed_over_joints(before), 1e-12 * r.initial.cost);
  EXPECT_NEAR(r.best.cost, cost_summed_over_joints(after), 1e-12 * r.best.cost);
  // Both joints' gains moved: the search is over the arm, not over joint 1.
  for (int j = 0; j < 2; ++j) {
    bool moved = false;
    for (std::size_t i = 0; i < p.gains().size(); ++i)
      if (p.gain_joint(i) == j) moved = moved || r.gains[i] != p.initial_gains()[i];
    EXPECT_TRUE(moved) << "joint " << j + 1;
  }
  // The stability constraint needs the one-joint analysis: not checked, and said so.
  EXPECT_NE(r.loop_unchecked.find("plant.joints = 2"), std::string::npos) << r.loop_unchecked;
  EXPECT_TRUE(r.best.loop_constraint_values.empty());
  EXPECT_EQ(r.rejected_unstable, 0);
}

TEST(ArmTune, JointTwoAloneLeavesJointOnesGainsExactlyAsConfigured) {
  const Config c = arm_config({"controller.pi.kp_theta=[123.0, 400.0]"});
  const tuning::Problem p(c, kind_of<CascadePi>(), false, nullptr, 1);
  ASSERT_EQ(p.dimension(), CascadePi::kGains.size());
  const tuning::TuneResult r = tuning::tune(p);
  ASSERT_EQ(r.status, tuning::TuneStatus::Ok) << r.message;
  EXPECT_LT(r.best.cost, r.initial.cost);
  bool joint2_moved = false;
  for (const tuning::Evaluation& e : r.history)
    for (std::size_t i = 0; i < p.gains().size(); ++i) {
      if (p.gain_joint(i) == 0) ASSERT_EQ(e.gains[i], gain(c.scenario, p.gains()[i], 0)) << p.gain_label(i);
      else joint2_moved = joint2_moved || e.gains[i] != gain(c.scenario, p.gains()[i], 1);
    }
  EXPECT_TRUE(joint2_moved);
  EXPECT_EQ(gain(p.scenario_with(r.gains), gains_of(kind_of<CascadePi>())[0], 0), 123.0);
  EXPECT_THROW(tuning::Problem(c, kind_of<CascadePi>(), false, nullptr, 2), InputError);
  EXPECT_THROW(tuning::Problem(c, kind_of<CascadePi>(), false, nullptr, -1), InputError);
}

TEST(ArmTune, TheSingleJointProblemIsUnchanged) {
  const Config c;
  const tuning::Problem p(c, kind_of<CascadePi>(), false);
  ASSERT_EQ(p.joints(), 1);
  ASSERT_EQ(p.gains().size(), CascadePi::kGains.size());
  for (std::size_t i = 0; i < p.gains().size(); ++i) {
    EXPECT_EQ(p.gain_label(i), CascadePi::kGains[i].name);
    EXPECT_EQ(p.gain_joint(i), 0);
  }
  // The robust set of one joint: the draws as before (joint 1 = the single joint's draw i).
  const std::vector<Deltas> arm = scenario_deltas(c.uncertainty, 2), one = scenario_deltas(c.uncertainty);
  ASSERT_EQ(arm.size(), one.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(arm[i].joint[0], one[i].joint[0]);
    for (std::size_t j = 1; j < kMaxJoints; ++j) EXPECT_EQ(one[i].joint[j], JointDeltas{});
  }
}

TEST(ArmTune, AnArmsGainsFileRoundTripsToTheBit) {
  const std::string text = R"({"controller": "smc", "joints": 2, "gains": {"K1": [12.5, 0.1], "Ks": [3.0, 1.0000000000000002],
                               "phi": [2.0, 0.3]}, "nominal": {"K": [50.0, 30.0]}})";
  const report::GainsFile g = report::read_gains_text(text, "arm.json");
  EXPECT_EQ(g.joints, 2);
  std::vector<std::string> sets = report::gains_as_sets(g);
  const Scenario s = load_config(kArm, sets).scenario;
  EXPECT_EQ(s.controller, kind_of<SlidingMode>());
  EXPECT_EQ(s.gains_of<SlidingMode>(1).Ks, 1.0000000000000002);
  EXPECT_EQ(s.gains_of<SlidingMode>(0).K1, 12.5);
  EXPECT_EQ(s.gains_of<SlidingMode>(1).phi, 0.3);
  EXPECT_TRUE(report::nominal_differences(g, s).empty());
  Scenario other = s;
  other.nominal[1].K = 31.0;
  ASSERT_EQ(report::nominal_differences(g, other).size(), 1u);
  EXPECT_EQ(report::nominal_differences(g, other)[0], "K_2 31 (tuned on 30)");
  EXPECT_THROW(report::check_joints(g, 1, "arm.json"), InputError);
  EXPECT_NO_THROW(report::check_joints(g, 2, "arm.json"));
  // Mixed forms or lengths are refused, naming the key.
  for (const char* bad : {R"({"controller": "pi", "gains": {"kp_theta": [1, 2], "kp_omega": 1, "ki_omega": [1, 2]}})",
                          R"({"controller": "pi", "gains": {"kp_theta": [1, 2], "kp_omega": [1, 2, 3], "ki_omega": [1, 2]}})",
                          R"({"controller": "pi", "joints": 3, "gains": {"kp_theta": [1, 2], "kp_omega": [1, 2], "ki_omega": [1, 2]}})",
                          R"({"controller": "pi", "gains": {"kp_theta": [1, -2], "kp_omega": [1, 2], "ki_omega": [1, 2]}})"}) {
    try {
      report::read_gains_text(bad, "bad.json");
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.json: gains.k"), std::string::npos) << e.what();
    }
  }
}

TEST(ArmRobustness, DrawsArePerJointIndependentAndWithinTheirRanges) {
  const UncertaintySpec us = load_config(kArm).uncertainty;
  const std::vector<UncertainParam> coords = us.coordinates(2);
  ASSERT_EQ(coords.size(), 2 * us.varied().size());
  EXPECT_EQ(coords[0].name, std::string(kParamInfo[coords[0].param].name) + "_1");
  EXPECT_EQ(coords[1].name, std::string(kParamInfo[coords[0].param].name) + "_2");
  const std::size_t K = param_index("K"), KE = param_index("KE"), Kt = param_index("Kt");
  const long n = 400;
  double s1 = 0, s2 = 0, s11 = 0, s22 = 0, s12 = 0;
  long differ = 0;
  for (long i = 0; i < n; ++i) {
    const Deltas d = sample_deltas(us, i, 2);
    EXPECT_EQ(d.joint[0], sample_deltas(us, i).joint[0]);  // joint 1 draws what the single joint draws
    for (std::size_t j = 0; j < 2; ++j) {
      EXPECT_EQ(d.joint[j][Kt], d.joint[j][KE]);  // tied joint by joint
      for (const UncertainParam& u : coords) EXPECT_LE(std::abs(d[u]), us.params[u.param].range);
    }
    EXPECT_EQ(d.joint[2], JointDeltas{});  // no third joint
    const double a = d.joint[0][K], b = d.joint[1][K];
    differ += a != b;
    s1 += a, s2 += b, s11 += a * a, s22 += b * b, s12 += a * b;
  }
  EXPECT_EQ(differ, n);
  const double cov = s12 / n - s1 / n * s2 / n;
  const double corr = cov / std::sqrt((s11 / n - s1 * s1 / n / n) * (s22 / n - s2 * s2 / n / n));
  EXPECT_LT(std::abs(corr), 0.15);  // independent: |r| ~ 1/sqrt(400) = 0.05
}

TEST(ArmRobustness, TheArmsAnalysisPerturbsEachJointAndIsThreadIndependent) {
  auto config = [](long threads) {
    std::vector<std::string> sets{"robustness.samples=6", "robustness.sweep_points=3", "robustness.worst_evaluations=10",
                                  "simulation.t_end=1.2", "trajectory.tf=1.0", fmt::format("robustness.threads={}", threads)};
    for (std::size_t i : UncertaintySpec{}.varied())
      if (kParamInfo[i].name != "K") sets.push_back(fmt::format("uncertainty.{}.range=0", kParamInfo[i].name));
    return load_config(kArm, sets);
  };
  const Config c1 = config(1), c2 = config(2);
  const std::vector<robustness::Candidate> cand{{"pi", c1.scenario}};
  const robustness::Analysis a = robustness::analyse(cand, c1), b = robustness::analyse(cand, c2);
  ASSERT_EQ(a.varied.size(), 2u);
  EXPECT_EQ(a.varied[0].name, "K_1");
  EXPECT_EQ(a.varied[1].name, "K_2");
  ASSERT_EQ(a.sweeps.size(), 2u);
  EXPECT_EQ(a.sweeps[1].param.joint, 1);
  ASSERT_EQ(a.samples, b.samples);
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    EXPECT_EQ(a.monte_carlo[0][i].cost, b.monte_carlo[0][i].cost) << i;
    EXPECT_NE(a.samples[i].joint[0][param_index("K")], a.samples[i].joint[1][param_index("K")]);
  }
  EXPECT_EQ(a.worst_cost[0].deltas, b.worst_cost[0].deltas);
  EXPECT_EQ(a.margins[0][1].upper, b.margins[0][1].upper);
  // A sweep of K_2 changes joint 2's plant only: its end differs from the nominal run.
  EXPECT_NE(a.sweeps[1].outcomes[0].front().cost, a.nominal[0].cost);
  // The envelope holds both joints: joint 2's median ends near its own qf (pi/4), not joint 1's.
  ASSERT_EQ(a.envelope.q.size(), 2u);
  EXPECT_NEAR(a.envelope.q[1][1].back(), 0.7853981633974483, 0.15);
  EXPECT_NEAR(a.envelope.q[0][1].back(), 1.5707963267948966, 0.3);
  // Perturbing joint 2's K alone is what perturb_plant does to the scenario.
  Deltas d{};
  d.joint[1][param_index("K")] = 0.2;
  Scenario s = c1.scenario;
  perturb_plant(s.plant, s.nominal, s.joints, d);
  EXPECT_EQ(s.plant[0].K, c1.scenario.nominal[0].K);
  EXPECT_DOUBLE_EQ(s.plant[1].K, 1.2 * c1.scenario.nominal[1].K);
  // The heaviest, least inertial corner of link 2 is still a physical link: J1 >= m1 l1².
  d.joint[1][param_index("m1")] = 0.5;
  d.joint[1][param_index("J1")] = -0.3;
  perturb_plant(s.plant, s.nominal, s.joints, d);
  const PlantParams<double>& n2 = c1.scenario.nominal[1];
  EXPECT_DOUBLE_EQ(s.plant[1].J1, 1.5 * n2.m1 * n2.l1 * n2.l1 + 0.7 * (n2.J1 - n2.m1 * n2.l1 * n2.l1));
  EXPECT_NO_THROW(validate(s));
}

}  // namespace
}  // namespace fjtune
