// The plant of docs/model.md section 1 linearised at the hold by AutoDiffScalar derivatives of the one
// templated plant_derivative<T>, discretised with a zero-order hold, closed by the current loop
// of section 4 (no limits): P(z) from T* to the measured (theta, Omega). See analysis.hpp.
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

// Current loop (section 4, no limit): I* = T*/Kt_nom, e = I* - I_m,
//   V = L_nom wc e + xi + KE_nom Omega_m,  xi+ = xi + R_nom wc Ts e,
// then x+ = Ad x + Bd V. States [x; xi], input T*, outputs (theta_m, Omega_m), with q_m first for
// the link-side laws (docs/model.md 12.8).
StateSpace torque_to_measurement(const PlantParams<double>& plant, const PlantParams<double>& nominal,
                                 const CurrentLoopGains& current, double Ts, double q_hold, bool with_link) {
  const ContinuousPlant lin = linearise_plant(plant, q_hold);
  const StateSpace zoh = zero_order_hold(lin.A, lin.B, Ts);
  const double wc = 2.0 * M_PI * current.bandwidth_hz;
  const double kp = nominal.L * wc, ki_Ts = nominal.R * wc * Ts;
  // V = v_x x + xi + (kp / Kt_nom) T*
  Eigen::RowVectorXd v_x = Eigen::RowVectorXd::Zero(5);
  v_x(kI) = -kp;
  v_x(kOmega) = nominal.KE;
  StateSpace P;
  P.A = Eigen::MatrixXd::Zero(6, 6);
  P.A.topLeftCorner(5, 5) = zoh.A + zoh.B * v_x;
  P.A.block(0, 5, 5, 1) = zoh.B;
  P.A(5, kI) = -ki_Ts;
  P.A(5, 5) = 1.0;
  P.B = Eigen::MatrixXd::Zero(6, 1);
  P.B.topRows(5) = zoh.B * (kp / nominal.Kt);
  P.B(5, 0) = ki_Ts / nominal.Kt;
  const int first = with_link ? 1 : 0;  // (q,) theta, Omega
  P.C = Eigen::MatrixXd::Zero(2 + first, 6);
  if (with_link) P.C(0, kQ) = 1.0;
  P.C(first, kTheta) = 1.0;
  P.C(first + 1, kOmega) = 1.0;
  P.D = Eigen::MatrixXd::Zero(2 + first, 1);
  return P;
}

}  // namespace fjtune::analysis
