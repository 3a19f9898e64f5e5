#pragma once
// Link-side control of one joint, docs/model.md section 12: the laws that also read the link encoder
// q_m and the link-speed estimate w_m, place the motor where the link needs it (the nominal flat
// inverse) and damp the joint mode.
//
// Nominal flat inverse (12.3), with g(q) = m1 g l1 sin q and nominal parameters, Ds_nom left out:
//   tau_r   = J1 a + b1 w + g(q),   tau_r' = J1 j + b1 a + g'(q) w,
//   tau_r'' = J1 s + b1 j + g'(q) a + g''(q) w²,
//   theta_r = N (q + tau_r/K),  Omega_r = N (w + tau_r'/K),  dOmega_r = N (a + tau_r''/K),
//   T_ff = Jm dOmega_r + F(Omega_r) + tau_r/(eta N)       (F: the whole nominal friction law)
// Quasi-static inverse (12.3): theta_d = N (q + g/K), Omega_d = N w (1 + g'/K),
//   dOmega_d = N (a (1 + g'/K) + w² g''/K),  T_d = Jm dOmega_d + F(Omega_d) + (J1 a + b1 w + g)/(eta N)
// pdg (12.4): u = T_d + Kp (theta_d - theta_m) + Kd (Omega_d - Omega_m) + Ki_q z
// sfb (12.5): u = T_ff + k_q e_q + k_w (w_ref - w_m) + k_th (theta_r - theta_m)
//                 + k_Om (Omega_r - Omega_m) + k_z z,  k from a discrete LQR (sfb_lqr_gains)
// composite (12.6): v = a_ref + kd_q (w_ref - w_m) + kp_q (q_ref - q_m) + ki_q z,
//                 u = J_r v + F(Omega_d) + (b1 w_ref + g(q_m))/(eta N)                 (slow, rigid)
//                     + Kf ((N w_m - Omega_m) - (N w_ref - Omega_d)),  J_r = Jm N + J1/(eta N)  (fast)
// All: T* = sat(u, Kt_nom Imax); then the link integral z += e_q Ts, e_q = q_ref - q_m, only if
// u == T* or e_q u < 0 (the clamping rule of section 4).
// On an arm (12.9) the loop hands each joint its references from the whole nominal arm
// (ControlInput::arm: pdg's quasi-static inverse, sfb's flat one) and, for composite, the rigid
// arm's torque at the measured angles, A(q_m) v + c(q_m, w_m) + G(q_m) (ControlInput::arm_rigid),
// which replaces J1 v + g(q_m) in the slow part; sfb designs each joint on A_jj(qf), dG_j/dq_j(qf).
//
// Each law's sample map is one pair of function templates over the scalar (`output<T>`,
// `advance<T>`), which torque() runs in double and the linear analysis
// (src/analysis/controllers_linear.cpp) differentiates with Eigen's AutoDiffScalar: no second copy
// of a law. controllers.hpp's laws have the same shape.
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>

#include "fjtune/control_basics.hpp"
#include "fjtune/params.hpp"
#include "fjtune/sine.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune {

// The nominal flat inverse of 12.3 along the link reference (q, w, a, j, s).
inline FlatReference flat_inverse(const ReferenceSample& r, const PlantParams<double>& nom) {
  const double mgl = nom.m1 * kGravity * nom.l1;
  const double g = mgl * std::sin(r.q), g1 = mgl * std::cos(r.q), g2 = -g;
  const double tau = nom.J1 * r.a + nom.b1 * r.w + g;
  const double tau1 = nom.J1 * r.j + nom.b1 * r.a + g1 * r.w;
  const double tau2 = nom.J1 * r.s + nom.b1 * r.j + g1 * r.a + g2 * r.w * r.w;
  FlatReference f;
  f.theta = nom.N * (r.q + tau / nom.K);
  f.Omega = nom.N * (r.w + tau1 / nom.K);
  f.dOmega = nom.N * (r.a + tau2 / nom.K);
  f.torque = nom.Jm * f.dOmega + motor_friction(nom, f.Omega) + tau / (nom.eta * nom.N);
  return f;
}

// The quasi-static inverse of 12.3: only the static deflection g(q_ref)/K.
inline FlatReference quasi_static_inverse(const ReferenceSample& r, const PlantParams<double>& nom) {
  const double mgl = nom.m1 * kGravity * nom.l1;
  const double g = mgl * std::sin(r.q), g1 = mgl * std::cos(r.q), g2 = -g;
  FlatReference d;
  d.theta = nom.N * (r.q + g / nom.K);
  d.Omega = nom.N * r.w * (1.0 + g1 / nom.K);
  d.dOmega = nom.N * (r.a * (1.0 + g1 / nom.K) + r.w * r.w * g2 / nom.K);
  d.torque = nom.Jm * d.dOmega + motor_friction(nom, d.Omega) + (nom.J1 * r.a + nom.b1 * r.w + g) / (nom.eta * nom.N);
  return d;
}

// docs/model.md 12.9: the arm's inverses along every joint's reference, from the nominal arm
// (A, c, G of section 8): the flat inverse, tau_r = A(q) a + c(q, w) + G(q) + b∘w, theta_r = N∘(q +
// K⁻¹∘tau_r) and Omega_r, dOmega_r from tau_r' and tau_r'' (exact second-order jets in t), T_ff =
// Jm dOmega_r + F(Omega_r) + tau_r/(eta N); or the quasi-static one, theta_d = N∘(q + K⁻¹∘G(q)),
// Omega_d, dOmega_d its time derivatives (the jets of G), T_d = Jm dOmega_d + F(Omega_d) + tau_r/(eta N).
// For n = 1 these are flat_inverse and quasi_static_inverse to rounding. src/core/arm_reference.cpp,
// instantiated for 1 .. kMaxJoints joints.
template <int NJ>
std::array<FlatReference, NJ> arm_inverse(ArmReference kind, const std::array<PlantParams<double>, NJ>& nominal,
                                          const std::array<ReferenceSample, NJ>& reference);
// docs/model.md 12.9: each joint's sfb design model in the nominal arm at rest at q0: J1 := A_jj(q0),
// gravity stiffness dG_j/dq_j(q0).
template <int NJ>
std::array<JointDesignModel, NJ> arm_design_models(const std::array<PlantParams<double>, NJ>& nominal,
                                                   const std::array<double, NJ>& q0);

// The link integral z (rad·s) of both laws: z += e_q Ts, e_q = q_ref - q_m, after the sample's
// output, with the clamping rule of section 4 (`integrates`).
template <class T>
FJTUNE_ALWAYS_INLINE T link_error(const ControlInputT<T>& in) {
  return in.link.q - in.m.q;
}

// What the link-side laws share around their output<T>: the link integral z as their one state
// (and log channel), advanced by e_q Ts under the clamping rule, and T* = sat(u, Kt_nom Imax).
// A law derives from LinkIntegralLaw<Law> and writes output<T> alone.
template <class Law>
class LinkIntegralLaw : public SampledLaw<Law, 1, 1> {
 public:
  template <class T>
  using States = std::array<T, 1>;
  template <class T>
  using Channels = std::array<T, 1>;

  LinkIntegralLaw() = default;
  LinkIntegralLaw(double torque_limit, double Ts) : torque_limit_(torque_limit), Ts_(Ts) {}
  template <class T>
  FJTUNE_ALWAYS_INLINE States<T> advance(const ControlInputT<T>& in, const States<T>& x) const {
    return {x[0] + link_error(in) * Ts_};
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE T step(const ControlInputT<T>& in, States<T>& x, Channels<T>& channels) const {
    const T u = static_cast<const Law&>(*this).output(in, x);
    const T y = saturate(u, torque_limit_);
    advance_where(integrates(u, y, link_error(in)), x, [&] { return advance(in, x); });
    channels[0] = x[0];
    return y;
  }

 protected:
  double torque_limit_, Ts_;  // shared by a batch's lanes (the laws' shared())
};

// docs/model.md 12.4: motor PD on the quasi-static motor references, with the gravity feedforward and
// a link integral (Ki_q = 0: De Luca & Tomei's regulator).
template <class P = double>
class PdGravityT : public LinkIntegralLaw<PdGravityT<P>> {
 public:
  template <class T>
  using States = std::array<T, 1>;
  struct Gains {
    double Kp = 0.05;    // motor-side stiffness, N·m/rad
    double Kd = 4e-4;    // motor-side damping, N·m·s/rad
    double Ki_q = 30.0;  // link integral gain, N·m/(rad·s)
    bool deflection_comp = false;  // not used: theta_d already holds the deflection (12.3); the loop's interface
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "pdg";
  static constexpr std::string_view kDisplayName = "PDG";
  static constexpr std::string_view kDescription =
      "motor PD with gravity and deflection compensation and a link integral (docs/model.md section 12.4)";
  static constexpr std::array<GainField<Gains>, 3> kGains{{
      {"Kp", "N m/rad", "motor-side PD stiffness on theta_d - theta_m", &Gains::Kp, 5e-4, 5.0},
      {"Kd", "N m s/rad", "motor-side PD damping on Omega_d - Omega_m", &Gains::Kd, 4e-6, 4e-2},
      {"Ki_q", "N m/(rad s)", "gain of the link integral z (0: no integral, q_m unused)", &Gains::Ki_q, 0.3, 3000.0},
  }};
  static constexpr std::array<FlagField<Gains>, 0> kFlags{};
  static constexpr std::array<ChannelSpec, 1> kChannels{{{"z", "rad s", "integral of the link error q_ref - q_m"}}};
  static constexpr bool kUsesLoadEstimate = false;
  static constexpr bool kUsesLink = true;  // reads q_m, the link reference (and w_m) from ControlInput
  static constexpr ArmReference kArmReference = ArmReference::QuasiStatic;  // its arm form (12.9)

  PdGravityT() = default;
  PdGravityT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts)
      : LinkIntegralLaw<PdGravityT>(nom.Kt * d.Imax, Ts), Kp_(g.Kp), Kd_(g.Kd), Ki_q_(g.Ki_q), nom_(nom) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.Kp_, s.Kd_, s.Ki_q_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.nom_, s.torque_limit_, s.Ts_); }
  // u before the saturation, over any scalar (the linear analysis differentiates it).
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    const FlatReference d = in.arm ? *in.arm : quasi_static_inverse(in.link, nom_);
    return d.torque + Kp_ * (d.theta - in.m.theta) + Kd_ * (d.Omega - in.m.Omega) + Ki_q_ * x[0];
  }
  static std::string no_linearisation(const Gains&) { return {}; }

 private:
  P Kp_, Kd_, Ki_q_;
  PlantParams<double> nom_;
};
using PdGravity = PdGravityT<>;

// The weights of sfb's LQR design (12.5).
struct LqrWeights {
  double q_q = 10.0;     // on the link angle, 1/rad²
  double q_w = 0.0;      // on the link speed, 1/(rad/s)²
  double q_theta = 0.0;  // on the motor angle, 1/rad²
  double q_Omega = 0.0;  // on the motor speed, 1/(rad/s)²
  double q_z = 1e4;      // on the link integral, 1/(rad·s)² (0: a 4-state design, k_z = 0)
  double r = 1.0;        // on the motor torque, 1/(N·m)²
};

// docs/model.md 12.5: k = [k_q, k_w, k_th, k_Om, k_z] of the discrete LQR on the nominal mechanical
// model linearised at rest at q0 (states q, w, theta, Omega; input the motor torque), ZOH at Ts,
// augmented with zeta+ = zeta + Ts (q - q0); the DARE solved by the structure-preserving doubling
// algorithm. src/core/link_design.cpp.
std::array<double, 5> sfb_lqr_gains(const PlantParams<double>& nom, double q0, double Ts, const LqrWeights& w);
// The same on a given design model: J1 and the gravity stiffness g'(q0) in place of the joint's
// J1 and m1 g l1 cos q0 (an arm's joint, 12.9).
std::array<double, 5> sfb_lqr_gains(const PlantParams<double>& nom, const JointDesignModel& model, double Ts,
                                    const LqrWeights& w);

// docs/model.md 12.5: full-state feedback about the flat inverse, with a link integral.
template <class P = double>
class StateFeedbackT : public LinkIntegralLaw<StateFeedbackT<P>> {
 public:
  template <class T>
  using States = std::array<T, 1>;
  struct Gains {
    double q_q = 10.0, q_w = 0.0, q_theta = 0.0, q_Omega = 0.0, q_z = 1e4, r = 1.0;  // LqrWeights
    std::optional<double> design_q;              // linearisation point of the design, rad (default: the target qf)
    std::optional<std::array<double, 5>> k;      // explicit gains [k_q, k_w, k_th, k_Om, k_z] (bypass the design)
    bool deflection_comp = false;  // not used: theta_r holds the deflection (12.3); the loop's interface
    bool operator==(const Gains&) const = default;
    LqrWeights weights() const { return {q_q, q_w, q_theta, q_Omega, q_z, r}; }
  };
  static constexpr std::string_view kName = "sfb";
  static constexpr std::string_view kDisplayName = "SFB";
  static constexpr std::string_view kDescription =
      "full-state feedback with the flat inverse as feedforward, LQR gains and a link integral (docs/model.md section 12.5)";
  // The LQR weights: those of zero default get a box from 0 (linear scale).
  static constexpr std::array<GainField<Gains>, 6> kGains{{
      {"q_q", "1/rad^2", "LQR weight on the link angle", &Gains::q_q, 0.1, 1000.0},
      {"q_w", "1/(rad/s)^2", "LQR weight on the link speed", &Gains::q_w, 0.0, 10.0},
      {"q_theta", "1/rad^2", "LQR weight on the motor angle", &Gains::q_theta, 0.0, 1.0},
      {"q_Omega", "1/(rad/s)^2", "LQR weight on the motor speed", &Gains::q_Omega, 0.0, 1e-3},
      {"q_z", "1/(rad s)^2", "LQR weight on the link integral (0: no integral)", &Gains::q_z, 100.0, 1e6},
      {"r", "1/(N m)^2", "LQR weight on the motor torque", &Gains::r, 0.01, 100.0},
  }};
  static constexpr std::array<FlagField<Gains>, 0> kFlags{};
  static constexpr std::array<ChannelSpec, 1> kChannels{{{"z", "rad s", "integral of the link error q_ref - q_m"}}};
  static constexpr bool kUsesLoadEstimate = false;
  static constexpr bool kUsesLink = true;
  static constexpr ArmReference kArmReference = ArmReference::Flat;  // its arm form (12.9)

  // The gains of these settings: g.k, or the LQR at g.design_q (default target.qf); in an arm, the
  // LQR on the joint's design model at the arm's targets (target.arm, 12.9).
  static std::array<double, 5> resolved_gains(const Gains& g, const PlantParams<double>& nom, double Ts,
                                              const JointTarget& target) {
    if (g.k) return *g.k;
    if (target.arm) return sfb_lqr_gains(nom, *target.arm, Ts, g.weights());
    return sfb_lqr_gains(nom, g.design_q.value_or(target.qf), Ts, g.weights());
  }

  StateFeedbackT() = default;
  StateFeedbackT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts, const JointTarget& target)
      : LinkIntegralLaw<StateFeedbackT>(nom.Kt * d.Imax, Ts), k_(resolved_gains(g, nom, Ts, target)), nom_(nom) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.k_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.nom_, s.torque_limit_, s.Ts_); }
  // u before the saturation, over any scalar (the linear analysis differentiates it).
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    const FlatReference r = in.arm ? *in.arm : flat_inverse(in.link, nom_);
    return r.torque + k_[0] * (in.link.q - in.m.q) + k_[1] * (in.link.w - in.w_m) + k_[2] * (r.theta - in.m.theta) +
           k_[3] * (r.Omega - in.m.Omega) + k_[4] * x[0];
  }
  static std::string no_linearisation(const Gains&) { return {}; }
  const std::array<P, 5>& k() const { return k_; }

 private:
  std::array<P, 5> k_;
  PlantParams<double> nom_;
};
using StateFeedback = StateFeedbackT<>;

// docs/model.md 12.6: singular-perturbation composite control (Spong 1987): a rigid computed torque
// on the link variables (the slow part) plus a damping of the deflection rate in motor units (the
// fast part), with a link integral.
template <class P = double>
class CompositeT : public LinkIntegralLaw<CompositeT<P>> {
 public:
  template <class T>
  using States = std::array<T, 1>;
  struct Gains {
    double kp_q = 900.0;   // link stiffness of the slow part, 1/s²
    double kd_q = 60.0;    // link damping of the slow part, 1/s
    double ki_q = 5400.0;  // link integral of the slow part, 1/s³
    double Kf = 3e-3;      // fast damping of the deflection rate, N·m·s/rad (motor side)
    bool deflection_comp = false;  // not used: Omega_d holds the deflection rate (12.3); the loop's interface
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "composite";
  static constexpr std::string_view kDisplayName = "Composite";
  static constexpr std::string_view kDescription =
      "singular-perturbation composite law: rigid computed torque on the link plus fast damping of the deflection "
      "rate (docs/model.md section 12.6)";
  static constexpr std::array<GainField<Gains>, 4> kGains{{
      {"kp_q", "1/s^2", "slow part: link stiffness on q_ref - q_m", &Gains::kp_q, 9.0, 90000.0},
      {"kd_q", "1/s", "slow part: link damping on w_ref - w_m", &Gains::kd_q, 0.6, 6000.0},
      {"ki_q", "1/s^3", "slow part: gain of the link integral z", &Gains::ki_q, 54.0, 540000.0},
      {"Kf", "N m s/rad", "fast part: damping of the deflection rate N w_m - Omega_m", &Gains::Kf, 3e-5, 0.3},
  }};
  static constexpr std::array<FlagField<Gains>, 0> kFlags{};
  static constexpr std::array<ChannelSpec, 1> kChannels{{{"z", "rad s", "integral of the link error q_ref - q_m"}}};
  static constexpr bool kUsesLoadEstimate = false;
  static constexpr bool kUsesLink = true;
  static constexpr ArmReference kArmReference = ArmReference::RigidArm;  // its arm form (12.9)
  CompositeT() = default;
  CompositeT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts)
      : LinkIntegralLaw<CompositeT>(nom.Kt * d.Imax, Ts), kp_q_(g.kp_q), kd_q_(g.kd_q), ki_q_(g.ki_q), Kf_(g.Kf), nom_(nom),
        J_r_(nom.Jm * nom.N + nom.J1 / (nom.eta * nom.N)) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.kp_q_, s.kd_q_, s.ki_q_, s.Kf_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.nom_, s.J_r_, s.torque_limit_, s.Ts_); }
  // u before the saturation, over any scalar (the linear analysis differentiates it).
  // The slow part's link acceleration v (the loop reads it for the arm's rigid torque, 12.9).
  template <class T>
  FJTUNE_ALWAYS_INLINE T slow_acceleration(const ControlInputT<T>& in, const States<T>& x) const {
    const ReferenceSample& r = in.link;
    return r.a + kd_q_ * (r.w - in.w_m) + kp_q_ * (r.q - in.m.q) + ki_q_ * x[0];
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    const ReferenceSample& r = in.link;
    const FlatReference d = in.arm ? *in.arm : quasi_static_inverse(r, nom_);
    const T v = slow_acceleration(in, x);
    const T fast = Kf_ * ((nom_.N * in.w_m - in.m.Omega) - (nom_.N * r.w - d.Omega));
    if (in.arm) {  // an arm (12.9): diag(eta N)⁻¹ [(A(q_m) + diag(eta N² Jm)) v + c + G(q_m) + b∘w_ref] + F(Omega_d)
      const T slow = nom_.Jm * nom_.N * v + motor_friction(nom_, d.Omega) + (in.arm_rigid + nom_.b1 * r.w) / (nom_.eta * nom_.N);
      return slow + fast;
    }
    const T gravity = nom_.m1 * kGravity * nom_.l1 * sine(in.m.q);
    const T slow = J_r_ * v + motor_friction(nom_, d.Omega) + (nom_.b1 * r.w + gravity) / (nom_.eta * nom_.N);
    return slow + fast;
  }
  static std::string no_linearisation(const Gains&) { return {}; }

 private:
  P kp_q_, kd_q_, ki_q_, Kf_;
  PlantParams<double> nom_;
  double J_r_;  // Jm N + J1/(eta N): the rigid inertia the motor torque sees for a link acceleration, kg m²
};
using Composite = CompositeT<>;

}  // namespace fjtune
