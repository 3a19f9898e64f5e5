// The position controllers' linear parts at the hold (docs/model.md section 10), each derived from its
// equations in controllers.hpp; inputs (theta_m, Omega_m), output T*. The link-side laws'
// (section 12.8; inputs (q, theta, Omega)) are the AutoDiffScalar derivatives of their own sample
// maps (link_controllers.hpp). See analysis.hpp.
#include <fmt/format.h>

#include <cmath>
#include <type_traits>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "fjtune/analysis.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/sensors.hpp"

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

// A link-side law's sample map at the hold (docs/model.md section 12.8), differentiated with
// AutoDiffScalar through the law's own output<T> and the loop's link_speed_step<T>:
//   states  x = (q_m,k-1, w_m,k-1, z),  inputs y = (q, theta, Omega),
//   w_m = link_speed_step(w_m,k-1, q_m,k-1, q),  T* = output(ref, q, theta, Omega, w_m, z),
//   x+ = (q, w_m, z + Ts (q_ref - q)).
// States that cannot reach T* are left out (an unused integral would be an eigenvalue at 1).
template <class C>
StateSpace link_law_linear_part(const Scenario& sc, double q_hold) {
  using Derivatives = Eigen::Matrix<double, 6, 1>;  // d/d[q_prev, w_prev, z, q, theta, Omega]
  using AD = Eigen::AutoDiffScalar<Derivatives>;
  const PlantParams<double>& nom = sc.nominal[0];
  const double Ts = sc.simulation.Ts;
  const C law = make_controller<C>(sc.gains_of<C>(), nom, sc.drive, Ts, JointTarget{sc.trajectory.final_angle()});
  const State x0 = equilibrium_state(sc.plant[0], q_hold);
  const ReferenceSample ref{q_hold, 0.0, 0.0, 0.0, 0.0};
  const double a = LinkSpeedEstimate(sc.sensors.link_speed_hz, Ts).gain();
  const double at[6] = {x0[kQ], 0.0, 0.0, x0[kQ], x0[kTheta], x0[kOmega]};
  AD v[6];
  for (int i = 0; i < 6; ++i) v[i] = AD(at[i], 6, i);
  const AD w_m = link_speed_step<AD>(v[1], v[0], v[3], a, Ts);
  const AD u = law.template output<AD>(ref, LinkFeedback<AD>{v[3], v[4], v[5], w_m, v[2]});
  const AD next[3] = {v[3], w_m, v[2] + Ts * (ref.q - v[3])};
  Eigen::Matrix3d A, B;
  Eigen::RowVector3d Cr, Dr;
  for (int i = 0; i < 3; ++i) {
    A.row(i) = next[i].derivatives().head<3>().transpose();
    B.row(i) = next[i].derivatives().tail<3>().transpose();
  }
  Cr = u.derivatives().head<3>().transpose();
  Dr = u.derivatives().tail<3>().transpose();
  // The states that reach the output, directly or through one another.
  bool used[3] = {Cr(0) != 0.0, Cr(1) != 0.0, Cr(2) != 0.0};
  for (bool grew = true; grew;) {
    grew = false;
    for (int s = 0; s < 3; ++s)
      for (int t = 0; t < 3; ++t)
        if (!used[s] && used[t] && A(t, s) != 0.0) used[s] = grew = true;
  }
  std::vector<int> keep;
  for (int s = 0; s < 3; ++s)
    if (used[s]) keep.push_back(s);
  const auto n = static_cast<Eigen::Index>(keep.size());
  StateSpace c;
  c.A = Eigen::MatrixXd(n, n);
  c.B = Eigen::MatrixXd(n, 3);
  c.C = Eigen::MatrixXd(1, n);
  c.D = Dr;
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) c.A(i, j) = A(keep[static_cast<std::size_t>(i)], keep[static_cast<std::size_t>(j)]);
    c.B.row(i) = B.row(keep[static_cast<std::size_t>(i)]);
    c.C(0, i) = Cr(keep[static_cast<std::size_t>(i)]);
  }
  return c;
}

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

// The link-side laws (docs/model.md 12.8): inputs (q, theta, Omega), from their own sample maps.
std::optional<StateSpace> linear_part(std::type_identity<PdGravity>, const Scenario& sc, double q_hold, std::string*) {
  return link_law_linear_part<PdGravity>(sc, q_hold);
}
std::optional<StateSpace> linear_part(std::type_identity<StateFeedback>, const Scenario& sc, double q_hold, std::string*) {
  return link_law_linear_part<StateFeedback>(sc, q_hold);
}

}  // namespace

std::optional<StateSpace> controller_linear_part(const Scenario& sc, double q_hold, std::string* why_not) {
  if (sc.joints != 1) {
    if (why_not)
      *why_not = fmt::format("the linear analysis (docs/model.md section 10) is of one joint; this arm has plant.joints = {}", sc.joints);
    return std::nullopt;
  }
  return visit_controller(sc.controller, [&](auto tag) {
    using C = typename decltype(tag)::type;
    if constexpr (kUsesLink<C>) return linear_part(tag, sc, q_hold, why_not);
    else return linear_part(tag, sc.gains_of<C>(), sc.nominal[0], sc.simulation.Ts, q_hold, why_not);
  });
}

}  // namespace fjtune::analysis
