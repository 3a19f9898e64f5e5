#pragma once
// Everything one closed-loop run needs: the true plant, the nominal model the controllers use,
// the drive, the trajectory, the controllers' gains, the sensors and the integrator. An arm
// (docs/model.md section 8) has `joints` joints; every per-joint value is held for kMaxJoints and
// the first `joints` are used (the single joint: index 0). `disturbance` acts on the plant only.
// In-class defaults are docs/model.md's; validate() refuses what cannot be simulated.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "fjtune/bldc.hpp"
#include "fjtune/controllers.hpp"
#include "fjtune/disturbance.hpp"
#include "fjtune/params.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/sensors.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune {

static_assert(kMaxTrajectoryJoints == kMaxJoints);

template <class X>
using PerJoint = std::array<X, kMaxJoints>;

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

// Every registered controller's gains, per joint: std::tuple<PerJoint<C::Gains>...>.
template <class Tuple>
struct GainsOf;
template <class... C>
struct GainsOf<std::tuple<C...>> {
  using type = std::tuple<PerJoint<typename C::Gains>...>;
};
using ControllerGains = GainsOf<ControllerTypes>::type;

struct Scenario {
  int joints = 1;                          // n, 1 … kMaxJoints (docs/model.md section 8)
  PerJoint<PlantParams<double>> plant;     // the true plant, joint by joint
  PerJoint<PlantParams<double>> nominal;   // what the controllers believe (N is always plant's)
  DriveLimits drive;
  TrajectorySpec trajectory;
  SimulationOptions simulation;
  CurrentLoopGains current_loop;
  ControllerKind controller = kind_of<CascadePi>();
  ControllerGains gains;
  SensorOptions sensors;
  ExperimentOptions experiment;
  LinkDisturbance disturbance;  // a load torque on one link, unknown to the controllers (default none)
  BldcMachine bldc;             // the three-phase true plant (docs/model.md section 11; off by default)
  InverterOptions inverter;     // its inverter and current control ([drive]'s section 11 keys)

  // Controller C's gains of joint j.
  template <class C>
  typename C::Gains& gains_of(int j = 0) {
    return std::get<kind_of<C>().index>(gains)[static_cast<std::size_t>(j)];
  }
  template <class C>
  const typename C::Gains& gains_of(int j = 0) const {
    return std::get<kind_of<C>().index>(gains)[static_cast<std::size_t>(j)];
  }

  // Number of control samples after t = 0: n = round(t_end / Ts).
  long sample_count() const;
};

// The scenario with its three-phase drive replaced by the drive's DC-equivalent winding (docs/model.md
// 11.8) and turned off; `s` itself when the drive is off.
Scenario dc_equivalent(const Scenario& s);

// Checks every rule a simulation needs (positive inertias, 0 < eta <= 1, Ts > 0, tf <= t_end,
// …). Throws InputError naming the key and the rule; `where(key)` may prefix the message with
// the key's origin (a file and line); by default it returns "".
void validate(const Scenario& s,
              const std::function<std::string(const std::string&)>& where = nullptr);

// A tunable gain: its controller, its place in that controller's kGains, and its descriptor.
// The default search box spans two decades either side of the default (tuning.bounds.*).
struct GainInfo {
  ControllerKind controller;
  std::size_t index;       // into the controller's kGains
  std::string_view name;
  std::string_view unit;
  std::string_view meaning;
  double default_value;
  double default_lo;  // the controller's default search box
  double default_hi;
};
// Every registered controller's gains, in registry order.
const std::vector<GainInfo>& all_gains();
// The gains of one controller, in its kGains order.
std::vector<GainInfo> gains_of(ControllerKind c);
// The gain names that tuning.bounds.* knows, each once (a bound given applies to the tuned
// controller's gain of that name; unset, each controller searches its own box,
// TuningSpec::effective_bounds), in registry order; and a name's index there.
const std::vector<GainInfo>& bound_gains();
std::size_t bound_index(std::string_view gain_name);
// The scenario's value of a gain, of joint j.
double& gain(Scenario& s, const GainInfo& g, int j = 0);
double gain(const Scenario& s, const GainInfo& g, int j = 0);

// The controller named `name` ("pi", "smc", …); InputError listing the choices otherwise.
ControllerKind controller_kind(std::string_view name, std::string_view where = "");
std::vector<std::string> controller_names();
std::string display_name(ControllerKind k);

std::string to_string(IntegratorKind k);
std::string to_string(ControllerKind k);

}  // namespace fjtune
