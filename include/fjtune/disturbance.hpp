#pragma once
// A load-torque disturbance on one link (the [disturbance] section): a torque d(t) added to the
// link equation of docs/model.md section 1 (section 8: to joint j's generalised torque), positive in
// the +q direction, unknown to every controller:
//   J1 w' = tau_s - m1 g l1 sin(q) - b1 w + d(t)
//   d(t)  = step_amplitude             for t >= step_time   (0 before)
//         + sine_amplitude sin(2 pi sine_frequency (t - sine_start))   for t >= sine_start (0 before)
// Both amplitudes default to 0: no disturbance, and the plant's equations are exactly docs/model.md's.
// The step is exact in both integrators: an interval that contains step_time is split there.
#include <cmath>

namespace fjtune {

struct LinkDisturbance {
  double step_time = 0.0;       // s, when the step starts
  double step_amplitude = 0.0;  // N m
  double sine_amplitude = 0.0;  // N m
  double sine_frequency = 1.0;  // Hz
  double sine_start = 0.0;      // s, phase 0 there
  int joint = 1;                // which joint (1 … plant.joints) the torque acts on

  bool active() const { return step_amplitude != 0.0 || sine_amplitude != 0.0; }
  // True when the step starts strictly inside (t0, t1): the interval is split at step_time.
  bool splits(double t0, double t1) const { return step_amplitude != 0.0 && step_time > t0 && step_time < t1; }
  // d at time t, within an integration interval that starts at t0 and does not contain step_time
  // in its inside (so the step is on or off over all of it).
  double torque(double t, double t0) const {
    double d = t0 >= step_time ? step_amplitude : 0.0;
    if (sine_amplitude != 0.0 && t >= sine_start)
      d += sine_amplitude * std::sin(2.0 * M_PI * sine_frequency * (t - sine_start));
    return d;
  }
  // d(t) itself (right-continuous at step_time).
  double at(double t) const { return torque(t, t); }
};

}  // namespace fjtune
