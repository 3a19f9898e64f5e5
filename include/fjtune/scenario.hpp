#pragma once
// Everything one closed-loop run needs: the true plant, the nominal model the controllers use,
// the drive, the trajectory, the controllers' gains, the sensors and the integrator.
// In-class defaults are MODEL.md's; validate() refuses what cannot be simulated.
#include <functional>
#include <string>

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

  // Number of control samples after t = 0: n = round(t_end / Ts).
  long sample_count() const;
};

// Checks every rule a simulation needs (positive inertias, 0 < eta <= 1, Ts > 0, tf <= t_end,
// …). Throws InputError naming the key and the rule; `where(key)` may prefix the message with
// the key's origin (a file and line); by default it returns "".
void validate(const Scenario& s,
              const std::function<std::string(const std::string&)>& where = nullptr);

std::string to_string(IntegratorKind k);
std::string to_string(ControllerKind k);

}  // namespace fjtune
