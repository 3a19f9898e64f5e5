#pragma once
// The reference integrator (MODEL.md section 5): SUNDIALS CVODE, BDF, dense Newton,
// rtol 1e-10, atol 1e-12, re-initialised at every sample because V jumps there, and stopped
// exactly at the next sample (CVodeSetStopTime). Allocates once, at construction.
#include <memory>
#include <string>

#include "fjtune/plant.hpp"

namespace fjtune {

class CvodeStepper {
 public:
  CvodeStepper(const PlantParams<double>& p, double rtol = 1e-10, double atol = 1e-12);
  ~CvodeStepper();
  CvodeStepper(const CvodeStepper&) = delete;
  CvodeStepper& operator=(const CvodeStepper&) = delete;

  // Integrates x from t to t + Ts at constant V; false (with error()) if CVODE failed.
  bool step(State& x, double V, double t, double Ts);
  const std::string& error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fjtune
