#pragma once
// Linear analysis of the sampled loop, docs/model.md section 10 (single joint).
//
// Operating point: the final hold, at rest in static equilibrium at q = q_hold (true plant),
// references constant (they drop out of the deviations). The plant of section 1 is linearised
// there by differentiating plant_derivative<T> with Eigen's AutoDiffScalar and discretised with a
// zero-order hold at Ts (exp of the augmented matrix [[A, B], [0, 0]] Ts). The current loop and
// the position controller are section 4's without their limits; the SMC inside its boundary
// layer with its load estimate linearised; the super-twisting law has no linearisation.
//
// The loop is broken at the torque command T*:
//   P(z): T* -> (theta_m, Omega_m) through the current loop and the plant,
//   C(z): (theta_m, Omega_m) -> T*, the position controller,
//   L(z) = -C(z) P(z), closed loop 1/(1 + L), on z = exp(j 2 pi f Ts), 0 < f < 1/(2 Ts).
// Margins: every gain crossover (|L| = 1: 180 deg - |arg L|) and every crossing of the negative
// real axis (1/|L|); gain_margin is the smallest above 1, gain_margin_low the largest below 1;
// Ms = max |1/(1 + L)|; stable from the closed loop's eigenvalues; resonance from the mechanical
// part's eigenvalues; anti-resonance from its formula.
#include <complex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "fjtune/controllers.hpp"
#include "fjtune/params.hpp"
#include "fjtune/scenario.hpp"

namespace fjtune::analysis {

// x+ = A x + B u, y = C x + D u, sampled at Ts.
struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  int states() const { return static_cast<int>(A.rows()); }
};

// The plant of section 1 linearised at rest in equilibrium at q_hold: continuous (A, B) with
// x = [q, w, theta, Omega, I], u = [V]; from AutoDiffScalar derivatives of plant_derivative.
struct ContinuousPlant {
  Eigen::Matrix<double, 5, 5> A;
  Eigen::Matrix<double, 5, 1> B;
};
ContinuousPlant linearise_plant(const PlantParams<double>& plant, double q_hold);

// Zero-order-hold discretisation at Ts: [[Ad, Bd], [0, I]] = exp([[A, B], [0, 0]] Ts).
StateSpace zero_order_hold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double Ts);

// P(z): T* -> (theta_m, Omega_m), or (q_m, theta_m, Omega_m) `with_link` (the link-side laws,
// docs/model.md 12.8). States [q, w, theta, Omega, I, xi_current]; ideal sensors.
StateSpace torque_to_measurement(const PlantParams<double>& plant, const PlantParams<double>& nominal,
                                 const CurrentLoopGains& current, double Ts, double q_hold, bool with_link = false);

// The position controllers' linear parts, from their equations in controllers.hpp: inputs the
// measured (theta_m, Omega_m) deviations, output T*; the references are constant at the hold.
// Cascade PI: state the speed integral xi;  e = -kp_theta theta_m - Omega_m,
//   T* = kp_omega e + xi,  xi+ = xi + ki_omega Ts e.
StateSpace pi_linear_part(const CascadePi::Gains& g, const PlantParams<double>& nominal, double Ts, double q_hold);
// SMC inside its boundary layer (phi > 0), no state: S = -K1 theta_m - Omega_m,
//   T* = -Jm_nom K1 Omega_m + f_nom Omega_m + c theta_m + (Ks/phi) S,
//   c = m1_nom g l1_nom cos(q_hold) / (eta_nom N^2) with the load estimate on, else 0;
//   without the f_nom Omega_m term when friction_at_reference (f_nom Omega_ref is constant).
StateSpace smc_linear_part(const SlidingMode::Gains& g, const PlantParams<double>& nominal, double Ts, double q_hold);
// ISMC inside its boundary layer, state z:  e_th = -theta_m,  S = -K1 theta_m - Omega_m + K0 z,
//   T* = the SMC's - Jm_nom K0 theta_m + (Ks/phi) K0 z,  z+ = z - Ts theta_m.
StateSpace ismc_linear_part(const IntegralSlidingMode::Gains& g, const PlantParams<double>& nominal, double Ts,
                            double q_hold);
// (STA has none: alpha sqrt(|S|) sign(S) has an infinite slope at S = 0.)
// The link-side laws pdg and sfb (docs/model.md 12.8): inputs (q_m, theta_m, Omega_m), states those of
// (q_m,k-1, w_m,k-1, z) that reach T* (the link-speed filter and the link integral), from
// AutoDiffScalar derivatives of the laws' own output<T> and link_speed_step<T>.

struct GainCrossover {
  double frequency_hz;
  double phase_deg;         // arg L, in (-180, 180]
  double phase_margin_deg;  // 180 - |arg L|
};
struct PhaseCrossover {
  double frequency_hz;
  double magnitude;  // |L| (L real and negative there)
  double margin;     // 1 / |L|
};

struct AnalysisOptions {
  std::optional<double> q_hold;  // operating point, rad (default: the trajectory's final angle)
  bool frequency_response = true;  // false: eigenvalues only (stable, slowest mode), no margins
  int grid_points = 4000;          // log-spaced frequencies searched for crossings, plus
  int refine_points = 60;          // per side of each lightly damped pole or zero, geometric
};

struct LoopAnalysis {
  bool available = false;  // false: the controller has no linearisation (why_not says why)
  std::string why_not;
  double q_hold = 0.0;     // operating point, rad
  double Ts = 0.0;
  StateSpace plant;        // P(z)
  StateSpace controller;   // C(z)
  StateSpace loop;         // L(z) = -C(z) P(z), SISO, states [P; C]
  Eigen::MatrixXd closed_loop;  // state matrix of the closed loop

  std::vector<GainCrossover> gain_crossovers;
  std::vector<PhaseCrossover> phase_crossovers;
  std::optional<double> phase_margin_deg, crossover_hz;          // smallest over the crossovers
  std::optional<double> gain_margin, phase_crossover_hz;         // smallest margin above 1
  std::optional<double> gain_margin_low, gain_margin_low_hz;     // largest margin below 1
  double Ms = 0.0, Ms_hz = 0.0;
  bool stable = false;
  double spectral_radius = 0.0;
  double slowest_time_constant = 0.0;  // -Ts / ln(spectral radius), s (negative: growing)
  double resonance_hz = 0.0, antiresonance_hz = 0.0;
  bool has_frequency_response = false;  // crossings, margins and Ms were computed
};

// The verdict and margins alone (what tuning, robustness and simulate record): no matrices.
struct Margins {
  bool available = false;  // the controller has a linearisation
  std::string why_not;     // when not available, the reason
  bool stable = false;
  double spectral_radius = 0.0;
  double slowest_time_constant = 0.0;  // s (negative: growing)
  bool has_frequency_response = false; // the margins below were computed
  std::optional<double> phase_margin_deg, crossover_hz, gain_margin, phase_crossover_hz, gain_margin_low;
  double Ms = 0.0;
};
Margins margins_of(const LoopAnalysis& a);

// The linear part of the scenario's controller and the whole analysis at the hold. A controller
// without a linearisation gives available = false and a reason; never throws for that.
LoopAnalysis analyze_loop(const Scenario& scenario, const AnalysisOptions& options = {});

// The controller's linear part for the scenario, or a reason why it has none.
std::optional<StateSpace> controller_linear_part(const Scenario& scenario, double q_hold, std::string* why_not);

// Why the super-twisting law (docs/model.md section 9) has no linearisation.
inline constexpr std::string_view kSuperTwistingNoLinearisation =
    "the super-twisting law has no linearisation: its term alpha sqrt(|S|) sign(S) has an infinite "
    "slope at S = 0 and its integral term integrates sign(S), a discontinuity, so near the hold it "
    "is not a linear loop and has no margins (docs/model.md section 10); judge it by simulation "
    "(fjtune simulate, fjtune robustness)";

// Frequency response of a SISO discrete system at f (Hz): C (zI - A)^-1 B + D, z = exp(j 2 pi f Ts).
std::complex<double> frequency_response(const StateSpace& sys, double Ts, double f_hz);

struct BodePoint {
  double frequency_hz;
  std::complex<double> L, S, T;  // loop, 1/(1+L), L/(1+L)
};
// `points` log-spaced frequencies from f_min to just below the Nyquist frequency, plus denser
// points around the loop's lightly damped poles and zeros.
std::vector<BodePoint> bode(const LoopAnalysis& a, int points = 600, double f_min = 0.1);

// The one-line verdict: "stable, phase margin 14.04 deg at 13.78 Hz, gain margin 54.57 ..., Ms 4.25".
std::string summary_line(const LoopAnalysis& a);

}  // namespace fjtune::analysis
