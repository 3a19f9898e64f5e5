#pragma once
// The plant ODE of MODEL.md section 1: x = [q, w, theta, Omega, I], input u = [V].
//   tau_s  = K (theta/N - q) + Ds (Omega/N - w)
//   J1 w'  = tau_s - m1 g l1 sin(q) - b1 w
//   Jm O'  = Kt I - f Omega - tau_s / (eta N)
//   L  I'  = V - R I - KE Omega
//   q' = w,  theta' = Omega
// A const, stateless function templated on the scalar (double, ceres::Jet).
#include <Eigen/Core>

#include "fjtune/params.hpp"

namespace fjtune {

template <typename T>
using StateT = Eigen::Matrix<T, 5, 1>;
template <typename T>
using InputT = Eigen::Matrix<T, 1, 1>;
using State = StateT<double>;
using Input = InputT<double>;

// Indices into the state vector.
enum StateIndex : int { kQ = 0, kW = 1, kTheta = 2, kOmega = 3, kI = 4 };

// Always inlined: it is the innermost call of the simulation (four times per RK4 step).
#if defined(__GNUC__)
#define FJTUNE_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define FJTUNE_ALWAYS_INLINE inline
#endif

template <typename T>
FJTUNE_ALWAYS_INLINE StateT<T> plant_derivative(const StateT<T>& x, const InputT<T>& u, const PlantParams<T>& p) {
  const T tau_s = p.K * (x[kTheta] / p.N - x[kQ]) + p.Ds * (x[kOmega] / p.N - x[kW]);
  StateT<T> dx;
  dx[kQ] = x[kW];
  dx[kW] = (tau_s - gravity_torque(p, x[kQ]) - p.b1 * x[kW]) / p.J1;
  dx[kTheta] = x[kOmega];
  dx[kOmega] = (p.Kt * x[kI] - p.f * x[kOmega] - tau_s / (p.eta * p.N)) / p.Jm;
  dx[kI] = (u[0] - p.R * x[kI] - p.KE * x[kOmega]) / p.L;
  return dx;
}

// The Jacobian d(plant_derivative)/dx at x (independent of the input, which enters linearly
// through L I' only): for CVODE's Newton iteration and for linearisations.
template <typename T>
Eigen::Matrix<T, 5, 5> plant_jacobian(const StateT<T>& x, const PlantParams<T>& p) {
  using std::cos;
  Eigen::Matrix<T, 5, 5> A = Eigen::Matrix<T, 5, 5>::Zero();
  // d tau_s / d[q, w, theta, Omega]
  const T dq = -p.K, dw = -p.Ds, dth = p.K / p.N, dOm = p.Ds / p.N;
  A(kQ, kW) = T(1);
  A(kW, kQ) = (dq - p.m1 * T(kGravity) * p.l1 * cos(x[kQ])) / p.J1;
  A(kW, kW) = (dw - p.b1) / p.J1;
  A(kW, kTheta) = dth / p.J1;
  A(kW, kOmega) = dOm / p.J1;
  A(kTheta, kOmega) = T(1);
  const T motor = T(-1) / (p.eta * p.N * p.Jm);
  A(kOmega, kQ) = motor * dq;
  A(kOmega, kW) = motor * dw;
  A(kOmega, kTheta) = motor * dth;
  A(kOmega, kOmega) = motor * dOm - p.f / p.Jm;
  A(kOmega, kI) = p.Kt / p.Jm;
  A(kI, kOmega) = -p.KE / p.L;
  A(kI, kI) = -p.R / p.L;
  return A;
}

// Static equilibrium at link angle q (MODEL.md section 1): at rest, spring holding gravity,
// current holding the spring.
template <typename T>
StateT<T> equilibrium_state(const PlantParams<T>& p, const T& q) {
  const T load = gravity_torque(p, q);
  StateT<T> x;
  x << q, T(0), p.N * (q + load / p.K), T(0), load / (p.eta * p.N * p.Kt);
  return x;
}

// The voltage that holds the equilibrium at q: V = R I.
template <typename T>
T equilibrium_voltage(const PlantParams<T>& p, const T& q) {
  return p.R * equilibrium_state(p, q)[kI];
}

// Total stored energy, J: kinetic, magnetic, spring and gravity (zero hanging at rest).
// Conserved by plant_derivative when R = f = b1 = Ds = 0, eta = 1, V = 0 and Kt = KE.
template <typename T>
T stored_energy(const StateT<T>& x, const PlantParams<T>& p) {
  using std::cos;
  const T stretch = x[kTheta] / p.N - x[kQ];
  return T(0.5) * p.J1 * x[kW] * x[kW] + T(0.5) * p.Jm * x[kOmega] * x[kOmega] +
         T(0.5) * p.L * x[kI] * x[kI] + T(0.5) * p.K * stretch * stretch +
         p.m1 * T(kGravity) * p.l1 * (T(1) - cos(x[kQ]));
}

}  // namespace fjtune
