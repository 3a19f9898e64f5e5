// The sfb's LQR design, docs/model.md section 12.5: see include/fjtune/link_controllers.hpp.
//
// Continuous design model (nominal, at rest at q0, input the motor torque Kt I):
//   A = [[0, 1, 0, 0],
//        [-(K + g'(q0))/J1, -(Ds + b1)/J1, K/(N J1), Ds/(N J1)],
//        [0, 0, 0, 1],
//        [K/(eta N Jm), Ds/(eta N Jm), -K/(eta N² Jm), -(f + Ds/(eta N²))/Jm]],   B = [0, 0, 0, 1/Jm]ᵀ
// ZOH at Ts, augmented with zeta+ = zeta + Ts (q - q0); P from the DARE
//   P = Aᵀ P A - Aᵀ P B (r + Bᵀ P B)⁻¹ Bᵀ P A + Q,   k = (r + Bᵀ P B)⁻¹ Bᵀ P A.
// The DARE by the structure-preserving doubling algorithm (Chu, Fan, Lin 2005):
//   W = I + G_k H_k,  A_k+1 = A_k W⁻¹ A_k,  G_k+1 = G_k + A_k W⁻¹ G_k A_kᵀ,
//   H_k+1 = H_k + A_kᵀ H_k W⁻¹ A_k,   from A_0 = A, G_0 = B r⁻¹ Bᵀ, H_0 = Q;  H_k -> P
// (quadratic convergence: a plain Riccati iteration needs about 1/(1 - rho) steps, and the
// closed loop's spectral radius rho is within 1e-3 of 1 at Ts = 1e-4); at the defaults it meets
// the DARE to 1e-18 relative in 14 steps.
#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "fjtune/link_controllers.hpp"

namespace fjtune {
namespace {

using Mat = Eigen::MatrixXd;

Mat solve_dare_doubling(const Mat& A, const Mat& B, const Mat& Q, double r) {
  const Eigen::Index n = A.rows();
  const Mat I = Mat::Identity(n, n);
  Mat Ak = A, Gk = B * B.transpose() / r, Hk = Q;
  for (int it = 0; it < 200; ++it) {
    const Eigen::PartialPivLU<Mat> W(I + Gk * Hk);
    const Mat WA = W.solve(Ak);             // W⁻¹ A_k
    const Mat WG = W.solve(Gk);             // W⁻¹ G_k
    const Mat H_next = Hk + Ak.transpose() * Hk * WA;
    Gk = Gk + Ak * WG * Ak.transpose();
    Gk = 0.5 * (Gk + Gk.transpose());
    Ak = Ak * WA;
    const double change = (H_next - Hk).norm();
    Hk = 0.5 * (H_next + H_next.transpose());
    if (change <= 1e-15 * Hk.norm()) break;
  }
  return Hk;
}

Mat gain_of(const Mat& A, const Mat& B, const Mat& P, double r) {
  const double s = r + (B.transpose() * P * B)(0, 0);
  return (B.transpose() * P * A) / s;
}

}  // namespace

std::array<double, 5> sfb_lqr_gains(const PlantParams<double>& nom, double q0, double Ts, const LqrWeights& w) {
  return sfb_lqr_gains(nom, JointDesignModel{nom.J1, nom.m1 * kGravity * nom.l1 * std::cos(q0)}, Ts, w);
}

std::array<double, 5> sfb_lqr_gains(const PlantParams<double>& nom, const JointDesignModel& model, double Ts,
                                    const LqrWeights& w) {
  const double dg = model.gravity_stiffness;
  const double N = nom.N, K = nom.K, Ds = nom.Ds, J1 = model.J1, Jm = nom.Jm, eN = nom.eta * N;
  Eigen::Matrix4d A;
  A << 0, 1, 0, 0,
      -(K + dg) / J1, -(Ds + nom.b1) / J1, K / (N * J1), Ds / (N * J1),
      0, 0, 0, 1,
      K / (eN * Jm), Ds / (eN * Jm), -K / (eN * N * Jm), -(nom.f + Ds / (eN * N)) / Jm;
  Eigen::Vector4d B(0, 0, 0, 1.0 / Jm);
  // ZOH: exp([[A, B], [0, 0]] Ts).
  Eigen::Matrix<double, 5, 5> M = Eigen::Matrix<double, 5, 5>::Zero();
  M.topLeftCorner<4, 4>() = A * Ts;
  M.topRightCorner<4, 1>() = B * Ts;
  const Eigen::Matrix<double, 5, 5> E = M.exp();
  const bool integral = w.q_z > 0.0;
  const Eigen::Index n = integral ? 5 : 4;
  Mat Aa = Mat::Zero(n, n), Ba = Mat::Zero(n, 1), Q = Mat::Zero(n, n);
  Aa.topLeftCorner(4, 4) = E.topLeftCorner<4, 4>();
  Ba.topRows(4) = E.topRightCorner<4, 1>();
  Q.diagonal().head(4) << w.q_q, w.q_w, w.q_theta, w.q_Omega;
  if (integral) {
    Aa(4, 0) = Ts;
    Aa(4, 4) = 1.0;
    Q(4, 4) = w.q_z;
  }
  Mat P = solve_dare_doubling(Aa, Ba, Q, w.r);
  const Mat k = gain_of(Aa, Ba, P, w.r);
  return {k(0, 0), k(0, 1), k(0, 2), k(0, 3), integral ? k(0, 4) : 0.0};
}

}  // namespace fjtune
