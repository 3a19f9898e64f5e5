#pragma once
// Controllers of MODEL.md section 4, all running on the *nominal* parameters.
//
// Motor-side references: theta_ref = N q_ref, Omega_ref = N w_ref, dOmega_ref = N a_ref,
// optionally plus the nominal static spring deflection N m1 g l1 sin(q_ref)/K and its derivatives
// (deflection compensation, default off), so the link rather than the motor reaches qf.
//
// Cascade PI:  Omega* = Omega_ref + kp_theta (theta_ref - theta_m),  e = Omega* - Omega_m,
//              u = kp_omega e + xi,  T* = sat(u, Kt_nom Imax),  xi += ki_omega e Ts (clamped)
// SMC:         S = K1 e_th + e_Om,
//              u_eq = Jm_nom (dOmega_ref + K1 e_Om) + f_nom Omega_m + tauL,
//              tauL = m1_nom g l1_nom sin(theta_m/N) / (eta_nom N)   (0 when switched off),
//              u_s = Ks sign(S) (phi = 0) or Ks sat(S/phi, 1) (phi > 0),  T* = sat(u_eq + u_s, .)
// Current loop: e = I* - I_m,  u = L_nom wc e + xi + KE_nom Omega_m,  V = sat(u, Vdc),
//              xi += R_nom wc e Ts (clamped)
// Clamping anti-windup: the integral is updated only if u == sat(u) or e·u < 0.
//
// Every controller has the same small interface: torque(reference, measurement), reset(), and
// its only state is its integrator. The simulator dispatches on the variant once per run.
#include <algorithm>
#include <cmath>
#include <variant>

#include "fjtune/params.hpp"

namespace fjtune {

struct MotorReference {
  double theta = 0.0;   // rad
  double Omega = 0.0;   // rad/s
  double dOmega = 0.0;  // rad/s²
};

struct Measurement {
  double q = 0.0;      // link angle, rad (link encoder; not used by the controllers here)
  double theta = 0.0;  // motor angle, rad
  double Omega = 0.0;  // motor speed, rad/s
  double I = 0.0;      // phase current, A
};

inline double saturate(double u, double limit) { return std::clamp(u, -limit, limit); }

// Motor-side references from the link reference (q, w, a); `deflection_comp` adds the nominal
// static spring deflection and its first two time derivatives.
inline MotorReference motor_reference(double q, double w, double a, const PlantParams<double>& nom,
                                      bool deflection_comp) {
  MotorReference r{nom.N * q, nom.N * w, nom.N * a};
  if (deflection_comp) {
    const double c = nom.N * nom.m1 * kGravity * nom.l1 / nom.K;
    const double s = std::sin(q);
    const double co = std::cos(q);
    r.theta += c * s;
    r.Omega += c * co * w;
    r.dOmega += c * (co * a - s * w * w);
  }
  return r;
}

// A PI integrator with clamping anti-windup; returns the saturated output. The gain arrives
// pre-multiplied by Ts (xi += ki_Ts e): the loop's critical path is latency-bound.
class ClampedPi {
 public:
  double step(double e, double u_without_integral, double ki_Ts, double limit) {
    const double u = u_without_integral + xi_;
    const double y = saturate(u, limit);
    if (u == y || e * u < 0.0) xi_ += ki_Ts * e;
    return y;
  }
  void reset() { xi_ = 0.0; }
  double integral() const { return xi_; }

 private:
  double xi_ = 0.0;
};

struct PiGains {
  double kp_theta = 78.5;     // position gain, 1/s
  double kp_omega = 3.66e-3;  // speed proportional gain, N·m·s/rad
  double ki_omega = 0.287;    // speed integral gain, N·m/rad
  bool deflection_comp = false;
};

struct SmcGains {
  double K1 = 50.0;    // surface slope, 1/s
  double Ks = 0.02;    // switching gain, N·m
  double phi = 2.0;    // boundary layer width, rad/s (0: pure sign)
  bool load_comp = true;        // rigid-joint load estimate in u_eq
  bool deflection_comp = false;
};

struct CurrentLoopGains {
  double bandwidth_hz = 500.0;  // current-loop bandwidth fc, Hz
};

struct DriveLimits {
  double Vdc = 24.0;  // voltage limit, V
  double Imax = 8.0;  // current (torque) limit, A
};

class CascadePi {
 public:
  CascadePi(const PiGains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts)
      : g_(g), torque_limit_(nom.Kt * d.Imax), ki_Ts_(g.ki_omega * Ts) {}
  double torque(const MotorReference& r, const Measurement& m) {
    const double Omega_star = r.Omega + g_.kp_theta * (r.theta - m.theta);
    const double e = Omega_star - m.Omega;
    return speed_pi_.step(e, g_.kp_omega * e, ki_Ts_, torque_limit_);
  }
  void reset() { speed_pi_.reset(); }
  double surface() const { return 0.0; }  // no sliding surface
  static constexpr bool kHasSurface = false;

 private:
  PiGains g_;
  double torque_limit_;
  double ki_Ts_;
  ClampedPi speed_pi_;
};

class SlidingMode {
 public:
  SlidingMode(const SmcGains& g, const PlantParams<double>& nom, const DriveLimits& d)
      : g_(g), nom_(nom), torque_limit_(nom.Kt * d.Imax) {}
  double torque(const MotorReference& r, const Measurement& m) {
    const double e_th = r.theta - m.theta;
    const double e_Om = r.Omega - m.Omega;
    S_ = g_.K1 * e_th + e_Om;
    const double tauL =
        g_.load_comp ? gravity_torque(nom_, m.theta / nom_.N) / (nom_.eta * nom_.N) : 0.0;
    const double u_eq = nom_.Jm * (r.dOmega + g_.K1 * e_Om) + nom_.f * m.Omega + tauL;
    double u_s;
    if (g_.phi > 0.0) {
      u_s = g_.Ks * saturate(S_ / g_.phi, 1.0);
    } else {
      u_s = g_.Ks * static_cast<double>((S_ > 0.0) - (S_ < 0.0));
    }
    return saturate(u_eq + u_s, torque_limit_);
  }
  void reset() { S_ = 0.0; }
  double surface() const { return S_; }  // S of the last call, rad/s
  static constexpr bool kHasSurface = true;

 private:
  SmcGains g_;
  PlantParams<double> nom_;
  double torque_limit_;
  double S_ = 0.0;
};

class CurrentLoop {
 public:
  CurrentLoop(const CurrentLoopGains& g, const PlantParams<double>& nom, const DriveLimits& d,
              double Ts)
      : kp_(nom.L * 2.0 * M_PI * g.bandwidth_hz), ki_Ts_(nom.R * 2.0 * M_PI * g.bandwidth_hz * Ts),
        nom_KE_(nom.KE), Vdc_(d.Vdc) {}
  double voltage(double I_ref, const Measurement& m) {
    const double e = I_ref - m.I;
    return pi_.step(e, kp_ * e + nom_KE_ * m.Omega, ki_Ts_, Vdc_);
  }
  void reset() { pi_.reset(); }

 private:
  double kp_;     // L_nom wc, V/A
  double ki_Ts_;  // R_nom wc Ts, V/A
  double nom_KE_, Vdc_;
  ClampedPi pi_;
};

enum class ControllerKind { Pi, Smc };
using PositionController = std::variant<CascadePi, SlidingMode>;

}  // namespace fjtune
