// The plant of docs/model.md section 1 linearised at the hold by AutoDiffScalar derivatives of the one
// templated plant_derivative<T>, discretised with a zero-order hold, closed by the current loop
// of section 4 (no limits, differentiated through CurrentLoop's own sample map): P(z) from T* to
// the measured (theta, Omega). See analysis.hpp.
#include "fjtune/analysis.hpp"

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

#include "fjtune/plant.hpp"

namespace fjtune::analysis {

ContinuousPlant linearise_plant(const PlantParams<double>& plant, double q_hold) {
  using Derivatives = Eigen::Matrix<double, 6, 1>;  // d/d[q, w, theta, Omega, I, V]
  using AD = Eigen::AutoDiffScalar<Derivatives>;
  const State x0 = equilibrium_state(plant, q_hold);
  const double V0 = equilibrium_voltage(plant, q_hold);
  StateT<AD> x;
  for (int i = 0; i < 5; ++i) x[i] = AD(x0[i], 6, i);
  InputT<AD> u;
  u[0] = AD(V0, 6, 5);
  const StateT<AD> dx = plant_derivative<AD>(x, u, plant.cast<AD>());
  ContinuousPlant lin;
  for (int i = 0; i < 5; ++i) {
    lin.A.row(i) = dx[i].derivatives().head<5>().transpose();
    lin.B(i) = dx[i].derivatives()[5];
  }
  return lin;
}

StateSpace zero_order_hold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double Ts) {
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * Ts;
  M.topRightCorner(n, m) = B * Ts;
  const Eigen::MatrixXd E = M.exp();
  StateSpace d;
  d.A = E.topLeftCorner(n, n);
  d.B = E.topRightCorner(n, m);
  d.C = Eigen::MatrixXd::Identity(n, n);
  d.D = Eigen::MatrixXd::Zero(n, m);
  return d;
}

// The current loop of section 4 without its limit, differentiated through CurrentLoop's own
// sample map (output<T>, advance<T>) with I* = T*/Kt_nom as the loop forms it:
//   V = dV/dx x + dV/dxi xi + dV/dT* T*,  xi+ = the same of advance,  then x+ = Ad x + Bd V.
// States [x; xi], input T*, outputs (theta_m, Omega_m), with q_m first for the link-side laws
// (docs/model.md 12.8).
StateSpace torque_to_measurement(const PlantParams<double>& plant, const PlantParams<double>& nominal,
                                 const CurrentLoopGains& current, double Ts, double q_hold, bool with_link) {
  const ContinuousPlant lin = linearise_plant(plant, q_hold);
  const StateSpace zoh = zero_order_hold(lin.A, lin.B, Ts);
  using Derivatives = Eigen::Matrix<double, 7, 1>;  // d/d[q, w, theta, Omega, I, xi, T*]
  using AD = Eigen::AutoDiffScalar<Derivatives>;
  const CurrentLoop loop(current, nominal, DriveLimits{}, Ts);
  const State x0 = equilibrium_state(plant, q_hold);
  MeasurementT<AD> m;  // ideal sensors
  m.q = AD(x0[kQ], 7, kQ);
  m.theta = AD(x0[kTheta], 7, kTheta);
  m.Omega = AD(x0[kOmega], 7, kOmega);
  m.I = AD(x0[kI], 7, kI);
  const AD xi(0.0, 7, 5);
  const AD T_ref(0.0, 7, 6);
  const AD I_ref = T_ref / nominal.Kt;
  const Derivatives dV = loop.output(I_ref, m, xi).derivatives();
  const Derivatives dxi = loop.advance(I_ref, m, xi).derivatives();
  StateSpace P;
  P.A = Eigen::MatrixXd::Zero(6, 6);
  P.A.topLeftCorner(5, 5) = zoh.A + zoh.B * dV.head<5>().transpose();
  P.A.block(0, 5, 5, 1) = zoh.B * dV(5);
  P.A.row(5) = dxi.head<6>().transpose();
  P.B = Eigen::MatrixXd::Zero(6, 1);
  P.B.topRows(5) = zoh.B * dV(6);
  P.B(5, 0) = dxi(6);
  const int first = with_link ? 1 : 0;  // (q,) theta, Omega
  P.C = Eigen::MatrixXd::Zero(2 + first, 6);
  if (with_link) P.C(0, kQ) = 1.0;
  P.C(first, kTheta) = 1.0;
  P.C(first + 1, kOmega) = 1.0;
  P.D = Eigen::MatrixXd::Zero(2 + first, 1);
  return P;
}

}  // namespace fjtune::analysis
