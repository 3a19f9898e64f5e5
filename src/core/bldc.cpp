// The three-phase BLDC drive (include/fjtune/bldc.hpp; docs/model.md section 11).
#include "fjtune/bldc.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>

#include "fjtune/scenario.hpp"
#include "fjtune/sine.hpp"

namespace fjtune {
namespace {

constexpr double kPi = std::numbers::pi;

// wrap(x) into (-pi, pi].
double wrap(double x) {
  double r = std::fmod(x + kPi, 2 * kPi);
  if (r <= 0) r += 2 * kPi;
  return r - kPi;
}

}  // namespace

BldcResolved resolve(const BldcMachine& m, const PlantParams<double>& plant) {
  BldcResolved r;
  r.p = m.p;
  r.Rph = m.Rph.value_or(plant.R / 2);
  const double Ls = m.Ls.value_or(plant.L / 2 + m.M);
  r.Lp = Ls - m.M;
  r.ke = m.ke_ph.value_or(plant.KE / 2);
  r.kt = m.kt_ph.value_or(plant.Kt / 2);
  r.shape = m.emf_shape;
  r.flat_width = m.flat_width;
  r.hall_offset = m.hall_offset;
  return r;
}

PlantParams<double> dc_equivalent(const BldcMachine& m, const PlantParams<double>& plant) {
  const BldcResolved r = resolve(m, plant);
  PlantParams<double> p = plant;
  p.R = 2 * r.Rph;
  p.L = 2 * r.Lp;
  p.KE = 2 * r.ke;
  p.Kt = 2 * r.kt;
  return p;
}

double emf_shape(const BldcResolved& m, double th) {
  if (m.shape == EmfShape::Sinusoidal) return sine(th);
  const double s = kPi / 2 - std::abs(wrap(th - kPi / 2));
  if (m.flat_width >= kPi) return s > 0 ? 1.0 : s < 0 ? -1.0 : 0.0;
  return std::clamp(s * 2 / (kPi - m.flat_width), -1.0, 1.0);
}

std::array<double, 3> phase_shapes(const BldcResolved& m, double th_e) {
  return {emf_shape(m, th_e), emf_shape(m, th_e - 2 * kPi / 3), emf_shape(m, th_e - 4 * kPi / 3)};
}

int hall_sector(double th_h) {
  double r = std::fmod(th_h - kPi / 6, 2 * kPi);
  if (r < 0) r += 2 * kPi;
  const int s = static_cast<int>(std::floor(r / (kPi / 3)));
  return std::clamp(s, 0, 5);
}

double drive_metric(const DriveMetrics& d, std::size_t i) {
  switch (i) {
    case 0: return d.rms_phase_current;
    case 1: return d.peak_phase_current;
    case 2: return d.torque_ripple6;
    case 3: return d.speed_ripple6;
    case 4: return d.f_e_window;
    case 5: return static_cast<double>(d.switch_count);
    case 6: return d.f_sw_mean;
    default: return static_cast<double>(d.commutations);
  }
}

BldcDrive::BldcDrive(const Scenario& sc)
    : m_(resolve(sc.bldc, sc.plant[0])), plant_(sc.plant[0]), Vdc_(sc.drive.Vdc), Ts_(sc.simulation.Ts),
      h_(sc.simulation.Ts / sc.inverter.n_fast), t_end_(static_cast<double>(sc.sample_count()) * sc.simulation.Ts),
      window_lo_(0.25 * sc.trajectory.tf), window_hi_(std::min(0.75 * sc.trajectory.tf, t_end_)),
      n_fast_(sc.inverter.n_fast), dead_steps_(sc.inverter.dead_steps), control_(sc.inverter.current_control),
      sensing_(sc.inverter.current_sensing), commutation_(sc.inverter.commutation), band_(sc.inverter.band) {}

const std::string& BldcDrive::error() {
  static const std::string none;
  return none;
}

double BldcDrive::torque(const Full& y) const {
  const std::array<double, 3> f = phase_shapes(m_, m_.p * y[2]);
  return m_.kt * (f[0] * y[4] + f[1] * y[5] + f[2] * y[6]);
}

double BldcDrive::measured_current(const Full& y, int sector) const {
  const auto& ph = kSectorPhases[static_cast<std::size_t>(sector)];
  const double pair = (y[4 + ph[0]] - y[4 + ph[1]]) / 2;
  if (sensing_ == CurrentSensing::Pair) return pair;
  const double sigma = y[4 + ph[0]] - y[4 + ph[1]] >= 0 ? 1.0 : -1.0;
  return sigma * (std::abs(y[4]) + std::abs(y[5]) + std::abs(y[6])) / 2;
}

BldcDrive::Full BldcDrive::derivative(const Full& y, const std::array<bool, 3>& conducting, const std::array<double, 3>& v) const {
  const PlantParams<double>& p = plant_;
  const double q = y[0], w = y[1], th = y[2], Om = y[3];
  const double th_e = m_.p * th;
  const std::array<double, 3> f = phase_shapes(m_, th_e);
  std::array<double, 3> e;
  for (int x = 0; x < 3; ++x) e[x] = m_.ke * f[x] * Om;
  const double Te = m_.kt * (f[0] * y[4] + f[1] * y[5] + f[2] * y[6]);
  Full d{};
  const int count = conducting[0] + conducting[1] + conducting[2];
  if (count >= 2) {
    double vN = 0;
    if (count == 3) {
      vN = (v[0] + v[1] + v[2] - e[0] - e[1] - e[2]) / 3;
    } else {
      for (int x = 0; x < 3; ++x)
        if (conducting[x]) vN += (v[x] - e[x]) / 2;
    }
    for (int x = 0; x < 3; ++x)
      d[4 + x] = conducting[x] ? (v[x] - vN - m_.Rph * y[4 + x] - e[x]) / m_.Lp : 0.0;
  }
  const double tau_s = p.K * (th / p.N - q) + p.Ds * (Om / p.N - w);
  d[0] = w;
  d[1] = (tau_s - p.m1 * kGravity * p.l1 * sine(q) - p.b1 * w) / p.J1;
  d[2] = Om;
  d[3] = (Te - motor_friction(p, Om) - tau_s / (p.eta * p.N)) / p.Jm;
  return d;
}

BldcDrive::Full BldcDrive::rk4(const Full& y, double tau, const std::array<bool, 3>& conducting,
                               const std::array<double, 3>& v) const {
  Full s;
  const Full k1 = derivative(y, conducting, v);
  for (int i = 0; i < 7; ++i) s[i] = y[i] + 0.5 * tau * k1[i];
  const Full k2 = derivative(s, conducting, v);
  for (int i = 0; i < 7; ++i) s[i] = y[i] + 0.5 * tau * k2[i];
  const Full k3 = derivative(s, conducting, v);
  for (int i = 0; i < 7; ++i) s[i] = y[i] + tau * k3[i];
  const Full k4 = derivative(s, conducting, v);
  Full out;
  for (int i = 0; i < 7; ++i) out[i] = y[i] + (tau / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  return out;
}

void BldcDrive::read_halls() {
  const int s = hall_sector(m_.p * y_[2] + m_.hall_offset);
  if (s == sector_) return;
  ++commutations_;
  if (commutation_ == Commutation::Ideal) {
    const auto& old = kSectorPhases[static_cast<std::size_t>(sector_)];
    const auto& now = kSectorPhases[static_cast<std::size_t>(s)];
    const double I = (y_[4 + old[0]] - y_[4 + old[1]]) / 2;
    y_[4 + now[0]] = I;
    y_[4 + now[1]] = -I;
    y_[4 + now[2]] = 0.0;
  }
  sector_ = s;
}

void BldcDrive::start(State& x) {
  y_ = {x[kQ], x[kW], x[kTheta], x[kOmega], 0.0, 0.0, 0.0};
  sector_ = hall_sector(m_.p * y_[2] + m_.hall_offset);
  const auto& ph = kSectorPhases[static_cast<std::size_t>(sector_)];
  const double I0 = plant_.m1 * kGravity * plant_.l1 * sine(y_[0]) / (plant_.eta * plant_.N * 2 * m_.kt);
  y_[4 + ph[0]] = I0;
  y_[4 + ph[1]] = -I0;
  u_ = 1;
  dead_left_ = 0;
  k_ = 0;
  x[kI] = measured_current(y_, sector_);
}

double BldcDrive::sample(double I_ref, double V, bool last) {
  // The sample's phase values at t_k (after the commutation of step 1, done by step()/start()).
  const double i2 = y_[4] * y_[4] + y_[5] * y_[5] + y_[6] * y_[6];
  if (!last) copper_ += m_.Rph * i2 * Ts_;
  sum_phase2_ += i2 / 3;
  ++samples_;
  peak_phase_ = std::max({peak_phase_, std::abs(y_[4]), std::abs(y_[5]), std::abs(y_[6])});
  row_ = {y_[4], y_[5], y_[6], torque(y_), sector_};
  if (last) return control_ == CurrentControl::Averaged ? V : V_logged_;

  const double t_k = static_cast<double>(k_) * Ts_;
  double commanded = 0.0;
  for (int j = 0; j < n_fast_; ++j) {
    const double t = t_k + j * h_;
    if (j > 0) read_halls();
    const auto& ph = kSectorPhases[static_cast<std::size_t>(sector_)];
    std::array<double, 3> v{0.0, 0.0, 0.0};
    std::array<bool, 3> driven{false, false, false};
    if (control_ == CurrentControl::Averaged) {
      v[ph[0]] = (Vdc_ + V) / 2;
      v[ph[1]] = (Vdc_ - V) / 2;
      driven[ph[0]] = driven[ph[1]] = true;
    } else {
      const double e = I_ref - measured_current(y_, sector_);
      const int before = u_;
      if (e > band_ / 2) u_ = 1;
      else if (e < -band_ / 2) u_ = -1;
      if (u_ != before) {
        ++switches_;
        dead_left_ = dead_steps_;
      }
      commanded += u_ * Vdc_;
      if (dead_left_ > 0) {
        --dead_left_;  // this fine step is one of the dead time's
      } else {
        v[ph[0]] = u_ > 0 ? Vdc_ : 0.0;
        v[ph[1]] = u_ > 0 ? 0.0 : Vdc_;
        driven[ph[0]] = driven[ph[1]] = true;
      }
    }
    if (t >= window_lo_ && t < window_hi_) {
      win_t_.push_back(t);
      win_th_.push_back(m_.p * y_[2]);
      win_Te_.push_back(torque(y_));
      win_Om_.push_back(y_[3]);
    }
    // 11.4: the legs over this fine step, the off legs' diodes re-derived at every pass.
    const int held_open = commutation_ == Commutation::Ideal ? ph[2] : -1;
    std::array<bool, 3> locked{false, false, false};  // a diode that turned off in this fine step
    double tau = h_;
    for (int pass = 1;; ++pass) {
      std::array<bool, 3> conducting = driven;
      std::array<double, 3> vt = v;
      std::array<int, 3> dir{0, 0, 0};  // +1 lower diode, -1 upper diode
      for (int x = 0; x < 3; ++x) {
        if (driven[x] || locked[x] || x == held_open) continue;
        const double i = y_[4 + x];
        if (i > 0) conducting[x] = true, vt[x] = 0.0, dir[x] = 1;
        else if (i < 0) conducting[x] = true, vt[x] = Vdc_, dir[x] = -1;
      }
      // A leg with no current conducts when its open-circuit voltage leaves the rails.
      const std::array<double, 3> f = phase_shapes(m_, m_.p * y_[2]);
      for (int x = 0; x < 3; ++x) {
        if (conducting[x] || locked[x] || x == held_open) continue;
        double vN = 0;
        int others = 0;
        for (int z = 0; z < 3; ++z)
          if (z != x && conducting[z]) {
            vN += vt[z] - m_.ke * f[z] * y_[3];
            ++others;
          }
        if (others == 0) continue;
        vN /= others;
        const double v_oc = vN + m_.ke * f[x] * y_[3];
        if (v_oc > Vdc_) conducting[x] = true, vt[x] = Vdc_, dir[x] = -1;
        else if (v_oc < 0) conducting[x] = true, vt[x] = 0.0, dir[x] = 1;
      }
      if (conducting[0] + conducting[1] + conducting[2] <= 1) {
        y_[4] = y_[5] = y_[6] = 0.0;
      }
      const Full y0 = y_;
      const Full trial = rk4(y0, tau, conducting, vt);
      double alpha = std::numeric_limits<double>::infinity();
      std::array<double, 3> alpha_x;
      alpha_x.fill(std::numeric_limits<double>::infinity());
      for (int x = 0; x < 3; ++x)
        if (dir[x] != 0 && dir[x] * trial[4 + x] <= 0) {
          const double i0 = y0[4 + x], i1 = trial[4 + x];
          alpha_x[x] = i0 == i1 ? 0.0 : i0 / (i0 - i1);
          alpha = std::min(alpha, alpha_x[x]);
        }
      if (!std::isfinite(alpha) || pass == 4) {
        y_ = trial;
        break;
      }
      if (alpha >= 1) {
        y_ = trial;
        for (int x = 0; x < 3; ++x)
          if (std::isfinite(alpha_x[x])) y_[4 + x] = 0.0;
        break;
      }
      if (alpha > 0) y_ = rk4(y0, alpha * tau, conducting, vt);
      for (int x = 0; x < 3; ++x)
        if (dir[x] != 0 && (alpha_x[x] <= alpha * (1 + 1e-9) || dir[x] * y_[4 + x] <= 0)) {
          y_[4 + x] = 0.0;
          locked[x] = true;
        }
      int carrying = 0;
      for (int x = 0; x < 3; ++x) carrying += y_[4 + x] != 0.0;
      if (carrying == 2) {
        int a = -1, b = -1;
        for (int x = 0; x < 3; ++x)
          if (y_[4 + x] != 0.0) (a < 0 ? a : b) = x;
        const double I = (y_[4 + a] - y_[4 + b]) / 2;
        y_[4 + a] = I;
        y_[4 + b] = -I;
      } else {
        y_[4] = y_[5] = y_[6] = 0.0;
      }
      tau = (1 - alpha) * tau;
    }
  }
  V_logged_ = control_ == CurrentControl::Averaged ? V : commanded / n_fast_;
  return V_logged_;
}

bool BldcDrive::step(State& x, const Input&, double, double) {
  ++k_;
  read_halls();  // 11.6 step 1 of the next sample
  x[kQ] = y_[0];
  x[kW] = y_[1];
  x[kTheta] = y_[2];
  x[kOmega] = y_[3];
  x[kI] = measured_current(y_, sector_);
  return true;
}

DriveMetrics BldcDrive::metrics() const {
  DriveMetrics d;
  d.rms_phase_current = samples_ > 0 ? std::sqrt(sum_phase2_ / static_cast<double>(samples_)) : 0.0;
  d.peak_phase_current = peak_phase_;
  d.switch_count = switches_;
  d.f_sw_mean = static_cast<double>(switches_) / (2 * t_end_);
  d.commutations = commutations_;
  const std::size_t M = win_th_.size();
  bool monotonic = M >= 3;
  for (std::size_t i = 1; monotonic && i < M; ++i) {
    const double a = win_th_[i] - win_th_[i - 1], b = win_th_[1] - win_th_[0];
    monotonic = a != 0 && (a > 0) == (b > 0);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!monotonic) {
    d.torque_ripple6 = d.speed_ripple6 = d.f_e_window = nan;
    return d;
  }
  const double Phi = std::abs(win_th_[M - 1] - win_th_[0]);
  std::complex<double> sT = 0, sO = 0;
  double norm = 0;
  for (std::size_t i = 0; i + 1 < M; ++i) {
    const double phi = std::abs(win_th_[i] - win_th_[0]);
    const double s = std::sin(kPi * phi / Phi);
    const double wD = s * s * std::abs(win_th_[i + 1] - win_th_[i]);
    const std::complex<double> rot = std::polar(1.0, -6 * win_th_[i]);
    sT += wD * win_Te_[i] * rot;
    sO += wD * win_Om_[i] * rot;
    norm += wD;
  }
  d.torque_ripple6 = norm > 0 ? 2 * std::abs(sT) / norm : nan;
  d.speed_ripple6 = norm > 0 ? 2 * std::abs(sO) / norm : nan;
  d.f_e_window = Phi / (2 * kPi * (win_t_[M - 1] - win_t_[0]));
  return d;
}

}  // namespace fjtune
