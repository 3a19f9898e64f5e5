// docs/model.md section 9's motor friction (Coulomb + Stribeck) and current sensor (gain, offset,
// delay): the law against hand values, its derivatives, the reference row of section 9, the
// sensor's sequence, the linearisation at rest, and the random draws of earlier parameters.
#include <gtest/gtest.h>

#include <ceres/jet.h>

#include <cmath>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/random.hpp"
#include "fjtune/sensors.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/uncertainty.hpp"

namespace fjtune {
namespace {

PlantParams<double> with_friction(double Tc, double Tst, double omega_s) {
  PlantParams<double> p;
  p.Tc = Tc, p.Tst = Tst, p.omega_s = omega_s;
  return p;
}

TEST(FrictionSensor, FrictionLawIsSectionNinesFormula) {
  const PlantParams<double> viscous;
  for (double Om : {-300.0, -1.0, 0.0, 0.02, 5.0, 250.0}) EXPECT_EQ(motor_friction(viscous, Om), viscous.f * Om);  // bit for bit
  const PlantParams<double> p = with_friction(0.01, 0.005, 20.0);
  // By hand: at Omega = omega_s the Stribeck excess is Tst/e, and tanh(20/0.05) = 1 to 1e-300.
  EXPECT_NEAR(motor_friction(p, 20.0), p.f * 20.0 + 0.01 + 0.005 / std::exp(1.0), 1e-15);
  EXPECT_NEAR(motor_friction(p, -20.0), -motor_friction(p, 20.0), 1e-15);  // odd
  EXPECT_EQ(motor_friction(p, 0.0), 0.0);
  // Inside the smoothing band: tanh(0.025/0.05) = tanh(0.5).
  const double x = 0.025 / 20.0;
  EXPECT_NEAR(motor_friction(p, 0.025), p.f * 0.025 + (0.01 + 0.005 * std::exp(-x * x)) * std::tanh(0.5), 1e-16);
  // Far above omega_s the breakaway excess has gone: Coulomb alone.
  EXPECT_NEAR(motor_friction(p, 200.0) - p.f * 200.0, 0.01, 1e-12);
  // Its slope at rest, with double parameters and a differentiated speed (the linear analysis's
  // form): f + (Tc + Tst) / omega_c.
  EXPECT_NEAR(motor_friction(p, ceres::Jet<double, 1>(0.0, 0)).v[0], p.f + 0.015 / 0.05, 1e-15);
}

TEST(FrictionSensor, AFreeCoulombTermAtZeroIsDifferentiated) {
  // A Jet Tc at 0 with a derivative must carry d friction / d Tc = tanh(Omega / omega_c): a
  // parameter whose default is 0 is identifiable only if the model sees it at 0.
  using J = ceres::Jet<double, 2>;
  PlantParams<J> p = PlantParams<double>{}.cast<J>();
  p.Tc = J(0.0, 0);
  p.Tst = J(0.0, 1);
  for (double Om : {-3.0, 0.01, 0.04, 7.0}) {
    const J F = motor_friction(p, J(Om));
    EXPECT_DOUBLE_EQ(F.a, p.f.a * Om);
    EXPECT_NEAR(F.v[0], std::tanh(Om / 0.05), 1e-15);
    EXPECT_NEAR(F.v[1], std::exp(-(Om / 10.0) * (Om / 10.0)) * std::tanh(Om / 0.05), 1e-15);
  }
  // Without derivatives on Tc and Tst the law is f Omega, derivative and all.
  PlantParams<J> q = PlantParams<double>{}.cast<J>();
  q.f = J(q.f.a, 0);
  const J F = motor_friction(q, J(3.0));
  EXPECT_EQ(F.a, q.f.a * 3.0);
  EXPECT_EQ(F.v[0], 3.0);
}

TEST(FrictionSensor, PiWithFrictionReproducesSectionNinesReferenceRow) {
  // docs/model.md section 9: PI at the defaults, true plant with Tc = 0.01, Tst = 0.005, omega_s = 20.
  const Scenario s = load_scenario(std::nullopt, {"plant.Tc=0.01", "plant.Tst=0.005", "plant.omega_s=20"});
  ASSERT_EQ(s.nominal[0].Tc, 0.0);  // the controllers do not know it
  const SimResult r = simulate(s);
  ASSERT_EQ(r.status, RunStatus::Ok) << r.message;
  EXPECT_NEAR(r.metrics.itae_theta, 1.990e-4, 1e-3 * 1.990e-4);
  EXPECT_NEAR(r.metrics.tv_voltage, 22.09, 1e-3 * 22.09);
  EXPECT_NEAR(r.metrics.final_e_q, 0.04851, 1e-3 * 0.04851 + 5e-5);
  // And friction the model has not got costs tracking: the ideal plant's ITAE is lower.
  EXPECT_LT(simulate(load_scenario(std::nullopt, {})).metrics.itae_theta, r.metrics.itae_theta);
}

TEST(FrictionSensor, TheSmcFeedsTheWholeNominalFrictionLawForward) {
  // With the true friction in the nominal model as well, the SMC's u_eq cancels it: the tracking
  // comes back to the friction-free run's, far closer than with the friction unknown.
  const std::vector<std::string> truth{"controller.type=smc", "plant.Tc=0.01", "plant.Tst=0.005", "plant.omega_s=20"};
  std::vector<std::string> known = truth;
  for (const char* k : {"nominal.Tc=0.01", "nominal.Tst=0.005", "nominal.omega_s=20"}) known.push_back(k);
  const double ideal = simulate(load_scenario(std::nullopt, {"controller.type=smc"})).metrics.itae_theta;
  const double unknown = simulate(load_scenario(std::nullopt, truth)).metrics.itae_theta;
  const double compensated = simulate(load_scenario(std::nullopt, known)).metrics.itae_theta;
  EXPECT_GT(unknown, 1.5 * ideal);
  EXPECT_LT(std::abs(compensated - ideal), 0.1 * (unknown - ideal));
}

TEST(FrictionSensor, PlantJacobianAtRestHasTheFrictionSlope) {
  const PlantParams<double> p = with_friction(0.01, 0.005, 20.0);
  const State x = equilibrium_state(p, 0.3);
  const auto A = plant_jacobian(x, p);
  EXPECT_NEAR(A(kOmega, kOmega), -(p.f + 0.015 / p.omega_c) / p.Jm, 1e-9 * std::abs(A(kOmega, kOmega)));
  EXPECT_NEAR(plant_jacobian(x, PlantParams<double>{})(kOmega, kOmega), -p.f / p.Jm, 1e-9 * p.f / p.Jm);
}

TEST(FrictionSensor, CurrentSensorHasGainOffsetAndDelay) {
  SensorOptions o;
  o.current_gain = 1.02, o.current_offset = 0.05, o.current_delay = 3;
  Sensors s(o, 1e-4);
  s.reset();
  for (int k = 0; k < 10; ++k) {
    const double I = 0.1 * k + 1.0;  // the true current at sample k
    const double seen = 1.0 + 0.1 * std::max(0, k - 3);  // 3 samples late, the first one before the start
    EXPECT_NEAR(s.measure(0, 0, 0, I).I, 1.02 * seen + 0.05, 1e-15) << k;
  }
  s.reset();  // a new run starts from its own initial current
  EXPECT_NEAR(s.measure(0, 0, 0, 7.0).I, 1.02 * 7.0 + 0.05, 1e-15);
  // The other channels are untouched; an ideal sensor is the identity.
  SensorOptions ideal;
  Sensors t(ideal, 1e-4);
  EXPECT_EQ(t.measure(0.1, 2.0, 3.0, 4.0).I, 4.0);
  // In the loop, the controllers see I_m and the log records it beside the true current.
  const Scenario sc = load_scenario(std::nullopt, {"sensors.current_offset=0.05", "sensors.current_delay=2"});
  const SimResult r = simulate(sc, {1});
  ASSERT_EQ(r.status, RunStatus::Ok);
  for (std::size_t k = 2; k < 50; ++k) EXPECT_NEAR(r.log[k].I_m, r.log[k - 2].I + 0.05, 1e-12) << k;
}

TEST(FrictionSensor, ConfigRefusesBadSensorAndFrictionValuesNamingTheKey) {
  const auto message = [](const std::vector<std::string>& sets) -> std::string {
    try {
      load_scenario(std::nullopt, sets);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message({"sensors.current_gain=0"}).find("sensors.current_gain"), std::string::npos);
  EXPECT_NE(message({"sensors.current_delay=65"}).find("sensors.current_delay"), std::string::npos);
  EXPECT_NE(message({"sensors.current_delay=-1"}).find("sensors.current_delay"), std::string::npos);
  EXPECT_NE(message({"plant.Tc=-0.01"}).find("plant.Tc"), std::string::npos);
  EXPECT_NE(message({"nominal.omega_c=0"}).find("nominal.omega_c"), std::string::npos);
  EXPECT_EQ(message({"sensors.current_offset=-0.05", "sensors.current_delay=64"}), "");
}

TEST(FrictionSensor, AddingTheFrictionParametersLeftEveryEarlierDrawAlone) {
  // Draw `index` of an arm, by the rule of the original fifteen parameters: per joint, per
  // parameter, one uniform then one gaussian from the draw's own stream.
  UncertaintySpec spec;
  spec.params[param_index("Tc")].range = 0.5;  // varied too: its draws come after
  for (long index : {0L, 7L}) {
    const Deltas d = sample_deltas(spec, index, 2);
    Rng rng(spec.seed, static_cast<std::uint64_t>(index) + 1);
    for (std::size_t j = 0; j < 2; ++j)
      for (std::size_t i = 0; i < kOriginalParamCount; ++i) {
        const double u = rng.uniform();
        rng.gaussian();
        const ParamUncertainty& p = spec.params[i];
        if (p.range <= 0 || kParamInfo[i].has(kTiedToKE)) continue;
        ASSERT_EQ(p.distribution, Distribution::Uniform);
        EXPECT_EQ(d.joint[j][i], p.range * (2.0 * u - 1.0)) << kParamInfo[i].name << " joint " << j + 1;
      }
    EXPECT_NE(d.joint[0][param_index("Tc")], 0.0);
  }
}

}  // namespace
}  // namespace fjtune
