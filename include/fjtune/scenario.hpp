#pragma once
// Everything one closed-loop run needs: the true plant, the nominal model the controllers use,
// the drive, the trajectory, the controllers' gains, the sensors and the integrator.
// In-class defaults are MODEL.md's; validate() refuses what cannot be simulated.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "fjtune/controllers.hpp"
#include "fjtune/params.hpp"
#include "fjtune/sensors.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune {

enum class IntegratorKind { Rk4, Cvode };

struct SimulationOptions {
  double Ts = 1e-4;     // sample period, s
  double t_end = 2.0;   // simulated time, s
  IntegratorKind integrator = IntegratorKind::Rk4;
  int n_sub = 1;        // RK4 substeps per sample
};

// An identification experiment (fjtune simulate --experiment): a pseudo-random binary dither
// of ±amplitude on the current reference I*, a new random bit every `period` seconds.
struct ExperimentOptions {
  double prbs_amplitude = 0.3;   // A
  double prbs_period = 2e-3;     // s (rounded to whole samples, at least one)
  std::uint64_t seed = 1;        // seed of the bits
  bool log_q = true;             // experiment.csv has the link angle column q (a link encoder)
};

struct Scenario {
  PlantParams<double> plant;    // the true plant
  PlantParams<double> nominal;  // what the controllers believe (N is always plant.N)
  DriveLimits drive;
  TrajectorySpec trajectory;
  SimulationOptions simulation;
  CurrentLoopGains current_loop;
  ControllerKind controller = ControllerKind::Pi;
  PiGains pi;
  SmcGains smc;
  SensorOptions sensors;
  ExperimentOptions experiment;

  // Number of control samples after t = 0: n = round(t_end / Ts).
  long sample_count() const;
};

// Checks every rule a simulation needs (positive inertias, 0 < eta <= 1, Ts > 0, tf <= t_end,
// …). Throws InputError naming the key and the rule; `where(key)` may prefix the message with
// the key's origin (a file and line); by default it returns "".
void validate(const Scenario& s,
              const std::function<std::string(const std::string&)>& where = nullptr);

// The tunable gains of each controller, with units and MODEL.md's defaults.
// The default search box spans two decades either side of the default (tuning.bounds.*).
struct GainInfo {
  ControllerKind controller;
  std::string_view name;
  std::string_view unit;
  double default_value;
  double default_lo;  // default_value / 100
  double default_hi;  // default_value * 100
};
inline constexpr std::array<GainInfo, 6> kGainInfo{{
    {ControllerKind::Pi, "kp_theta", "1/s", 78.5, 0.785, 7850.0},
    {ControllerKind::Pi, "kp_omega", "N m s/rad", 3.66e-3, 3.66e-5, 0.366},
    {ControllerKind::Pi, "ki_omega", "N m/rad", 0.287, 2.87e-3, 28.7},
    {ControllerKind::Smc, "K1", "1/s", 50.0, 0.5, 5000.0},
    {ControllerKind::Smc, "Ks", "N m", 0.02, 2e-4, 2.0},
    {ControllerKind::Smc, "phi", "rad/s", 2.0, 0.02, 200.0},
}};
// The scenario's value of a gain.
double& gain(Scenario& s, const GainInfo& g);
double gain(const Scenario& s, const GainInfo& g);
// The gains of one controller, in kGainInfo's order.
std::vector<GainInfo> gains_of(ControllerKind c);

std::string to_string(IntegratorKind k);
std::string to_string(ControllerKind k);

}  // namespace fjtune
