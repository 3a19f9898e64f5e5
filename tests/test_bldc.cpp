// The three-phase BLDC drive, docs/model.md section 11: the shape and Hall truths of 11.2-11.3,
// the conduction sets' sum of current derivatives and power balance (11.4), an open phase that
// the back-EMF pushes above the rail, the DC-equivalent limit against section 1 (11.8), the
// reference values of 11.8, and the keys' rules.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <string>

#include "fjtune/bldc.hpp"
#include "fjtune/error.hpp"
#include "fjtune/simulator.hpp"
#include "printed.hpp"

using namespace fjtune;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;

Scenario three_phase(ControllerKind c) {
  Scenario s;
  s.controller = c;
  s.bldc.enabled = true;
  return s;
}

TEST(Bldc, ShapeAndHallTableOfTheModel) {
  const BldcResolved m = resolve(BldcMachine{}, PlantParams<double>{});
  EXPECT_NEAR(emf_shape(m, 15 * kDeg), 0.5, 1e-12);
  EXPECT_NEAR(emf_shape(m, 345 * kDeg), -0.5, 1e-12);
  EXPECT_DOUBLE_EQ(emf_shape(m, 90 * kDeg), 1.0);
  EXPECT_DOUBLE_EQ(emf_shape(m, 270 * kDeg), -1.0);
  EXPECT_NEAR(emf_shape(m, 180 * kDeg), 0.0, 1e-12);
  // Halls: Ha high on [30, 210), Hb on [150, 330), Hc on [270, 90): the sectors at their centres.
  for (int s = 0; s < 6; ++s) {
    const double centre = (60.0 + 60.0 * s) * kDeg;
    EXPECT_EQ(hall_sector(centre), s);
    EXPECT_EQ(hall_sector(centre + 2 * kPi * 3), s);
    EXPECT_EQ(hall_sector(centre - 2 * kPi * 5), s);
    const auto& ph = kSectorPhases[static_cast<std::size_t>(s)];
    // On the sector's centre, p is on its +1 top and q on its -1 top.
    EXPECT_DOUBLE_EQ(emf_shape(m, centre - ph[0] * 2 * kPi / 3), 1.0) << "sector " << s;
    EXPECT_DOUBLE_EQ(emf_shape(m, centre - ph[1] * 2 * kPi / 3), -1.0) << "sector " << s;
  }
  EXPECT_EQ(hall_sector(30 * kDeg), 0);
  EXPECT_EQ(hall_sector(29.999 * kDeg), 5);
  // The square wave (flat_width = pi) and the sinusoid.
  BldcMachine square;
  square.flat_width = kPi;
  const BldcResolved q = resolve(square, PlantParams<double>{});
  EXPECT_DOUBLE_EQ(emf_shape(q, 1 * kDeg), 1.0);
  EXPECT_DOUBLE_EQ(emf_shape(q, 181 * kDeg), -1.0);
  BldcMachine sinus;
  sinus.emf_shape = EmfShape::Sinusoidal;
  EXPECT_NEAR(emf_shape(resolve(sinus, PlantParams<double>{}), 1.0), std::sin(1.0), 1e-15);
}

TEST(Bldc, DefaultsSplitSectionOnesWindingAndFollowIt) {
  PlantParams<double> p;
  const BldcResolved r = resolve(BldcMachine{}, p);
  EXPECT_DOUBLE_EQ(r.Rph, 0.3125);
  EXPECT_DOUBLE_EQ(r.Lp, 0.7975e-3);
  EXPECT_DOUBLE_EQ(r.ke, 0.0191);
  EXPECT_DOUBLE_EQ(r.kt, 0.0191);
  p.R = 1.0;
  BldcMachine m;
  m.M = -1e-4;
  m.kt_ph = 0.02;
  const PlantParams<double> dc = dc_equivalent(m, p);
  EXPECT_DOUBLE_EQ(dc.R, 1.0);
  EXPECT_NEAR(dc.L, p.L, 1e-18);  // Ls = L/2 + M, so Ls - M = L/2 whatever M is
  EXPECT_DOUBLE_EQ(dc.Kt, 0.04);
  EXPECT_DOUBLE_EQ(dc.KE, p.KE);
}

// Every conduction set keeps the currents summing to zero, and with kt = ke the power balance
// sum v i = Rph sum i^2 + Lp sum i i' + Te Omega holds (11.4).
TEST(Bldc, ConductionSetsConserveCurrentAndPower) {
  Scenario s = three_phase(kind_of<CascadePi>());
  BldcDrive d(s);
  const BldcResolved m = resolve(s.bldc, s.plant[0]);
  const BldcDrive::Full y{0.3, 0.1, 2.17, 40.0, 1.5, -0.4, -1.1};
  const std::array<double, 3> v{17.0, 3.0, 24.0};
  const std::array<std::array<bool, 3>, 2> sets{{{true, true, true}, {true, false, true}}};
  for (const auto& c : sets) {
    BldcDrive::Full z = y;
    if (!c[1]) z = {0.3, 0.1, 2.17, 40.0, 1.2, 0.0, -1.2};
    const BldcDrive::Full dz = d.derivative(z, c, v);
    EXPECT_NEAR(dz[4] + dz[5] + dz[6], 0.0, 1e-9 * std::abs(dz[4]));
    double vi = 0, ri = 0, li = 0;
    for (int x = 0; x < 3; ++x) {
      vi += v[x] * z[4 + x] * (c[x] ? 1 : 0);
      ri += m.Rph * z[4 + x] * z[4 + x];
      li += m.Lp * z[4 + x] * dz[4 + x];
    }
    EXPECT_NEAR(vi, ri + li + d.torque(z) * z[3], 1e-9 * std::abs(vi)) << "set " << c[0] << c[1] << c[2];
  }
  // At most one leg: no current flows and none starts.
  const BldcDrive::Full d1 = d.derivative({0, 0, 1, 10, 0, 0, 0}, {true, false, false}, v);
  EXPECT_EQ(d1[4], 0.0);
  EXPECT_EQ(d1[5], 0.0);
  EXPECT_EQ(d1[6], 0.0);
}

// 11.8: "an open phase pushed above the rail by its back-EMF starts conducting with a negative
// current" (and below the rail, with a positive one). No current anywhere, averaged control at
// V = 0 (the pair's legs at Vdc/2), and the motor spun so fast that the off phase's back-EMF
// passes Vdc/2: at theta_e = 35 deg (sector 0, pair a-b) phase c is near its +1 top, F = 0.83, so
// e_c = ±24 V. A 10 us sample keeps the sector.
TEST(Bldc, AnOpenPhaseBeyondTheRailStartsConductingThroughItsDiode) {
  for (const double speed : {1500.0, -1500.0}) {
    Scenario s = three_phase(kind_of<CascadePi>());
    s.simulation.Ts = 1e-5;
    BldcDrive d(s);
    State x = State::Zero();
    x[kTheta] = 35 * kDeg / s.bldc.p;
    x[kOmega] = speed;
    d.start(x);
    ASSERT_EQ(d.sector(), 0);
    ASSERT_EQ(d.full_state()[6], 0.0);
    d.sample(0.0, 0.0, false);
    const BldcDrive::Full& y = d.full_state();
    EXPECT_EQ(d.sector(), 0) << "still in sector 0 after one sample";
    if (speed > 0) EXPECT_LT(y[6], -1e-3) << "above the upper rail: the upper diode, a negative current";
    else EXPECT_GT(y[6], 1e-3) << "below the lower rail: the lower diode, a positive current";
    EXPECT_NEAR(y[4] + y[5] + y[6], 0.0, 1e-12);
  }
  // At the sector's centre the off phase's back-EMF is 0: it stays open.
  const Scenario s = three_phase(kind_of<CascadePi>());
  BldcDrive d(s);
  State x = State::Zero();
  x[kTheta] = 60 * kDeg / s.bldc.p;
  x[kOmega] = 1.0;
  d.start(x);
  d.sample(0.0, 0.0, false);
  EXPECT_EQ(d.full_state()[6], 0.0);
}

// The DC-equivalent limit of 11.8: ideal commutation and a square back-EMF are section 1
// integrated by RK4 at h = Ts / n_fast.
TEST(Bldc, IdealCommutationWithSquareEmfIsSectionOne) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    Scenario s = three_phase(c);
    s.bldc.flat_width = kPi;
    s.inverter.commutation = Commutation::Ideal;
    Scenario dc;
    dc.controller = c;
    dc.simulation.n_sub = s.inverter.n_fast;
    RunOptions o;
    o.log_every = 1;
    const SimResult a = simulate(s, o), b = simulate(dc, o);
    ASSERT_EQ(a.status, RunStatus::Ok) << a.message;
    ASSERT_EQ(a.log.size(), b.log.size());
    double worst = 0;
    for (std::size_t k = 0; k < a.log.size(); ++k) worst = std::max(worst, std::abs(a.log[k].q - b.log[k].q));
    EXPECT_LT(worst, 1e-12) << to_string(c);
    EXPECT_NEAR(a.metrics.itae_theta, b.metrics.itae_theta, 1e-11 * b.metrics.itae_theta) << to_string(c);
    EXPECT_NEAR(a.metrics.copper_energy, b.metrics.copper_energy, 1e-9 * b.metrics.copper_energy);
    ASSERT_TRUE(a.drive);
    EXPECT_GT(a.drive->commutations, 400);
  }
}

struct Reference {
  const char* what;
  ControllerKind controller;
  CurrentControl control;
  CurrentSensing sensing;
  Commutation commutation;
  double flat_width;
  const char *itae_theta, *tv_voltage, *final_e_q, *torque_ripple6;
};

// 11.8's table at the defaults (p = 4, 120 degrees, n_fast = 20, Ts = 1e-4, 2 s).
TEST(Bldc, ReferenceValuesOfTheModel) {
  const double trapezoid = 2 * kPi / 3;
  const Reference rows[] = {
      {"PI, averaged, pair", kind_of<CascadePi>(), CurrentControl::Averaged, CurrentSensing::Pair, Commutation::Diode, trapezoid,
       "1.630e-4", "10734", "0.05013", "0.01093"},
      {"SMC, averaged, pair", kind_of<SlidingMode>(), CurrentControl::Averaged, CurrentSensing::Pair, Commutation::Diode, trapezoid,
       "1.157e-4", "10813", "0.04952", "0.01223"},
      {"PI, averaged, rectified", kind_of<CascadePi>(), CurrentControl::Averaged, CurrentSensing::Rectified, Commutation::Diode,
       trapezoid, "1.743e-4", "6466", "0.05026", "0.03433"},
      {"SMC, ideal, square", kind_of<SlidingMode>(), CurrentControl::Averaged, CurrentSensing::Pair, Commutation::Ideal, kPi,
       "3.165e-5", "23.62", "0.04960", "0"},
  };
  for (const Reference& r : rows) {
    Scenario s = three_phase(r.controller);
    s.inverter.current_control = r.control;
    s.inverter.current_sensing = r.sensing;
    s.inverter.commutation = r.commutation;
    s.bldc.flat_width = r.flat_width;
    const SimResult res = simulate(s);
    ASSERT_EQ(res.status, RunStatus::Ok) << r.what << ": " << res.message;
    ASSERT_TRUE(res.drive);
    expect_printed(res.metrics.itae_theta, r.itae_theta, std::string(r.what) + " itae_theta");
    expect_printed(res.metrics.tv_voltage, r.tv_voltage, std::string(r.what) + " tv_voltage");
    expect_printed(res.metrics.final_e_q, r.final_e_q, std::string(r.what) + " final_e_q");
    if (r.flat_width < kPi) expect_printed(res.drive->torque_ripple6, r.torque_ripple6, std::string(r.what) + " torque_ripple6");
    else EXPECT_LT(res.drive->torque_ripple6, 1e-7) << r.what;
  }
}

// Hysteresis: 11.8's SMC row (a comparator decision moved by one fine step changes the switching
// pattern, so the mechanical values are compared to their printed digits and the count to 0.5 %).
TEST(Bldc, HysteresisReferenceOfTheModel) {
  Scenario s = three_phase(kind_of<SlidingMode>());
  s.inverter.current_control = CurrentControl::Hysteresis;
  const SimResult res = simulate(s);
  ASSERT_EQ(res.status, RunStatus::Ok) << res.message;
  ASSERT_TRUE(res.drive);
  expect_printed(res.metrics.itae_theta, "3.800e-5", "itae_theta");
  expect_printed(res.metrics.final_e_q, "0.04964", "final_e_q");
  EXPECT_NEAR(res.metrics.tv_voltage, 47642, 0.005 * 47642);
  EXPECT_NEAR(res.drive->torque_ripple6, 0.00240, 0.00005);
  EXPECT_NEAR(static_cast<double>(res.drive->switch_count), 153193, 0.005 * 153193);
  EXPECT_NEAR(res.drive->f_sw_mean, 38.3e3, 0.005 * 38.3e3);
}

TEST(Bldc, KeysAreRefusedWhereTheDriveCannotRun) {
  const auto refused = [](Scenario s, const char* key) {
    try {
      validate(s);
      ADD_FAILURE() << "accepted; expected a refusal naming " << key;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  Scenario s = three_phase(kind_of<CascadePi>());
  EXPECT_NO_THROW(validate(s));
  Scenario a = s;
  a.simulation.integrator = IntegratorKind::Cvode;
  refused(a, "simulation.integrator");
  a = s;
  a.simulation.n_sub = 2;
  refused(a, "simulation.n_sub");
  a = s;
  a.bldc.M = 0.8e-3;
  a.bldc.Ls = 0.8e-3;
  refused(a, "plant.bldc.Ls");
  a = s;
  a.bldc.flat_width = 4.0;
  refused(a, "plant.bldc.flat_width");
  a = s;
  a.inverter.dead_steps = 2;
  refused(a, "drive.dead_steps");
  a = s;
  a.inverter.band = 0;
  refused(a, "drive.band");
  a = s;
  a.joints = 2;
  a.plant[1].J1 = a.nominal[1].J1 = 1.0;
  refused(a, "plant.bldc.enabled");
  // Off, none of the keys is read.
  Scenario off;
  off.bldc.flat_width = 4.0;
  off.inverter.dead_steps = 3;
  EXPECT_NO_THROW(validate(off));
}

}  // namespace
