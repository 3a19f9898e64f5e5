#pragma once
// What every position controller is built from (docs/model.md section 4): the references and
// measurements it sees, the saturation and clamped PI integrator, the descriptor entries and the
// drive's limits. controllers.hpp holds the laws and the registry.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string_view>
#include <type_traits>

#include "fjtune/params.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune {

struct MotorReference {
  double theta = 0.0;   // rad
  double Omega = 0.0;   // rad/s
  double dOmega = 0.0;  // rad/s²
};

// The measurements, over any scalar: double in the loop, an automatic-differentiation scalar in
// the linear analysis (src/analysis/controllers_linear.cpp), which differentiates the laws' own
// sample maps.
template <class T>
struct MeasurementT {
  T q = T(0.0);      // link angle, rad (link encoder q_m; used by the link-side laws)
  T theta = T(0.0);  // motor angle, rad
  T Omega = T(0.0);  // motor speed, rad/s
  T I = T(0.0);      // phase current, A
};
using Measurement = MeasurementT<double>;

// Motor-side references and the torque feedforward from an inverse of the joint (docs/model.md
// 12.3; the arm's in 12.9).
struct FlatReference {
  double theta = 0.0;   // motor angle, rad
  double Omega = 0.0;   // motor speed, rad/s
  double dOmega = 0.0;  // motor acceleration, rad/s²
  double torque = 0.0;  // feedforward motor torque T_ff (or T_d), N·m
};

// Which inverse a link-side law's arm form reads (docs/model.md 12.9), computed by the loop once
// per sample from the nominal arm along every joint's reference (arm_inverse, link_controllers.hpp):
// none (a law without an arm form: one joint only), the flat inverse (sfb), the quasi-static one
// (pdg), or the quasi-static one with the rigid arm's torque at the measured angles (composite: the
// loop also evaluates A(q_m) v + c(q_m, w_m) + G(q_m) from every joint's slow_acceleration()).
enum class ArmReference { None, Flat, QuasiStatic, RigidArm };

// What a position controller sees at a sample. The references are constants of the sample
// (double); what the loop feeds back is T.
template <class T>
struct ControlInputT {
  MotorReference r;
  MeasurementT<T> m;
  // The nominal gravity torque on this joint at the rigid-joint estimate q = theta_m/N, N m
  // (computed by the loop only for controllers with kUsesLoadEstimate).
  T gravity = T(0.0);
  // For the link-side laws (docs/model.md section 12; filled by the loop only for controllers with
  // kUsesLink): the link reference with its derivatives up to the snap, and the link-speed
  // estimate w_m (12.2). The link encoder's q_m is m.q.
  ReferenceSample link;
  T w_m = T(0.0);  // rad/s
  // In an arm (docs/model.md 12.9), this joint's references from the nominal arm's inverse (the law's
  // kArmReference), a constant of the sample; null for one joint, where the law computes its own (12.3).
  const FlatReference* arm = nullptr;
  // With ArmReference::RigidArm: (A(q_m) v + c(q_m, w_m) + G(q_m))_j, the nominal rigid arm's torque on
  // this joint at every joint's measured angles and slow acceleration v, N m (12.9).
  double arm_rigid = 0.0;
};
using ControlInput = ControlInputT<double>;

// What a controller may know of the run beyond its gains: the target of its joint's move, where
// a design is linearised by default (the sfb's controller.sfb.design_q, docs/model.md section 12.5).
// In an arm (docs/model.md 12.9) the sfb's design model of joint j is its single-joint model with
// J1 := A_jj(q0) and the gravity stiffness m1 g l1 cos q0 := dG_j/dq_j(q0), q0 the arm's targets.
struct JointDesignModel {
  double J1 = 0.0;                 // kg m²
  double gravity_stiffness = 0.0;  // N m/rad
};
struct JointTarget {
  double qf = 0.0;  // the final link angle of the trajectory, rad
  std::optional<JointDesignModel> arm;  // set in an arm only (one joint: the joint's own J1 and m1 g l1 cos q0)
};

// Branch-free choices over any scalar: a controller's sample map runs in double (the loop), in an
// automatic-differentiation scalar (the linear analysis) and in SIMD lanes (the batched loop,
// src/core/batch_kernel.cpp, whose lanes type overloads select() for its per-lane masks, found by
// argument-dependent lookup). For double and the AD scalar a comparison is a bool and select the
// ternary: the same comparisons, so the same bits, as the branches they replace.
template <class T>
FJTUNE_ALWAYS_INLINE T select(bool condition, const T& a, const T& b) {
  return condition ? a : b;
}
// Element by element, for a law's integrators.
template <class M, class T, std::size_t N>
FJTUNE_ALWAYS_INLINE std::array<T, N> select_each(const M& condition, const std::array<T, N>& a, const std::array<T, N>& b) {
  std::array<T, N> out;
  for (std::size_t i = 0; i < N; ++i) out[i] = select(condition, a[i], b[i]);
  return out;
}

// x = advanced() where `condition` holds (an integrator under its anti-windup rule): a branch
// for a bool (the double and AD loops, which skip the work), a per-lane choice for a lanes mask.
template <class M, class X, class F>
FJTUNE_ALWAYS_INLINE void advance_where(const M& condition, X& x, F&& advanced) {
  if constexpr (std::is_convertible_v<M, bool>) {
    if (condition) x = advanced();
  } else if constexpr (requires { select(condition, x, x); }) {
    x = select(condition, advanced(), x);
  } else {
    x = select_each(condition, advanced(), x);
  }
}

// a() where `condition` holds, else b(): a branch for a bool (only the chosen side is computed),
// a per-lane choice for a lanes mask (both are, and select() picks per lane).
template <class M, class A, class B>
FJTUNE_ALWAYS_INLINE auto choose(const M& condition, A&& a, B&& b) {
  if constexpr (std::is_convertible_v<M, bool>) {
    return condition ? a() : b();
  } else {
    return select(condition, a(), b());
  }
}

inline double saturate(double u, double limit) { return std::clamp(u, -limit, limit); }
// The same over any scalar (std::clamp's comparisons, so the double overload's bits).
template <class T>
FJTUNE_ALWAYS_INLINE T saturate(const T& u, double limit) {
  return select(u < -limit, T(-limit), select(limit < u, T(limit), u));
}

// The clamping anti-windup rule of section 4: an integrator fed by the error e advances only if
// the output u is not saturated (u == sat(u)) or e drives u back from the limit (e u < 0).
inline bool integrates(double u, double saturated, double e) { return u == saturated || e * u < 0.0; }
template <class T>
FJTUNE_ALWAYS_INLINE auto integrates(const T& u, const T& saturated, const T& e) {
  return (u == saturated) | (e * u < 0.0);
}

// What every law's double form is, given its one sample map over any scalar,
//   T step(const ControlInputT<T>& in, States<T>& x, Channels<T>& channels) const
// (T* = sat(u), the integrators x advanced under the law's anti-windup rule, the sample's log
// channels): the integrators and the last sample's channels, kept for the scalar loop. The batched
// loop runs the same step() in SIMD lanes, the linear analysis differentiates its output() and
// advance(): the law is written once.
template <class Law, std::size_t NStates, std::size_t NChannels>
class SampledLaw {
 public:
  static constexpr std::size_t kStates = NStates;
  template <class T>
  using States = std::array<T, NStates>;
  template <class T>
  using Channels = std::array<T, NChannels>;

  double torque(const ControlInput& in) { return static_cast<const Law&>(*this).step(in, x_, channels_); }
  void reset() { x_ = {}, channels_ = {}; }
  void channels(double* out) const {
    for (std::size_t i = 0; i < NChannels; ++i) out[i] = channels_[i];
  }
  const States<double>& states() const { return x_; }
  void set_states(const States<double>& x) { x_ = x; }

 private:
  States<double> x_{};
  Channels<double> channels_{};
};

// Motor-side references from the link reference (q, w, a); `deflection_comp` adds the nominal
// static spring deflection and its first two time derivatives (single joint).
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

// Descriptor entries.
template <class G>
struct GainField {
  std::string_view name;
  std::string_view unit;
  std::string_view meaning;
  double G::*member;
  double lo, hi;  // the default search box (tuning.bounds.*): two decades either side of the default
};
template <class G>
struct FlagField {
  std::string_view name;
  std::string_view meaning;
  bool G::*member;
};
struct ChannelSpec {
  std::string_view name;
  std::string_view unit;
  std::string_view meaning;
};

struct CurrentLoopGains {
  double bandwidth_hz = 500.0;  // current-loop bandwidth fc, Hz
  bool operator==(const CurrentLoopGains&) const = default;
};

struct DriveLimits {
  double Vdc = 24.0;  // voltage limit, V
  double Imax = 8.0;  // current (torque) limit, A
  bool operator==(const DriveLimits&) const = default;
};

}  // namespace fjtune
