// Sensors (quantisation, filtered differences, seeded noise) and the metrics of docs/model.md section 6.
#include <gtest/gtest.h>

#include <cmath>

#include "fjtune/metrics.hpp"
#include "fjtune/random.hpp"
#include "fjtune/sensors.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

TEST(Sensors, IdealByDefault) {
  Sensors s(SensorOptions{}, 1e-4);
  State x;
  x << 0.1, 0.2, 7.3, -4.0, 1.5;
  const Measurement m = s.measure(x);
  EXPECT_EQ(m.q, 0.1);
  EXPECT_EQ(m.theta, 7.3);
  EXPECT_EQ(m.Omega, -4.0);
  EXPECT_EQ(m.I, 1.5);
}

TEST(Sensors, EncodersQuantiseToWholeCounts) {
  SensorOptions o;
  o.motor_counts = 4096;
  o.link_counts = 1 << 17;
  Sensors s(o, 1e-4);
  const double motor_step = 2 * M_PI / 4096, link_step = 2 * M_PI / (1 << 17);
  for (double theta : {0.0, 1e-4, 3.14159, -2.5, 100.0}) {
    State x;
    x << theta / 74, 0, theta, 0, 0;
    const Measurement m = s.measure(x);
    const double counts = m.theta / motor_step;
    EXPECT_NEAR(counts, std::round(counts), 1e-6);
    EXPECT_LE(m.theta, theta + 1e-12);
    EXPECT_GT(m.theta, theta - motor_step);
    EXPECT_LE(m.q, theta / 74 + 1e-12);
    EXPECT_GT(m.q, theta / 74 - link_step);
  }
}

TEST(Sensors, EncoderDifferenceSpeedConvergesToTheTrueSpeed) {
  SensorOptions o;
  o.motor_counts = 10000;
  o.speed = SpeedSensing::EncoderDifference;
  o.speed_filter_hz = 200;
  const double Ts = 1e-4, Omega = 50.0;
  Sensors s(o, Ts);
  State x = State::Zero();
  double last = 0;
  for (int k = 0; k < 2000; ++k) {
    x[kTheta] = Omega * k * Ts;
    x[kOmega] = Omega;
    last = s.measure(x).Omega;
  }
  EXPECT_NEAR(last, Omega, 0.05 * Omega);  // within the ripple of one count per sample
}

TEST(Sensors, NoiseIsSeededAndHasTheRequestedSpread) {
  SensorOptions o;
  o.current_noise_std = 0.05;
  o.speed_noise_std = 2.0;
  o.seed = 7;
  auto draw = [&](std::uint64_t seed) {
    o.seed = seed;
    Sensors s(o, 1e-4);
    std::vector<double> e;
    const State x = State::Zero();
    for (int k = 0; k < 20000; ++k) e.push_back(s.measure(x).I);
    return e;
  };
  const std::vector<double> a = draw(7), b = draw(7), c = draw(8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  double mean = 0, var = 0;
  for (double v : a) mean += v / a.size();
  for (double v : a) var += (v - mean) * (v - mean) / (a.size() - 1);
  EXPECT_NEAR(mean, 0.0, 4 * 0.05 / std::sqrt(a.size()));
  EXPECT_NEAR(std::sqrt(var), 0.05, 0.05 * 0.03);
}

TEST(Sensors, NoisyMeasurementsChangeTheRunAndReproduceWithTheSeed) {
  Scenario s;
  s.sensors.current_noise_std = 0.02;
  const SimResult a = simulate(s), b = simulate(s);
  s.sensors.seed = 2;
  const SimResult c = simulate(s);
  const SimResult ideal = simulate(Scenario{});
  EXPECT_EQ(a.metrics.tv_voltage, b.metrics.tv_voltage);
  EXPECT_NE(a.metrics.tv_voltage, c.metrics.tv_voltage);
  EXPECT_GT(a.metrics.tv_voltage, 2 * ideal.metrics.tv_voltage);  // noise shows as chattering
}

TEST(Metrics, SumsMatchClosedForms) {
  // Constant link error c over n = 100 samples, alternating voltage, current 2 A.
  const double Ts = 0.01, c = 0.1, N = 10, R = 0.5;
  const long n = 100;
  MetricsAccumulator acc(Ts, N, R, 0.0, 1.0, 0.5);
  for (long k = 0; k <= n; ++k) {
    const double t = k * Ts;
    acc.add({t, 1.0, 1.0 - c, N * 1.0, N * (1.0 - 2 * c), 2.0, (k % 2) ? 3.0 : -1.0}, k == n);
  }
  const Metrics m = acc.result();
  EXPECT_NEAR(m.iae_q, c * n * Ts, 1e-12);
  EXPECT_NEAR(m.ise_q, c * c * n * Ts, 1e-12);
  EXPECT_NEAR(m.itae_q, c * Ts * Ts * n * (n - 1) / 2.0, 1e-12);
  EXPECT_NEAR(m.itae_theta, 2 * c * Ts * Ts * n * (n - 1) / 2.0, 1e-12);
  EXPECT_NEAR(m.max_abs_e_q, c, 1e-12);
  EXPECT_NEAR(m.final_e_q, c, 1e-12);
  EXPECT_EQ(m.overshoot, 0.0);
  EXPECT_NEAR(m.settling_time, n * Ts + Ts, 1e-12);  // never inside the 2 % band
  EXPECT_EQ(m.peak_current, 2.0);
  EXPECT_NEAR(m.rms_current, 2.0, 1e-12);
  EXPECT_EQ(m.peak_voltage, 3.0);
  EXPECT_NEAR(m.tv_voltage, 4.0 * n, 1e-9);
  EXPECT_NEAR(m.copper_energy, R * 4.0 * n * Ts, 1e-12);
  EXPECT_NEAR(m.residual_vibration, 0.0, 1e-7);  // q is constant over the hold
}

TEST(Metrics, OvershootAndSettlingOfAMoveDownwards) {
  // qi = 1 -> qf = 0: q passes 0 to -0.1 (10 % overshoot), then settles at k = 50.
  const double Ts = 0.01;
  MetricsAccumulator acc(Ts, 1.0, 1.0, 1.0, 0.0, 0.3);  // the move ends at k = 30
  for (long k = 0; k <= 100; ++k) {
    const double q = k < 30 ? 1.0 - k / 30.0 : (k < 50 ? -0.1 : -0.01);
    acc.add({k * Ts, 0.0, q, 0.0, 0.0, 0.0, 0.0}, k == 100);
  }
  const Metrics m = acc.result();
  EXPECT_NEAR(m.overshoot, 0.1, 1e-12);
  EXPECT_NEAR(m.settling_time, 49 * Ts + Ts, 1e-12);
  // The hold, k = 30 … 100: 20 samples at -0.1, 51 at -0.01. The RMS about the mean of a
  // two-level signal is |a - b| sqrt(p (1 - p)), p the fraction at one level.
  const double p = 20.0 / 71.0;
  EXPECT_NEAR(m.residual_vibration, 0.09 * std::sqrt(p * (1 - p)), 1e-12);
}

TEST(Random, UniformAndGaussianMoments) {
  Rng r(42);
  double s1 = 0, s2 = 0, u = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double g = r.gaussian();
    s1 += g;
    s2 += g * g;
    u += r.uniform();
  }
  EXPECT_NEAR(s1 / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
  EXPECT_NEAR(u / n, 0.5, 0.005);
  EXPECT_NE(Rng(42, 0).next(), Rng(42, 1).next());  // streams differ
}
