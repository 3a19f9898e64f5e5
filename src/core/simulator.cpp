// The sampled closed loop: see include/fjtune/simulator.hpp and MODEL.md sections 4-6.
#include "fjtune/simulator.hpp"

#include <algorithm>
#include <cmath>

#include "fjtune/cvode.hpp"
#include "fjtune/error.hpp"
#include "fjtune/random.hpp"

namespace fjtune {
namespace {

struct Rk4 {
  const PlantParams<double>& p;
  int n_sub;
  FJTUNE_ALWAYS_INLINE bool step(State& x, double V, double, double Ts) {
    rk4_step(x, V, Ts, n_sub, p);
    return true;
  }
  static const std::string& error() {
    static const std::string none;
    return none;
  }
};

// ±amplitude, a new seeded random bit every `samples_per_bit` samples.
class Prbs {
 public:
  Prbs(const ExperimentOptions& o, double Ts, bool on)
      : amplitude_(on ? o.prbs_amplitude : 0.0),
        samples_per_bit_(std::max(1L, std::lround(o.prbs_period / Ts))), rng_(o.seed, 7) {}
  double at(long k) {
    if (amplitude_ == 0.0) return 0.0;
    if (k % samples_per_bit_ == 0) value_ = (rng_.next() >> 63) ? amplitude_ : -amplitude_;
    return value_;
  }

 private:
  double amplitude_;
  long samples_per_bit_;
  Rng rng_;
  double value_ = 0.0;
};

// Scalar tests, not x.allFinite(): a packet read of the just-written state stalls store
// forwarding (see rk4_step).
inline bool diverged(const State& x) {
  bool finite = true;
  for (int i = 0; i < 5; ++i) finite = finite && std::isfinite(x[i]);
  return !finite || std::abs(x[kQ]) > 100.0;
}

// The loop itself, compiled once per (controller, integrator) pair so that nothing in it is
// dispatched at run time.
template <class Controller, class Stepper>
SimResult run_loop(const Scenario& sc, Controller& controller, Stepper& stepper,
                   bool deflection_comp, const RunOptions& options) {
  const double Ts = sc.simulation.Ts;
  const long n = sc.sample_count();
  const PlantParams<double>& nom = sc.nominal;
  const Trajectory trajectory(sc.trajectory);
  Sensors sensors(sc.sensors, Ts);
  CurrentLoop current_loop(sc.current_loop, nom, sc.drive, Ts);
  Prbs dither(sc.experiment, Ts, options.dither);
  controller.reset();
  current_loop.reset();
  sensors.reset();

  const long log_every = options.log_every;
  SimResult result;
  result.has_surface = Controller::kHasSurface;
  if (log_every > 0) result.log.reserve(static_cast<std::size_t>(n / log_every + 1));
  MetricsAccumulator metrics(Ts, sc.plant.N, sc.plant.R, sc.trajectory.qi,
                             sc.trajectory.final_angle());
  State x = options.initial_state ? *options.initial_state : equilibrium_state(sc.plant, sc.trajectory.qi);
  const bool hooked = options.loop_gain != 1.0 || options.torque_injection != nullptr;

  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const Measurement m = sensors.measure(x);
    const ReferenceSample ref = trajectory.at(t);
    const MotorReference mref = motor_reference(ref.q, ref.w, ref.a, nom, deflection_comp);
    double T_ref = controller.torque(mref, m);
    if (hooked)
      T_ref = options.loop_gain * T_ref + (options.torque_injection ? options.torque_injection(t) : 0.0);
    const double I_ref = T_ref / nom.Kt + dither.at(k);
    const double V = current_loop.voltage(I_ref, m);
    metrics.add({t, ref.q, x[kQ], mref.theta, x[kTheta], x[kI], V}, k == n);
    if (log_every > 0 && k % log_every == 0) {
      result.log.push_back({t, ref.q, x[kQ], x[kW], mref.theta, x[kTheta], mref.Omega, x[kOmega],
                            I_ref, x[kI], V, T_ref, controller.surface(), m.q, m.theta, m.Omega, m.I});
    }
    result.samples = k + 1;
    if (k == n) break;
    if (!stepper.step(x, V, t, Ts)) {
      result.status = RunStatus::Failed;
      result.message = stepper.error();
      break;
    }
    if (diverged(x)) {
      result.status = RunStatus::Diverged;
      result.message = "diverged between t = " + std::to_string(t) + " s and " +
                       std::to_string(t + Ts) + " s (a state is not finite or |q| > 100 rad)";
      break;
    }
  }
  result.t_stop = static_cast<double>(result.samples - 1) * Ts;
  result.metrics = metrics.result();
  return result;
}

template <class Controller>
SimResult run_with_integrator(const Scenario& sc, Controller& controller, bool deflection_comp,
                              const RunOptions& options) {
  if (sc.simulation.integrator == IntegratorKind::Cvode) {
    CvodeStepper stepper(sc.plant);
    return run_loop(sc, controller, stepper, deflection_comp, options);
  }
  Rk4 stepper{sc.plant, sc.simulation.n_sub};
  return run_loop(sc, controller, stepper, deflection_comp, options);
}

}  // namespace

SimResult simulate(const Scenario& sc, const RunOptions& options) {
  validate(sc);
  if (sc.controller == ControllerKind::Smc) {
    SlidingMode controller(sc.smc, sc.nominal, sc.drive);
    return run_with_integrator(sc, controller, sc.smc.deflection_comp, options);
  }
  CascadePi controller(sc.pi, sc.nominal, sc.drive, sc.simulation.Ts);
  return run_with_integrator(sc, controller, sc.pi.deflection_comp, options);
}

std::string to_string(RunStatus s) {
  switch (s) {
    case RunStatus::Ok: return "ok";
    case RunStatus::Diverged: return "diverged";
    case RunStatus::Failed: return "failed";
  }
  return "?";
}

}  // namespace fjtune
