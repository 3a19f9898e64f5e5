// The plant of docs/model.md section 1 linearised at the hold by AutoDiffScalar derivatives of the one
// templated plant_derivative<T>, discretised with a zero-order hold, closed by the current loop
// of section 4 (no limits, differentiated through CurrentLoop's own sample map): P(z) from T* to
// the measured (theta, Omega). See analysis.hpp.
#include "fjtune/analysis.hpp"

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

#include "fjtune/plant.hpp"
#include "fjtune/sensors.hpp"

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
// (docs/model.md 12.8). The sensors' linear part (sensors.hpp) is differentiated the same way, with
// the states it needs after those: a current delay of d samples adds I_k-1 ... I_k-d
// (I_m = current_gain I_k-d), the encoder-difference speed adds theta_m,k-1 and the filter's
// Omega_m,k-1. Ideal sensors add none and give the matrices bit for bit as before.
StateSpace torque_to_measurement(const PlantParams<double>& plant, const PlantParams<double>& nominal,
                                 const CurrentLoopGains& current, double Ts, double q_hold, bool with_link,
                                 const SensorOptions& sensors) {
  const ContinuousPlant lin = linearise_plant(plant, q_hold);
  const StateSpace zoh = zero_order_hold(lin.A, lin.B, Ts);
  const int delay = sensors.current_delay;
  const bool difference = sensors.speed == SpeedSensing::EncoderDifference;
  const int n = 6 + delay + (difference ? 2 : 0);  // [q, w, theta, Omega, I, xi, I_k-1.., theta_k-1, Omega_m,k-1]
  const int history = 6, previous_theta = 6 + delay, previous_speed = previous_theta + 1;
  // d/d[the n states, T*]
  using AD = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  const auto variable = [&](double value, int index) { return AD(value, n + 1, index); };
  const CurrentLoop loop(current, nominal, DriveLimits{}, Ts);
  const State x0 = equilibrium_state(plant, q_hold);
  MeasurementT<AD> m;
  m.q = variable(x0[kQ], kQ);
  m.theta = variable(x0[kTheta], kTheta);
  m.Omega = variable(x0[kOmega], kOmega);
  m.I = variable(x0[kI], kI);
  if (!sensors.ideal_current()) m.I = sensors.current_gain * (delay == 0 ? m.I : variable(x0[kI], history + delay - 1));
  if (difference) {
    // Sensors' filtered difference is the same first-order step as the link-speed estimate's
    // (sensors.hpp: y + a ((theta_m - theta_m,k-1)/Ts - y), a = 1 - exp(-2 pi fc Ts)).
    const double alpha = LinkSpeedEstimate(sensors.speed_filter_hz, Ts).gain();
    m.Omega = link_speed_step(variable(0.0, previous_speed), variable(x0[kTheta], previous_theta), m.theta, alpha, Ts);
  }
  const AD xi = variable(0.0, 5);
  const AD T_ref = variable(0.0, n);
  const AD I_ref = T_ref / nominal.Kt;
  const Eigen::VectorXd dV = loop.output(I_ref, m, xi).derivatives();
  const Eigen::VectorXd dxi = loop.advance(I_ref, m, xi).derivatives();
  StateSpace P;
  P.A = Eigen::MatrixXd::Zero(n, n);
  P.A.topRows(5) = zoh.B * dV.head(n).transpose();
  P.A.topLeftCorner(5, 5) += zoh.A;
  P.A.row(5) = dxi.head(n).transpose();
  for (int j = 0; j < delay; ++j) P.A(history + j, j == 0 ? kI : history + j - 1) = 1.0;
  if (difference) {
    P.A(previous_theta, kTheta) = 1.0;
    P.A.row(previous_speed) = m.Omega.derivatives().head(n).transpose();
  }
  P.B = Eigen::MatrixXd::Zero(n, 1);
  P.B.topRows(5) = zoh.B * dV(n);
  P.B(5, 0) = dxi(n);
  const int first = with_link ? 1 : 0;  // (q,) theta, Omega
  P.C = Eigen::MatrixXd::Zero(2 + first, n);
  if (with_link) P.C(0, kQ) = 1.0;
  P.C(first, kTheta) = 1.0;
  P.C.row(first + 1) = m.Omega.derivatives().head(n).transpose();
  P.D = Eigen::MatrixXd::Zero(2 + first, 1);
  return P;
}

}  // namespace fjtune::analysis
