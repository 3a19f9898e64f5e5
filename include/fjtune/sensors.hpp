#pragma once
// What the controllers see of the true state (docs/model.md section 4, step 1). Ideal by default.
// Options, each off by default:
//   encoder quantisation: theta_m = floor(theta / step) step, step = 2 pi / counts per motor
//     revolution (link encoder likewise, counts per link revolution);
//   speed from encoder differences: raw_k = (theta_m,k - theta_m,k-1) / Ts, filtered by a
//     first-order low-pass y_k = y_k-1 + a (raw_k - y_k-1), a = 1 - exp(-2 pi fc Ts);
//   Gaussian noise on the current and speed measurements, standard deviations in A and rad/s,
//     from a seeded generator (same seed, same noise);
//   a current sensor with gain, offset and delay (docs/model.md section 9):
//     I_m = current_gain I(t_k - current_delay Ts) + current_offset (+ noise), the current before
//     t = 0 being the initial one.
#include <array>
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
  double current_gain = 1.0;        // current sensor gain, 1
  double current_offset = 0.0;      // current sensor offset, A
  int current_delay = 0;            // current sensor delay, whole samples (0 .. kMaxCurrentDelay)
  double link_speed_hz = 100.0;     // cut-off f_w of the link-speed estimate w_m, Hz (docs/model.md 12.2)

  static constexpr int kMaxCurrentDelay = 64;

  bool ideal_current() const { return current_gain == 1.0 && current_offset == 0.0 && current_delay == 0; }
  bool ideal() const {
    return motor_counts == 0.0 && link_counts == 0.0 && speed == SpeedSensing::Ideal &&
           current_noise_std == 0.0 && speed_noise_std == 0.0 && ideal_current();
  }
};

// The noise stream of joint j's sensors: joint 1 keeps the single joint's, 0.
constexpr std::uint64_t noise_stream(int j) { return j == 0 ? 0 : 100 * static_cast<std::uint64_t>(j); }

class Sensors {
 public:
  // `stream` separates the noise of an arm's joints (0 for the first joint or a single one).
  Sensors(const SensorOptions& o, double Ts, std::uint64_t stream = 0)
      : o_(o), stream_(stream), ideal_(o.ideal()), Ts_(Ts),
        motor_step_(o.motor_counts > 0 ? 2.0 * M_PI / o.motor_counts : 0.0),
        link_step_(o.link_counts > 0 ? 2.0 * M_PI / o.link_counts : 0.0),
        alpha_(1.0 - std::exp(-2.0 * M_PI * o.speed_filter_hz * Ts)), rng_(o.seed, stream),
        ideal_current_(o.ideal_current()) {}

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
    if (!ideal_current_) m.I = o_.current_gain * delayed_current(I) + o_.current_offset;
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
  // I at the sample current_delay samples ago (the first sample's before the start).
  double delayed_current(double I) {
    const int d = o_.current_delay;
    if (d == 0) return I;
    const int size = SensorOptions::kMaxCurrentDelay + 1;
    if (!started_)
      for (double& h : current_history_) h = I;
    head_ = (head_ + 1) % size;
    current_history_[static_cast<std::size_t>(head_)] = I;
    return current_history_[static_cast<std::size_t>((head_ - d + size) % size)];
  }
  static double quantise(double angle, double step) {
    return step > 0 ? std::floor(angle / step) * step : angle;
  }
  SensorOptions o_;
  std::uint64_t stream_;
  bool ideal_;
  double Ts_, motor_step_, link_step_, alpha_;
  Rng rng_;
  bool ideal_current_;
  bool started_ = false;
  int head_ = 0;
  std::array<double, SensorOptions::kMaxCurrentDelay + 1> current_history_{};
  double theta_previous_ = 0.0;
  double speed_filtered_ = 0.0;
};

// The link-speed estimate of docs/model.md section 12.2: a first-order low-pass on the backward
// difference of q_m,  w_m,k = w_m,k-1 + a ((q_m,k - q_m,k-1)/Ts - w_m,k-1),  a = 1 - exp(-2 pi f_w Ts),
// starting at rest (q_m,-1 = q_m,0, w_m,-1 = 0). One step over any scalar (the linear analysis
// differentiates it), and the estimator that holds its two states.
template <class T>
FJTUNE_ALWAYS_INLINE T link_speed_step(const T& w_previous, const T& q_previous, const T& q_m, double a, double Ts) {
  return w_previous + a * ((q_m - q_previous) / Ts - w_previous);
}

class LinkSpeedEstimate {
 public:
  LinkSpeedEstimate(double cutoff_hz, double Ts) : a_(1.0 - std::exp(-2.0 * M_PI * cutoff_hz * Ts)), Ts_(Ts) {}
  double update(double q_m) {
    if (!started_) q_previous_ = q_m, started_ = true;
    w_ = link_speed_step(w_, q_previous_, q_m, a_, Ts_);
    q_previous_ = q_m;
    return w_;
  }
  void reset() { started_ = false, w_ = 0.0, q_previous_ = 0.0; }
  double gain() const { return a_; }  // a

 private:
  double a_, Ts_;
  bool started_ = false;
  double w_ = 0.0, q_previous_ = 0.0;
};

std::string to_string(SpeedSensing s);

}  // namespace fjtune
