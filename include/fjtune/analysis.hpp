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
// docs/model.md 12.8). States [q, w, theta, Omega, I, xi_current], then what the sensors' linear
// part needs: a current delay of d samples adds I_k-1 ... I_k-d, the encoder-difference speed
// theta_m,k-1 and Omega_m,k-1; the current gain scales I_m. Encoder quantisation, noise and the
// current offset (a constant) have no linear part: they are left out.
StateSpace torque_to_measurement(const PlantParams<double>& plant, const PlantParams<double>& nominal,
                                 const CurrentLoopGains& current, double Ts, double q_hold, bool with_link = false,
                                 const SensorOptions& sensors = {});

// The position controller's linear part (controller_linear_part below) is the AutoDiffScalar
// derivative of the law's own sample map (output<T>, advance<T>) at the hold: inputs the measured
// (theta_m, Omega_m) deviations, or (q_m, theta_m, Omega_m) for a link-side law (12.8), output T*,
// states the law's integrators (and, for a link-side law, the link-speed estimate's q_m,k-1 and
// w_m,k-1) that reach T*. The SMC family is taken inside its boundary layer (phi > 0) with its
// load estimate linearised at q_hold; a law whose no_linearisation() gives a reason (the
// super-twisting law, a pure-sign SMC) has none.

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
// The words after the margins of an unstable loop: its crossings are not distances to
// instability (it is unstable already), and the verdict says so.
inline constexpr const char* kUnstableCrossings = "; an unstable loop's crossings, not margins";
// An analysis's hold angle (AnalysisOptions::q_hold): finite and within one turn either way,
// |q| <= 2 pi (q and q + 2 pi k are the same hold of a gravity-loaded link); InputError naming
// `what` (e.g. "--at q=100") otherwise.
void check_hold_angle(double q, const std::string& what);

}  // namespace fjtune::analysis
