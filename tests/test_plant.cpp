// Analytic truths of the plant (docs/model.md section 1): energy, equilibrium, natural frequencies.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "fjtune/plant.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

PlantParams<double> lossless() {
  PlantParams<double> p;
  p.R = 0.0;
  p.f = 0.0;
  p.b1 = 0.0;
  p.Ds = 0.0;
  p.eta = 1.0;
  p.KE = p.Kt;
  return p;
}

// Times of the upward zero crossings of x(t) - offset, by linear interpolation.
std::vector<double> upward_crossings(const std::vector<double>& t, const std::vector<double>& x, double offset) {
  std::vector<double> out;
  for (std::size_t i = 1; i < x.size(); ++i) {
    const double a = x[i - 1] - offset, b = x[i] - offset;
    if (a < 0 && b >= 0) out.push_back(t[i - 1] + (t[i] - t[i - 1]) * a / (a - b));
  }
  return out;
}

// Angular frequency of the free oscillation of the spring stretch theta/N - q from x0.
double simulated_frequency(const PlantParams<double>& p, State x, double t_end, double h) {
  std::vector<double> t, s;
  for (int k = 0; k * h <= t_end; ++k) {
    t.push_back(k * h);
    s.push_back(x[kTheta] / p.N - x[kQ]);
    rk4_step(x, 0.0, h, 1, p);
  }
  const std::vector<double> c = upward_crossings(t, s, 0.0);  // the stretch swings about zero
  EXPECT_GE(c.size(), 5u);
  return 2.0 * M_PI * (c.size() - 1) / (c.back() - c.front());
}

}  // namespace

TEST(Plant, EnergyIsConservedWithoutLossesOrInput) {
  const PlantParams<double> p = lossless();
  State x;
  x << 0.4, -1.0, p.N * 0.5, 30.0, 0.8;  // far from equilibrium, all energies non-zero
  const double E0 = stored_energy(x, p);
  double max_drift = 0.0;
  const double h = 1e-5;
  for (int k = 0; k < 100000; ++k) {  // 1 s
    rk4_step(x, 0.0, h, 1, p);
    max_drift = std::max(max_drift, std::abs(stored_energy(x, p) - E0));
  }
  EXPECT_GT(E0, 0.1);
  EXPECT_LT(max_drift / E0, 1e-9);
}

TEST(Plant, EnergyDecaysWithResistance) {
  // The test above can fail: with R > 0 the same motion loses energy.
  PlantParams<double> p = lossless();
  p.R = 0.625;
  State x;
  x << 0.4, -1.0, p.N * 0.5, 30.0, 0.8;
  const double E0 = stored_energy(x, p);
  for (int k = 0; k < 10000; ++k) rk4_step(x, 0.0, 1e-5, 1, p);
  EXPECT_LT(stored_energy(x, p), 0.99 * E0);
}

TEST(Plant, StaticEquilibriumStaysPut) {
  const PlantParams<double> p;  // defaults, with every loss
  for (double q0 : {0.0, 0.7, M_PI / 2, 2.5}) {
    State x = equilibrium_state(p, q0);
    const State x0 = x;
    const double V = equilibrium_voltage(p, q0);
    // Zero to round-off of the largest term, Kt I / Jm (about 3e3 rad/s²).
    EXPECT_LT(plant_derivative<double>(x, Input{V}, p).norm(), 1e-10);
    for (int k = 0; k < 10000; ++k) rk4_step(x, V, 1e-4, 1, p);
    EXPECT_LT((x - x0).lpNorm<Eigen::Infinity>(), 1e-9) << "q0 = " << q0;
  }
}

TEST(Plant, FreeOscillationRingsAtTheJointFrequency) {
  PlantParams<double> p = lossless();
  p.m1 = 0.0;  // gravity off
  p.Kt = 0.0;  // no motor torque
  p.eta = 0.72;  // the formula holds for any efficiency
  const double expected = std::sqrt(p.K * (1.0 / p.J1 + 1.0 / (p.eta * p.N * p.N * p.Jm)));
  State x;
  x << 0.0, 0.0, p.N * 0.01, 0.0, 0.0;  // stretched spring, at rest
  const double measured = simulated_frequency(p, x, 1.0, 1e-5);
  EXPECT_NEAR(measured, expected, 1e-5 * expected);
  EXPECT_NEAR(expected / (2 * M_PI), 15.07, 0.01);  // docs/model.md: "about 15 Hz"
}

TEST(Plant, OscillationWithGravityMatchesTheLinearisation) {
  PlantParams<double> p = lossless();
  p.Kt = 0.0;
  // Linearisation of [q, w, theta, Omega] about hanging at rest (q = 0).
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  A(0, 1) = 1.0;
  A(1, 0) = (-p.K - p.m1 * kGravity * p.l1) / p.J1;
  A(1, 2) = p.K / (p.N * p.J1);
  A(2, 3) = 1.0;
  A(3, 0) = p.K / (p.eta * p.N * p.Jm);
  A(3, 2) = -p.K / (p.eta * p.N * p.N * p.Jm);
  Eigen::EigenSolver<Eigen::Matrix4d> es(A);
  // The fastest mode (the spring), and its eigenvector as the initial perturbation.
  int fast = 0;
  for (int i = 1; i < 4; ++i)
    if (std::abs(es.eigenvalues()[i].imag()) > std::abs(es.eigenvalues()[fast].imag())) fast = i;
  const double omega = std::abs(es.eigenvalues()[fast].imag());
  EXPECT_LT(std::abs(es.eigenvalues()[fast].real()), 1e-9);
  Eigen::Vector4d v = es.eigenvectors().col(fast).real();
  v *= 1e-4 / v.cwiseAbs().maxCoeff();
  State x;
  x << v[0], v[1], v[2], v[3], 0.0;
  const double measured = simulated_frequency(p, x, 1.0, 1e-5);
  EXPECT_NEAR(measured, omega, 1e-4 * omega);
  // Gravity stiffens the link: faster than the gravity-free formula.
  const double no_gravity = std::sqrt(p.K * (1.0 / p.J1 + 1.0 / (p.eta * p.N * p.N * p.Jm)));
  EXPECT_GT(omega, no_gravity * 1.001);
}

TEST(Plant, JacobianMatchesFiniteDifferences) {
  PlantParams<double> p;
  p.Ds = 0.03;
  p.b1 = 0.01;
  State x;
  x << 0.7, -2.0, 60.0, 40.0, 1.3;
  const Eigen::Matrix<double, 5, 5> A = plant_jacobian(x, p);
  for (int c = 0; c < 5; ++c) {
    const double h = 1e-6 * (1.0 + std::abs(x[c]));
    State xp = x, xm = x;
    xp[c] += h;
    xm[c] -= h;
    const State column = (plant_derivative<double>(xp, Input{3.0}, p) - plant_derivative<double>(xm, Input{3.0}, p)) / (2 * h);
    for (int r = 0; r < 5; ++r)
      EXPECT_NEAR(A(r, c), column[r], 1e-6 * (1.0 + std::abs(column[r]))) << "(" << r << ", " << c << ")";
  }
}
