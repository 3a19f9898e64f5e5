#pragma once
// Closed-loop metrics of docs/model.md section 6, accumulated on the fly from the true states.
// Integrals are left Riemann sums over k = 0 … n-1; maxima and the final error over k = 0 … n;
// tv_voltage sums |V_k - V_k-1| for k = 1 … n.
// When qf == qi (no net move) overshoot is 0 and the settling band is 0.02 rad.
// residual_vibration: how much the link still shakes once the reference has stopped, the RMS
// of q about its own mean over the samples of the hold, t_k in [t_move_end, t_end] (k = n
// included; t_move_end = tf for a cubic or quintic, the end of the last move for waypoints):
//   residual_vibration = sqrt(mean_k (q_k - mean_k q)²)
// A static offset (the spring's deflection) does not count, only the motion about it; a
// sinusoid of amplitude a reads a/sqrt(2). 0 when the hold has fewer than two samples.
#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>

namespace fjtune {

struct Metrics {
  double iae_q = 0.0;          // Σ |e_q| Ts, rad·s
  double ise_q = 0.0;          // Σ e_q² Ts, rad²·s
  double itae_q = 0.0;         // Σ t |e_q| Ts, rad·s²
  double itae_theta = 0.0;     // Σ t |theta_ref - theta| / N Ts, rad·s²
  double max_abs_e_q = 0.0;    // rad
  double final_e_q = 0.0;      // e_q at t_end, rad
  double overshoot = 0.0;      // fraction of |qf - qi|
  double settling_time = 0.0;  // s
  double peak_current = 0.0;   // A
  double rms_current = 0.0;    // A
  double peak_voltage = 0.0;   // V
  double tv_voltage = 0.0;     // V
  double copper_energy = 0.0;  // J
  double residual_vibration = 0.0;  // RMS of q about its mean after the move, rad
};

struct MetricInfo {
  std::string_view name;
  std::string_view unit;
  double Metrics::*member;
};

inline constexpr std::array<MetricInfo, 14> kMetricInfo{{
    {"iae_q", "rad s", &Metrics::iae_q},
    {"ise_q", "rad^2 s", &Metrics::ise_q},
    {"itae_q", "rad s^2", &Metrics::itae_q},
    {"itae_theta", "rad s^2", &Metrics::itae_theta},
    {"max_abs_e_q", "rad", &Metrics::max_abs_e_q},
    {"final_e_q", "rad", &Metrics::final_e_q},
    {"overshoot", "1", &Metrics::overshoot},
    {"settling_time", "s", &Metrics::settling_time},
    {"peak_current", "A", &Metrics::peak_current},
    {"rms_current", "A", &Metrics::rms_current},
    {"peak_voltage", "V", &Metrics::peak_voltage},
    {"tv_voltage", "V", &Metrics::tv_voltage},
    {"copper_energy", "J", &Metrics::copper_energy},
    {"residual_vibration", "rad", &Metrics::residual_vibration},
}};

// Index of a metric in kMetricInfo by name; kMetricInfo.size() when there is none.
constexpr std::size_t metric_index(std::string_view name) {
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (kMetricInfo[i].name == name) return i;
  return kMetricInfo.size();
}

// The cost of a run that did not complete, and the ceiling of any cost: finite, never NaN.
inline constexpr double kDivergedCost = 1e6;

// Σ w_i metric_i (terms with w_i > 0) for a run that completed; for one that did not, or a sum
// that is not finite, kDivergedCost × (2 - t_stop / t_end): lower the longer it survived.
// Shared by tuning and the robustness report, so that both rank runs the same way.
inline double weighted_cost(const Metrics& m, bool completed, double t_stop, double t_end,
                            const std::array<double, kMetricInfo.size()>& weights) {
  const double diverged = kDivergedCost * (2.0 - std::clamp(t_stop / t_end, 0.0, 1.0));
  if (!completed) return diverged;
  double cost = 0.0;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (weights[i] > 0) cost += weights[i] * (m.*kMetricInfo[i].member);
  return std::isfinite(cost) ? std::min(cost, kDivergedCost) : diverged;
}

// One sample's worth of what the metrics need.
struct MetricSample {
  double t, q_ref, q, theta_ref, theta, I, V;
};

class MetricsAccumulator {
 public:
  // `move_end`: when the reference stops moving (s), the start of residual_vibration's window.
  MetricsAccumulator(double Ts, double N, double R_true, double qi, double qf, double move_end)
      : Ts_(Ts), N_(N), R_(R_true), qf_(qf),
        direction_(qf > qi ? 1.0 : (qf < qi ? -1.0 : 0.0)),
        span_(std::abs(qf - qi)),
        band_(span_ > 0 ? 0.02 * span_ : 0.02),
        hold_from_(move_end - 0.5 * Ts) {}

  // Call for k = 0 … n in order; `last` marks k = n (excluded from the Riemann sums).
  void add(const MetricSample& s, bool last) {
    const double e_q = s.q_ref - s.q;
    const double abs_e = std::abs(e_q);
    if (!last) {
      m_.iae_q += abs_e * Ts_;
      m_.ise_q += e_q * e_q * Ts_;
      m_.itae_q += s.t * abs_e * Ts_;
      m_.itae_theta += s.t * std::abs(s.theta_ref - s.theta) / N_ * Ts_;
      m_.copper_energy += R_ * s.I * s.I * Ts_;
    }
    m_.max_abs_e_q = std::max(m_.max_abs_e_q, abs_e);
    m_.final_e_q = e_q;
    overshoot_ = std::max(overshoot_, (s.q - qf_) * direction_);
    if (std::abs(s.q - qf_) > band_) m_.settling_time = s.t + Ts_;
    m_.peak_current = std::max(m_.peak_current, std::abs(s.I));
    sum_I2_ += s.I * s.I;
    m_.peak_voltage = std::max(m_.peak_voltage, std::abs(s.V));
    if (s.t >= hold_from_) {  // about qf, so that the sums keep their digits
      const double d = s.q - qf_;
      hold_sum_ += d;
      hold_sum2_ += d * d;
      ++hold_count_;
    }
    if (count_ > 0) m_.tv_voltage += std::abs(s.V - V_previous_);
    V_previous_ = s.V;
    ++count_;
  }

  Metrics result() const {
    Metrics m = m_;
    m.overshoot = span_ > 0 ? std::max(0.0, overshoot_) / span_ : 0.0;
    m.rms_current = count_ > 0 ? std::sqrt(sum_I2_ / static_cast<double>(count_)) : 0.0;
    if (hold_count_ > 1) {
      const double c = static_cast<double>(hold_count_);
      const double mean = hold_sum_ / c;
      m.residual_vibration = std::sqrt(std::max(0.0, hold_sum2_ / c - mean * mean));
    }
    return m;
  }

 private:
  double Ts_, N_, R_, qf_, direction_, span_, band_, hold_from_;
  double hold_sum_ = 0.0, hold_sum2_ = 0.0;  // Σ (q - qf), Σ (q - qf)² over the hold
  long hold_count_ = 0;
  Metrics m_;
  double overshoot_ = 0.0;
  double sum_I2_ = 0.0;
  double V_previous_ = 0.0;
  long count_ = 0;
};

}  // namespace fjtune
