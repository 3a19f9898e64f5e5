#pragma once
// What the controllers see of the true state (MODEL.md section 4, step 1). Ideal by default.
// Options, each off by default:
//   encoder quantisation: theta_m = floor(theta / step) step, step = 2 pi / counts per motor
//     revolution (link encoder likewise, counts per link revolution);
//   speed from encoder differences: raw_k = (theta_m,k - theta_m,k-1) / Ts, filtered by a
//     first-order low-pass y_k = y_k-1 + a (raw_k - y_k-1), a = 1 - exp(-2 pi fc Ts);
//   Gaussian noise on the current and speed measurements, standard deviations in A and rad/s,
//     from a seeded generator (same seed, same noise).
#include <cmath>
#include <cstdint>
#include <string>

#include "fjtune/controllers.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/random.hpp"

namespace fjtune {

enum class SpeedSensing { Ideal, EncoderDifference };

struct SensorOptions {
  double motor_counts = 0.0;     // encoder counts per motor revolution (0: ideal angle)
  double link_counts = 0.0;      // encoder counts per link revolution (0: ideal angle)
  SpeedSensing speed = SpeedSensing::Ideal;
  double speed_filter_hz = 1000.0;  // cut-off of the speed-difference filter, Hz
  double current_noise_std = 0.0;   // A
  double speed_noise_std = 0.0;     // rad/s
  std::uint64_t seed = 1;           // noise seed

  bool ideal() const {
    return motor_counts == 0.0 && link_counts == 0.0 && speed == SpeedSensing::Ideal &&
           current_noise_std == 0.0 && speed_noise_std == 0.0;
  }
};

class Sensors {
 public:
  // `stream` separates the noise of an arm's joints (0 for the first joint or a single one).
  Sensors(const SensorOptions& o, double Ts, std::uint64_t stream = 0)
      : o_(o), stream_(stream), ideal_(o.ideal()), Ts_(Ts),
        motor_step_(o.motor_counts > 0 ? 2.0 * M_PI / o.motor_counts : 0.0),
        link_step_(o.link_counts > 0 ? 2.0 * M_PI / o.link_counts : 0.0),
        alpha_(1.0 - std::exp(-2.0 * M_PI * o.speed_filter_hz * Ts)), rng_(o.seed, stream) {}

  void reset() {
    rng_ = Rng(o_.seed, stream_);
    started_ = false;
    speed_filtered_ = 0.0;
  }

  Measurement measure(const State& x) { return measure(x[kQ], x[kTheta], x[kOmega], x[kI]); }

  // One joint's true link angle, motor angle, motor speed and current.
  Measurement measure(double q, double theta, double Omega, double I) {
    if (ideal_) return {q, theta, Omega, I};
    Measurement m{quantise(q, link_step_), quantise(theta, motor_step_), Omega, I};
    if (o_.speed == SpeedSensing::EncoderDifference) {
      // Starts at rest: the first difference is zero.
      const double raw = started_ ? (m.theta - theta_previous_) / Ts_ : 0.0;
      speed_filtered_ += alpha_ * (raw - speed_filtered_);
      theta_previous_ = m.theta;
      m.Omega = speed_filtered_;
    }
    started_ = true;
    if (o_.speed_noise_std > 0) m.Omega += o_.speed_noise_std * rng_.gaussian();
    if (o_.current_noise_std > 0) m.I += o_.current_noise_std * rng_.gaussian();
    return m;
  }

 private:
  static double quantise(double angle, double step) {
    return step > 0 ? std::floor(angle / step) * step : angle;
  }
  SensorOptions o_;
  std::uint64_t stream_;
  bool ideal_;
  double Ts_, motor_step_, link_step_, alpha_;
  Rng rng_;
  bool started_ = false;
  double theta_previous_ = 0.0;
  double speed_filtered_ = 0.0;
};

std::string to_string(SpeedSensing s);

}  // namespace fjtune
