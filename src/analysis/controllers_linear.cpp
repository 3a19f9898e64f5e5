// The position controllers' linear parts at the hold (MODEL.md section 10), each derived from its
// equations in controllers.hpp; inputs (theta_m, Omega_m), output T*. See analysis.hpp.
#include <cmath>

#include "fjtune/analysis.hpp"

namespace fjtune::analysis {

StateSpace pi_linear_part(const PiGains& g, const PlantParams<double>&, double Ts, double) {
  // Omega* = Omega_ref + kp_theta (theta_ref - theta_m), e = Omega* - Omega_m: de = [-kp_theta, -1].
  Eigen::RowVector2d de(-g.kp_theta, -1.0);
  StateSpace c;
  c.A = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.B = g.ki_omega * Ts * de;
  c.C = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.D = g.kp_omega * de;
  return c;
}

StateSpace smc_linear_part(const SmcGains& g, const PlantParams<double>& nom, double, double q_hold) {
  // S = K1 e_th + e_Om: dS = [-K1, -1]; u_eq = Jm (dOmega_ref + K1 e_Om) + f Omega_m + tauL;
  // u_s = Ks S / phi inside the boundary layer.
  const double dtauL = g.load_comp ? nom.m1 * kGravity * nom.l1 * std::cos(q_hold) / (nom.eta * nom.N * nom.N) : 0.0;
  const double ks = g.Ks / g.phi;
  StateSpace c;
  c.A = Eigen::MatrixXd::Zero(0, 0);
  c.B = Eigen::MatrixXd::Zero(0, 2);
  c.C = Eigen::MatrixXd::Zero(1, 0);
  c.D = Eigen::MatrixXd(1, 2);
  c.D << dtauL - ks * g.K1, -nom.Jm * g.K1 + nom.f - ks;
  return c;
}

std::optional<StateSpace> controller_linear_part(const Scenario& sc, double q_hold, std::string* why_not) {
  const double Ts = sc.simulation.Ts;
  switch (sc.controller) {
    case ControllerKind::Pi:
      return pi_linear_part(sc.pi, sc.nominal, Ts, q_hold);
    case ControllerKind::Smc:
      if (!(sc.smc.phi > 0.0)) {
        if (why_not)
          *why_not = "the SMC with phi = 0 switches on sign(S), which has no derivative at S = 0: "
                     "no linearisation (set controller.smc.phi > 0 for a boundary layer)";
        return std::nullopt;
      }
      return smc_linear_part(sc.smc, sc.nominal, Ts, q_hold);
  }
  if (why_not) *why_not = "unknown controller";
  return std::nullopt;
}

}  // namespace fjtune::analysis
