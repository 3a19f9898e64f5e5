#pragma once
// The three-phase BLDC drive of docs/model.md section 11, as a true plant: a star-connected motor
// with trapezoidal (or sinusoidal) back-EMF, Hall six-step commutation, a two-level inverter whose
// off legs freewheel through diodes, and averaged or hysteresis current control on a fine grid of
// n_fast steps per control sample. The mechanics (link, spring, gearbox, motor inertia and
// friction) are section 1's; only the source of the motor torque changes. The design model stays
// the DC-equivalent (`dc_equivalent`), which every controller and the linear analysis use.
//
// The sampled loop (loop.hpp) drives it as it drives RK4: `BldcDrive` is a stepper whose state
// keeps the phase currents, and which leaves in the loop's state, where section 1's current is,
// the current the loops measure (11.5). Single joint, RK4, no disturbance (validate()).
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "fjtune/params.hpp"
#include "fjtune/plant.hpp"

namespace fjtune {

enum class EmfShape { Trapezoidal, Sinusoidal };
enum class CurrentControl { Averaged, Hysteresis };
enum class CurrentSensing { Pair, Rectified };
enum class Commutation { Diode, Ideal };

// [plant.bldc] (11.1): the unset values follow plant.R, L, KE, Kt (split in two phases).
struct BldcMachine {
  bool enabled = false;
  int p = 4;                       // pole pairs
  std::optional<double> Rph;       // Ω; unset: plant.R / 2
  double M = 0.0;                  // H, mutual inductance (usually <= 0)
  std::optional<double> Ls;        // H; unset: plant.L / 2 + M
  std::optional<double> ke_ph;     // V s/rad; unset: plant.KE / 2
  std::optional<double> kt_ph;     // N m/A; unset: plant.Kt / 2
  EmfShape emf_shape = EmfShape::Trapezoidal;
  double flat_width = 2.0 * std::numbers::pi / 3.0;  // electrical rad, in [0, pi]
  double hall_offset = 0.0;        // electrical rad (> 0: the Halls read ahead)
};

// [drive]'s three-phase keys (11.5); Vdc and Imax are DriveLimits'.
struct InverterOptions {
  CurrentControl current_control = CurrentControl::Averaged;
  CurrentSensing current_sensing = CurrentSensing::Pair;
  double band = 0.1;     // A, full width of the hysteresis band
  int n_fast = 20;       // fine steps per control sample
  int dead_steps = 0;    // fine steps of dead time after each comparator change (hysteresis)
  Commutation commutation = Commutation::Diode;
};

// The machine with every default resolved against the true plant's section 1 values.
struct BldcResolved {
  int p = 4;
  double Rph = 0, Lp = 0, ke = 0, kt = 0;  // Lp = Ls - M
  EmfShape shape = EmfShape::Trapezoidal;
  double flat_width = 0, hall_offset = 0;
};
BldcResolved resolve(const BldcMachine& m, const PlantParams<double>& plant);

// Section 1's plant equivalent to two phases on their flat tops (11.1, 11.8): R = 2 Rph,
// L = 2 (Ls - M), KE = 2 ke_ph, Kt = 2 kt_ph, the mechanics as `plant`.
PlantParams<double> dc_equivalent(const BldcMachine& m, const PlantParams<double>& plant);

// The back-EMF shape F(th) of 11.2 (th electrical, any real), and the Hall sector of 11.3 (0..5)
// of the Halls' angle th_h.
double emf_shape(const BldcResolved& m, double th);
// F of the phases a, b, c at electrical angle th_e (they lag by 0, 2 pi/3, 4 pi/3).
std::array<double, 3> phase_shapes(const BldcResolved& m, double th_e);
int hall_sector(double th_h);
// The sector's positive, negative and off phase (0 = a, 1 = b, 2 = c), 11.3's table.
inline constexpr std::array<std::array<int, 3>, 6> kSectorPhases{{{0, 1, 2}, {0, 2, 1}, {1, 2, 0}, {1, 0, 2}, {2, 0, 1}, {2, 1, 0}}};

// What a three-phase run adds to section 6's metrics (11.7). ripple values are NaN when the
// window has fewer than 3 fine points or theta_e is not strictly monotonic in it.
struct DriveMetrics {
  double rms_phase_current = 0.0;   // A
  double peak_phase_current = 0.0;  // A
  double torque_ripple6 = 0.0;      // N m
  double speed_ripple6 = 0.0;       // rad/s
  double f_e_window = 0.0;          // Hz
  long switch_count = 0;            // changes of the comparator state (0 when averaged)
  double f_sw_mean = 0.0;           // Hz: switch_count / (2 t_end)
  long commutations = 0;            // changes of the Hall sector over the run
};
struct DriveMetricInfo {
  const char* name;
  const char* unit;
  const char* meaning;
  bool count = false;  // a whole number
};
inline constexpr std::array<DriveMetricInfo, 8> kDriveMetricInfo{{
    {"rms_phase_current", "A", "sqrt(mean_k (ia^2 + ib^2 + ic^2) / 3)"},
    {"peak_phase_current", "A", "max_k max_x |i_x|"},
    {"torque_ripple6", "N m", "6th electrical harmonic of Te over [0.25 tf, 0.75 tf)"},
    {"speed_ripple6", "rad/s", "6th electrical harmonic of Omega over the same window"},
    {"f_e_window", "Hz", "mean electrical frequency over the window"},
    {"switch_count", "1", "changes of the hysteresis comparator over the run", true},
    {"f_sw_mean", "Hz", "switch_count / (2 t_end)"},
    {"commutations", "1", "changes of the Hall sector over the run", true},
}};
double drive_metric(const DriveMetrics& d, std::size_t i);

// One logged sample's three-phase columns (11.7), at t_k.
struct PhaseSample {
  double ia = 0, ib = 0, ic = 0, Te = 0;
  int sector = 0;
};

struct Scenario;

// The stepper of the sampled loop for the three-phase plant (11.6). The loop calls, per sample:
// sample() after the controller (it integrates [t_k, t_k+1) unless `last` and returns the line
// voltage to log), then step(), which writes the state at t_k+1 into the loop's state.
class BldcDrive {
 public:
  using Full = std::array<double, 7>;  // q, w, theta, Omega, ia, ib, ic

  explicit BldcDrive(const Scenario& sc);
  // The loop's initial state (section 1's equilibrium): the phase currents of 11.6, and x[kI]
  // set to the measured current I_m.
  void start(State& x);
  // Sample k: records the phase metrics and log columns at t_k; integrates the sample holding
  // I_ref (hysteresis) or the voltage V (averaged) unless `last`; returns the logged V (11.7).
  double sample(double I_ref, double V, bool last);
  bool step(State& x, const Input& V, double t, double Ts);
  static const std::string& error();
  const PhaseSample& phase_row() const { return row_; }
  DriveMetrics metrics() const;
  double copper_energy() const { return copper_; }

  // The derivative of the full state with the legs fixed (11.4): `conducting[x]`, terminal
  // voltages v[x]; with at most one leg conducting every current stays 0. Public for the tests.
  Full derivative(const Full& y, const std::array<bool, 3>& conducting, const std::array<double, 3>& v) const;
  double torque(const Full& y) const;  // Te
  double measured_current(const Full& y, int sector) const;  // I_m of 11.5 (ideal)
  const Full& full_state() const { return y_; }
  int sector() const { return sector_; }

 private:
  void read_halls();
  Full rk4(const Full& y, double tau, const std::array<bool, 3>& conducting, const std::array<double, 3>& v) const;

  BldcResolved m_;
  PlantParams<double> plant_;
  double Vdc_, Ts_, h_, t_end_, window_lo_, window_hi_;
  int n_fast_, dead_steps_;
  CurrentControl control_;
  CurrentSensing sensing_;
  Commutation commutation_;
  double band_;
  Full y_{};
  int sector_ = 0;
  int u_ = 1, dead_left_ = 0;
  long k_ = 0;
  double V_logged_ = 0.0;
  PhaseSample row_;
  // Metrics
  double copper_ = 0.0, sum_phase2_ = 0.0, peak_phase_ = 0.0;
  long samples_ = 0, switches_ = 0, commutations_ = 0;
  std::vector<double> win_th_, win_Te_, win_Om_, win_t_;
};

}  // namespace fjtune
