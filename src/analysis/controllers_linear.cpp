// The position controllers' linear parts at the hold (MODEL.md section 10), each derived from its
// equations in controllers.hpp; inputs (theta_m, Omega_m), output T*. See analysis.hpp.
#include <fmt/format.h>

#include <cmath>
#include <type_traits>

#include "fjtune/analysis.hpp"

namespace fjtune::analysis {

StateSpace pi_linear_part(const CascadePi::Gains& g, const PlantParams<double>&, double Ts, double) {
  // Omega* = Omega_ref + kp_theta (theta_ref - theta_m), e = Omega* - Omega_m: de = [-kp_theta, -1].
  Eigen::RowVector2d de(-g.kp_theta, -1.0);
  StateSpace c;
  c.A = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.B = g.ki_omega * Ts * de;
  c.C = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.D = g.kp_omega * de;
  return c;
}

StateSpace smc_linear_part(const SlidingMode::Gains& g, const PlantParams<double>& nom, double, double q_hold) {
  // S = K1 e_th + e_Om: dS = [-K1, -1]; u_eq = Jm (dOmega_ref + K1 e_Om) + f Omega_m + tauL;
  // u_s = Ks S / phi inside the boundary layer. With friction_at_reference the friction term is
  // f Omega_ref, constant at the hold: it leaves the loop.
  const double df = g.friction_at_reference ? 0.0 : motor_friction_slope_at_rest(nom);
  const double dtauL = g.load_comp ? nom.m1 * kGravity * nom.l1 * std::cos(q_hold) / (nom.eta * nom.N * nom.N) : 0.0;
  const double ks = g.Ks / g.phi;
  StateSpace c;
  c.A = Eigen::MatrixXd::Zero(0, 0);
  c.B = Eigen::MatrixXd::Zero(0, 2);
  c.C = Eigen::MatrixXd::Zero(1, 0);
  c.D = Eigen::MatrixXd(1, 2);
  c.D << dtauL - ks * g.K1, -nom.Jm * g.K1 + df - ks;
  return c;
}

StateSpace ismc_linear_part(const IntegralSlidingMode::Gains& g, const PlantParams<double>& nom, double Ts,
                            double q_hold) {
  // The SMC's part plus the integral z of e_th = -theta_m: S gains K0 z, u_eq gains Jm K0 e_th.
  const SlidingMode::Gains smc{g.K1, g.Ks, g.phi, g.load_comp, g.deflection_comp, g.friction_at_reference};
  const StateSpace base = smc_linear_part(smc, nom, Ts, q_hold);
  const double ks = g.Ks / g.phi;
  StateSpace c;
  c.A = Eigen::MatrixXd::Constant(1, 1, 1.0);
  c.B = Eigen::MatrixXd(1, 2);
  c.B << -Ts, 0.0;
  c.C = Eigen::MatrixXd::Constant(1, 1, ks * g.K0);
  c.D = base.D;
  c.D(0, 0) -= nom.Jm * g.K0;
  return c;
}

namespace {

constexpr const char* kNoBoundaryLayer =
    "with phi = 0 it switches on sign(S), which has no derivative at S = 0: no linearisation (set phi > 0 for a "
    "boundary layer)";

// Each controller's linear part, found by overload on the controller's type. There is no
// fallback: a registered controller without an overload here is a compile error in
// controller_linear_part (a law with no linearisation says why, as the super-twisting one does),
// so no analysis, and no default stability constraint of tune, skips a law in silence.
std::optional<StateSpace> linear_part(std::type_identity<CascadePi>, const CascadePi::Gains& g, const PlantParams<double>& nom,
                                      double Ts, double q_hold, std::string*) {
  return pi_linear_part(g, nom, Ts, q_hold);
}
std::optional<StateSpace> linear_part(std::type_identity<SlidingMode>, const SlidingMode::Gains& g,
                                      const PlantParams<double>& nom, double Ts, double q_hold, std::string* why_not) {
  if (!(g.phi > 0.0)) {
    if (why_not) *why_not = fmt::format("the SMC {} (controller.smc.phi)", kNoBoundaryLayer);
    return std::nullopt;
  }
  return smc_linear_part(g, nom, Ts, q_hold);
}
std::optional<StateSpace> linear_part(std::type_identity<IntegralSlidingMode>, const IntegralSlidingMode::Gains& g,
                                      const PlantParams<double>& nom, double Ts, double q_hold, std::string* why_not) {
  if (!(g.phi > 0.0)) {
    if (why_not) *why_not = fmt::format("the ISMC {} (controller.ismc.phi)", kNoBoundaryLayer);
    return std::nullopt;
  }
  return ismc_linear_part(g, nom, Ts, q_hold);
}
std::optional<StateSpace> linear_part(std::type_identity<SuperTwisting>, const SuperTwisting::Gains&,
                                      const PlantParams<double>&, double, double, std::string* why_not) {
  if (why_not) *why_not = std::string(kSuperTwistingNoLinearisation);
  return std::nullopt;
}

}  // namespace

std::optional<StateSpace> controller_linear_part(const Scenario& sc, double q_hold, std::string* why_not) {
  if (sc.joints != 1) {
    if (why_not)
      *why_not = fmt::format("the linear analysis (MODEL.md section 10) is of one joint; this arm has plant.joints = {}", sc.joints);
    return std::nullopt;
  }
  return visit_controller(sc.controller, [&](auto tag) {
    using C = typename decltype(tag)::type;
    return linear_part(tag, sc.gains_of<C>(), sc.nominal[0], sc.simulation.Ts, q_hold, why_not);
  });
}

}  // namespace fjtune::analysis
