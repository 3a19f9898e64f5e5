#pragma once
// The reference integrator (docs/model.md section 5): SUNDIALS CVODE, BDF, dense Newton with the
// plant's own (differentiated) Jacobian, rtol 1e-10, atol 1e-12, re-initialised at every sample
// because V jumps there, and stopped exactly at the next sample (CVodeSetStopTime). Allocates
// once, at construction. One instance per chain length (1 … kMaxJoints joints). An active link
// disturbance (disturbance.hpp) enters the right-hand side at CVODE's own times; an interval that
// contains its step is integrated in two parts, re-initialised at the step.
#include <memory>
#include <string>

#include "fjtune/disturbance.hpp"
#include "fjtune/plant.hpp"

namespace fjtune {

template <int NJ>
class ArmCvodeStepper {
 public:
  using Plant = ArmPlant<NJ>;
  using StateV = typename Plant::template State<double>;
  using InputV = typename Plant::template Input<double>;
  using ParamsV = typename Plant::template Params<double>;

  explicit ArmCvodeStepper(const ParamsV& p, double rtol = 1e-10, double atol = 1e-12,
                           const LinkDisturbance& disturbance = {});
  ~ArmCvodeStepper();
  ArmCvodeStepper(const ArmCvodeStepper&) = delete;
  ArmCvodeStepper& operator=(const ArmCvodeStepper&) = delete;

  // Integrates x from t to t + Ts at constant V; false (with error()) if CVODE failed.
  bool step(StateV& x, const InputV& V, double t, double Ts);
  const std::string& error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The single joint's stepper, as before: CvodeStepper(params).step(x, V, t, Ts).
class CvodeStepper {
 public:
  explicit CvodeStepper(const PlantParams<double>& p, double rtol = 1e-10, double atol = 1e-12)
      : arm_({p}, rtol, atol) {}
  bool step(State& x, double V, double t, double Ts) { return arm_.step(x, Input{V}, t, Ts); }
  const std::string& error() const { return arm_.error(); }

 private:
  ArmCvodeStepper<1> arm_;
};

}  // namespace fjtune
