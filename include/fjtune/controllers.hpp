#pragma once
// Controllers of docs/model.md sections 4 and 9 (the link-side laws of section 12 are in
// link_controllers.hpp), all running on the *nominal* parameters, and the registry
// that makes the set open: one class per controller carrying its own descriptor.
//
// Motor-side references: theta_ref = N q_ref, Omega_ref = N w_ref, dOmega_ref = N a_ref,
// optionally plus the nominal static spring deflection N m1 g l1 sin(q_ref)/K and its derivatives
// (deflection compensation, default off), so the link rather than the motor reaches qf.
//
// Cascade PI:  Omega* = Omega_ref + kp_theta (theta_ref - theta_m),  e = Omega* - Omega_m,
//              u = kp_omega e + xi,  T* = sat(u, Kt_nom Imax),  xi += ki_omega e Ts (clamped)
// SMC:         S = K1 e_th + e_Om,
//              u_eq = Jm_nom (dOmega_ref + K1 e_Om) + f_nom Omega_m + tauL,
//                     (f_nom Omega_ref instead with friction_at_reference: no feedback of the
//                     measured speed through the friction estimate, default off),
//              tauL = G_nom(theta_m/N) / (eta_nom N)   (0 when switched off; for one joint
//                     m1 g l1 sin(theta_m/N)/(eta N), for an arm the nominal gravity of the chain),
//              u_s = Ks sign(S) (phi = 0) or Ks sat(S/phi, 1) (phi > 0),  T* = sat(u_eq + u_s, .)
// ISMC:        S = K1 e_th + e_Om + K0 z,  z += e_th Ts after the output,
//              u_eq = the SMC's + Jm_nom K0 e_th,  u_s and T* as the SMC's       (docs/model.md section 9)
// STA:         on the SMC's S, T* = sat(u_eq + alpha sqrt(|S|) sign(S) + v, .),
//              then v = sat(v + beta sign(S) Ts, .)                               (docs/model.md section 9)
// Current loop: e = I* - I_m,  u = L_nom wc e + xi + KE_nom Omega_m,  V = sat(u, Vdc),
//              xi += R_nom wc e Ts (clamped)
// Clamping anti-windup: the integral is updated only if u == sat(u) or e·u < 0.
//
// A controller is one class template over its parameters' scalar P (CascadePiT<P>; the registry
// names CascadePi = CascadePiT<double>), deriving from SampledLaw<Law, kStates, channel count>
// (control_basics.hpp: its double form for the scalar loop), with:
//   struct Gains { double ...; bool deflection_comp; bool operator==(const Gains&) const = default; }
//                                                         its settings, docs/model.md's defaults in-class
//   kName, kDisplayName, kDescription                     "pi", "PI", one line
//   kGains  (GainField<Gains>: name, unit, meaning, member, search box)   the tunable gains
//   kFlags  (FlagField<Gains>: name, meaning, member)         the boolean options
//   kChannels (ChannelSpec)                               extra log channels, e.g. the surface S
//   kUsesLoadEstimate                                     needs the nominal gravity estimate
//   Controller(const Gains&, const PlantParams<double>& nominal, const DriveLimits&, double Ts)
//     (or with a fifth argument, the joint's JointTarget, for a design that needs the target)
//   kUsesLink (optional, default false)                   a link-side law: reads ControlInput's
//                                                         link reference, q_m and w_m
//   kArmReference (optional, link-side laws)              the nominal arm's inverse its arm form
//                                                         reads from ControlInput::arm (12.9);
//                                                         without it the law is for one joint
//   T output(const ControlInputT<T>&, const States<T>&)   u before the saturation, any scalar T
//   States<T> advance(const ControlInputT<T>&, const States<T>&)   the integrators after the
//                                                         sample, unclamped, any scalar T
//   T step(const ControlInputT<T>&, States<T>&, Channels<T>&)   one sample: T* = sat(u), the
//                                                         integrators advanced under the law's
//                                                         anti-windup rule, the log channels
//   static std::string no_linearisation(const Gains&)     why the law has no linear model ("" if
//                                                         it has one: output/advance are smooth)
//   per_lane(self), shared(self)                          std::tie of its members of type P (the
//                                                         gains, what derives from them), which
//                                                         the lanes of a batch each have, and of
//                                                         the others (flags, nominal model,
//                                                         limits), which they share
// The law is written once, over the scalar T, with select() where the double code would branch
// on a signal (saturate, integrates and SlidingTerms::sign already do): the scalar loop runs step()
// in double (SampledLaw::torque), the batched loop in SIMD lanes (src/core/lanes-inl.h: the law
// over P = the lanes scalar, each lane with its own gains), and the linear analysis differentiates output() and
// advance() (src/analysis/controllers_linear.cpp). Add the class and one entry in ControllerTypes
// below. Everything else (config keys, gains.json, CLI choices, display names, tuning,
// robustness, the simulator, the batches, the analysis) reads the registry; a missing member is
// a compile error (PositionControllerType in loop.hpp), not a silent fallback.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

#include "fjtune/control_basics.hpp"
#include "fjtune/link_controllers.hpp"
#include "fjtune/params.hpp"

namespace fjtune {

template <class P = double>
class CascadePiT : public SampledLaw<CascadePiT<P>, 1, 0> {  // one state: the speed integral xi, N m
 public:
  template <class T>
  using States = std::array<T, 1>;
  template <class T>
  using Channels = std::array<T, 0>;
  struct Gains {
    double kp_theta = 78.5;     // position gain, 1/s
    double kp_omega = 3.66e-3;  // speed proportional gain, N·m·s/rad
    double ki_omega = 0.287;    // speed integral gain, N·m/rad
    bool deflection_comp = false;
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "pi";
  static constexpr std::string_view kDisplayName = "PI";
  static constexpr std::string_view kDescription = "cascade: position P, speed PI (docs/model.md section 4)";
  static constexpr std::array<GainField<Gains>, 3> kGains{{
      {"kp_theta", "1/s", "position gain", &Gains::kp_theta, 0.785, 7850.0},
      {"kp_omega", "N m s/rad", "speed proportional gain", &Gains::kp_omega, 3.66e-5, 0.366},
      {"ki_omega", "N m/rad", "speed integral gain", &Gains::ki_omega, 2.87e-3, 28.7},
  }};
  static constexpr std::array<FlagField<Gains>, 1> kFlags{{
      {"deflection_comp", "add the nominal static spring deflection to theta_ref", &Gains::deflection_comp},
  }};
  static constexpr std::array<ChannelSpec, 0> kChannels{};
  static constexpr bool kUsesLoadEstimate = false;

  CascadePiT() = default;
  CascadePiT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts)
      : kp_theta_(g.kp_theta), kp_omega_(g.kp_omega), ki_Ts_(g.ki_omega * Ts), torque_limit_(nom.Kt * d.Imax) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.kp_theta_, s.kp_omega_, s.ki_Ts_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.torque_limit_); }

  // The speed error e = Omega* - Omega_m, Omega* = Omega_ref + kp_theta (theta_ref - theta_m).
  template <class T>
  FJTUNE_ALWAYS_INLINE T speed_error(const ControlInputT<T>& in) const {
    const T Omega_star = in.r.Omega + kp_theta_ * (in.r.theta - in.m.theta);
    return Omega_star - in.m.Omega;
  }
  // u = kp_omega e + xi before the saturation, and xi after the sample unclamped.
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    return kp_omega_ * speed_error(in) + x[0];
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE States<T> advance(const ControlInputT<T>& in, const States<T>& x) const {
    return {x[0] + ki_Ts_ * speed_error(in)};
  }
  // T* = sat(u); xi advances under the clamping rule.
  template <class T>
  FJTUNE_ALWAYS_INLINE T step(const ControlInputT<T>& in, States<T>& x, Channels<T>&) const {
    const T u = output(in, x);
    const T y = saturate(u, torque_limit_);
    advance_where(integrates(u, y, speed_error(in)), x, [&] { return advance(in, x); });
    return y;
  }
  static std::string no_linearisation(const Gains&) { return {}; }

 private:
  P kp_theta_, kp_omega_, ki_Ts_;
  double torque_limit_;
};
using CascadePi = CascadePiT<>;

// The SMC family's equivalent control and switching term (docs/model.md sections 4 and 9), over
// any scalar. The friction feedforward is the nominal friction law at Omega_m (docs/model.md;
// f_nom Omega_m without Coulomb and Stribeck terms) or, with `friction_at_reference`, at Omega_ref:
// the measured-speed form is a positive speed feedback of gain f_nom, which a true friction below
// f_nom cannot absorb (the motor runs away); the reference form is open loop.
struct SlidingTerms {
  template <class T, class P>
  static FJTUNE_ALWAYS_INLINE T equivalent(const ControlInputT<T>& in, const PlantParams<double>& nom, const P& K1, const T& e_Om,
                                           bool load_comp, bool friction_at_reference = false) {
    const T tauL = load_comp ? T(in.gravity / (nom.eta * nom.N)) : T(0.0);
    const T friction = friction_at_reference ? T(motor_friction(nom, in.r.Omega)) : motor_friction(nom, in.m.Omega);
    return nom.Jm * (in.r.dOmega + K1 * e_Om) + friction + tauL;
  }
  // The surface S = K1 e_th + e_Om of the SMC and the STA (the ISMC adds K0 z).
  template <class T, class P>
  static FJTUNE_ALWAYS_INLINE T surface(const ControlInputT<T>& in, const P& K1) {
    return K1 * (in.r.theta - in.m.theta) + (in.r.Omega - in.m.Omega);
  }
  // (S > 0) - (S < 0).
  template <class T>
  static FJTUNE_ALWAYS_INLINE T sign(const T& S) {
    return select(S > 0.0, T(1.0), T(0.0)) - select(S < 0.0, T(1.0), T(0.0));
  }
  // phi > 0: Ks sat(S/phi, 1), else Ks sign(S) (per lane in a batch whose lanes differ in phi).
  template <class T, class P>
  static FJTUNE_ALWAYS_INLINE T switching(const T& S, const P& Ks, const P& phi) {
    return choose(phi > 0.0, [&] { return T(Ks * saturate(T(S / phi), 1.0)); }, [&] { return T(Ks * sign(S)); });
  }
  // One sample of a law with one state advanced after its output, unclamped by the output (the
  // ISMC's z, the STA's v): S as channel 0, T* = sat(u), the state advanced, as channel 1.
  template <class Law, class T, class X, class Ch>
  static FJTUNE_ALWAYS_INLINE T step_then_advance(const Law& law, const ControlInputT<T>& in, X& x, Ch& channels,
                                                  double torque_limit) {
    channels[0] = law.surface(in, x);
    const T y = saturate(law.output(in, x), torque_limit);
    x = law.advance(in, x);
    channels[1] = x[0];
    return y;
  }
  // Why a law that switches on sign(S) (phi = 0) has no linearisation; key names its phi.
  static std::string no_boundary_layer(std::string_view law, std::string_view key) {
    return std::string("the ") + std::string(law) +
           " with phi = 0 switches on sign(S), which has no derivative at S = 0: no linearisation (set phi > 0 "
           "for a boundary layer) (" + std::string(key) + ")";
  }
};

template <class P = double>
class SlidingModeT : public SampledLaw<SlidingModeT<P>, 0, 1> {  // no state; the surface S as a channel
 public:
  template <class T>
  using States = std::array<T, 0>;
  template <class T>
  using Channels = std::array<T, 1>;
  struct Gains {
    double K1 = 50.0;    // surface slope, 1/s
    double Ks = 0.02;    // switching gain, N·m
    double phi = 2.0;    // boundary layer width, rad/s (0: pure sign)
    bool load_comp = true;        // rigid-joint load estimate in u_eq
    bool deflection_comp = false;
    bool friction_at_reference = false;  // friction feedforward at Omega_ref, not Omega_m
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "smc";
  static constexpr std::string_view kDisplayName = "SMC";
  static constexpr std::string_view kDescription = "sliding mode on the motor-side errors (docs/model.md section 4)";
  static constexpr std::array<GainField<Gains>, 3> kGains{{
      {"K1", "1/s", "sliding-surface slope, S = K1 e_theta + e_Omega", &Gains::K1, 0.5, 5000.0},
      {"Ks", "N m", "switching gain", &Gains::Ks, 2e-4, 2.0},
      {"phi", "rad/s", "boundary-layer width (0: pure sign)", &Gains::phi, 0.02, 200.0},
  }};
  static constexpr std::array<FlagField<Gains>, 3> kFlags{{
      {"load_comp", "rigid-joint gravity load estimate in u_eq", &Gains::load_comp},
      {"deflection_comp", "add the nominal static spring deflection to theta_ref", &Gains::deflection_comp},
      {"friction_at_reference", "friction feedforward f_nom Omega_ref instead of f_nom Omega_m", &Gains::friction_at_reference},
  }};
  static constexpr std::array<ChannelSpec, 1> kChannels{{{"S", "rad/s", "sliding surface"}}};
  static constexpr bool kUsesLoadEstimate = true;

  SlidingModeT() = default;
  SlidingModeT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double = 0.0)
      : K1_(g.K1), Ks_(g.Ks), phi_(g.phi), load_comp_(g.load_comp), friction_at_reference_(g.friction_at_reference),
        nom_(nom), torque_limit_(nom.Kt * d.Imax) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.K1_, s.Ks_, s.phi_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.load_comp_, s.friction_at_reference_, s.nom_, s.torque_limit_); }

  template <class T>
  FJTUNE_ALWAYS_INLINE T surface(const ControlInputT<T>& in, const States<T>&) const {
    return SlidingTerms::surface(in, K1_);
  }
  // u = u_eq + u_s before the saturation.
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    const T e_Om = in.r.Omega - in.m.Omega;
    const T u_eq = SlidingTerms::equivalent(in, nom_, K1_, e_Om, load_comp_, friction_at_reference_);
    return u_eq + SlidingTerms::switching(surface(in, x), Ks_, phi_);
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE States<T> advance(const ControlInputT<T>&, const States<T>&) const {
    return {};
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE T step(const ControlInputT<T>& in, States<T>& x, Channels<T>& channels) const {
    channels[0] = surface(in, x);
    return saturate(output(in, x), torque_limit_);
  }
  static std::string no_linearisation(const Gains& g) {
    return g.phi > 0.0 ? std::string() : SlidingTerms::no_boundary_layer("SMC", "controller.smc.phi");
  }
  double surface() const {  // S of the last sample, rad/s
    double S;
    this->channels(&S);
    return S;
  }

 private:
  P K1_, Ks_, phi_;
  bool load_comp_, friction_at_reference_;
  PlantParams<double> nom_;
  double torque_limit_;
};
using SlidingMode = SlidingModeT<>;

// Integral sliding mode (docs/model.md section 9): the SMC's surface plus K0 times the integral z of
// the position error, so that a constant load leaves no static motor error.
template <class P = double>
class IntegralSlidingModeT : public SampledLaw<IntegralSlidingModeT<P>, 1, 2> {  // z, the integral of e_theta, rad s
 public:
  template <class T>
  using States = std::array<T, 1>;
  template <class T>
  using Channels = std::array<T, 2>;
  struct Gains {
    double K1 = 50.0;   // surface slope, 1/s
    double K0 = 500.0;  // integral weight, 1/s²
    double Ks = 0.02;   // switching gain, N·m
    double phi = 2.0;   // boundary layer width, rad/s (0: pure sign)
    bool load_comp = true;
    bool deflection_comp = false;
    bool friction_at_reference = false;  // friction feedforward at Omega_ref, not Omega_m
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "ismc";
  static constexpr std::string_view kDisplayName = "ISMC";
  static constexpr std::string_view kDescription = "integral sliding mode, S = K1 e_theta + e_Omega + K0 z (docs/model.md section 9)";
  static constexpr std::array<GainField<Gains>, 4> kGains{{
      {"K1", "1/s", "sliding-surface slope", &Gains::K1, 0.5, 5000.0},
      {"K0", "1/s^2", "weight of the integral of e_theta in S", &Gains::K0, 5.0, 50000.0},
      {"Ks", "N m", "switching gain", &Gains::Ks, 2e-4, 2.0},
      {"phi", "rad/s", "boundary-layer width (0: pure sign)", &Gains::phi, 0.02, 200.0},
  }};
  static constexpr std::array<FlagField<Gains>, 3> kFlags{{
      {"load_comp", "rigid-joint gravity load estimate in u_eq", &Gains::load_comp},
      {"deflection_comp", "add the nominal static spring deflection to theta_ref", &Gains::deflection_comp},
      {"friction_at_reference", "friction feedforward f_nom Omega_ref instead of f_nom Omega_m", &Gains::friction_at_reference},
  }};
  static constexpr std::array<ChannelSpec, 2> kChannels{{{"S", "rad/s", "sliding surface"},
                                                         {"z", "rad s", "integral of the motor position error"}}};
  static constexpr bool kUsesLoadEstimate = true;

  IntegralSlidingModeT() = default;
  IntegralSlidingModeT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts)
      : K1_(g.K1), K0_(g.K0), Ks_(g.Ks), phi_(g.phi), load_comp_(g.load_comp),
        friction_at_reference_(g.friction_at_reference), nom_(nom), torque_limit_(nom.Kt * d.Imax), Ts_(Ts) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.K1_, s.K0_, s.Ks_, s.phi_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.load_comp_, s.friction_at_reference_, s.nom_, s.torque_limit_, s.Ts_); }

  // S = K1 e_th + e_Om + K0 z.
  template <class T>
  FJTUNE_ALWAYS_INLINE T surface(const ControlInputT<T>& in, const States<T>& x) const {
    return SlidingTerms::surface(in, K1_) + K0_ * x[0];
  }
  // u = the SMC's u_eq + Jm_nom K0 e_th + u_s before the saturation.
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    const T e_th = in.r.theta - in.m.theta;
    const T e_Om = in.r.Omega - in.m.Omega;
    const T u_eq = SlidingTerms::equivalent(in, nom_, K1_, e_Om, load_comp_, friction_at_reference_) + nom_.Jm * K0_ * e_th;
    return u_eq + SlidingTerms::switching(surface(in, x), Ks_, phi_);
  }
  // z += e_th Ts after the sample's output (no clamping).
  template <class T>
  FJTUNE_ALWAYS_INLINE States<T> advance(const ControlInputT<T>& in, const States<T>& x) const {
    return {x[0] + (in.r.theta - in.m.theta) * Ts_};
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE T step(const ControlInputT<T>& in, States<T>& x, Channels<T>& channels) const {
    return SlidingTerms::step_then_advance(*this, in, x, channels, torque_limit_);
  }
  static std::string no_linearisation(const Gains& g) {
    return g.phi > 0.0 ? std::string() : SlidingTerms::no_boundary_layer("ISMC", "controller.ismc.phi");
  }

 private:
  P K1_, K0_, Ks_, phi_;
  bool load_comp_, friction_at_reference_;
  PlantParams<double> nom_;
  double torque_limit_, Ts_;
};
using IntegralSlidingMode = IntegralSlidingModeT<>;

// Why the super-twisting law (docs/model.md section 9) has no linearisation.
inline constexpr std::string_view kSuperTwistingNoLinearisation =
    "the super-twisting law has no linearisation: its term alpha sqrt(|S|) sign(S) has an infinite "
    "slope at S = 0 and its integral term integrates sign(S), a discontinuity, so near the hold it "
    "is not a linear loop and has no margins (docs/model.md section 10); judge it by simulation "
    "(fjtune simulate, fjtune robustness)";

// Super-twisting sliding mode (docs/model.md section 9): a continuous second-order sliding mode on
// the SMC's surface, T* = u_eq + alpha sqrt(|S|) sign(S) + v, v' = beta sign(S).
template <class P = double>
class SuperTwistingT : public SampledLaw<SuperTwistingT<P>, 1, 2> {  // v, the integral term, N m
 public:
  template <class T>
  using States = std::array<T, 1>;
  template <class T>
  using Channels = std::array<T, 2>;
  struct Gains {
    double K1 = 50.0;      // surface slope, 1/s
    double alpha = 0.002;  // proportional twisting gain, N·m/(rad/s)^½
    double beta = 0.1;     // integral twisting gain, N·m/s
    bool load_comp = true;
    bool deflection_comp = false;
    bool friction_at_reference = false;  // friction feedforward at Omega_ref, not Omega_m
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "sta";
  static constexpr std::string_view kDisplayName = "STA";
  static constexpr std::string_view kDescription = "super-twisting sliding mode on the SMC's surface (docs/model.md section 9)";
  static constexpr std::array<GainField<Gains>, 3> kGains{{
      {"K1", "1/s", "sliding-surface slope", &Gains::K1, 0.5, 5000.0},
      {"alpha", "N m/(rad/s)^0.5", "gain of sqrt(|S|) sign(S)", &Gains::alpha, 2e-5, 0.2},
      {"beta", "N m/s", "rate of the integral term v", &Gains::beta, 1e-3, 10.0},
  }};
  static constexpr std::array<FlagField<Gains>, 3> kFlags{{
      {"load_comp", "rigid-joint gravity load estimate in u_eq", &Gains::load_comp},
      {"deflection_comp", "add the nominal static spring deflection to theta_ref", &Gains::deflection_comp},
      {"friction_at_reference", "friction feedforward f_nom Omega_ref instead of f_nom Omega_m", &Gains::friction_at_reference},
  }};
  static constexpr std::array<ChannelSpec, 2> kChannels{{{"S", "rad/s", "sliding surface"},
                                                         {"v", "N m", "integral term of the super-twisting law"}}};
  static constexpr bool kUsesLoadEstimate = true;

  SuperTwistingT() = default;
  SuperTwistingT(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts)
      : K1_(g.K1), alpha_(g.alpha), beta_Ts_(g.beta * Ts), load_comp_(g.load_comp),
        friction_at_reference_(g.friction_at_reference), nom_(nom), torque_limit_(nom.Kt * d.Imax) {}
  // The members that may differ between the lanes of a batch, and those its lanes share.
  template <class Self>
  static auto per_lane(Self& s) { return std::tie(s.K1_, s.alpha_, s.beta_Ts_); }
  template <class Self>
  static auto shared(Self& s) { return std::tie(s.load_comp_, s.friction_at_reference_, s.nom_, s.torque_limit_); }

  template <class T>
  FJTUNE_ALWAYS_INLINE T surface(const ControlInputT<T>& in, const States<T>&) const {
    return SlidingTerms::surface(in, K1_);
  }
  // u = u_eq + alpha sqrt(|S|) sign(S) + v before the saturation.
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const ControlInputT<T>& in, const States<T>& x) const {
    using std::abs;
    using std::sqrt;
    const T S = surface(in, x);
    const T e_Om = in.r.Omega - in.m.Omega;
    const T u_eq = SlidingTerms::equivalent(in, nom_, K1_, e_Om, load_comp_, friction_at_reference_);
    return u_eq + alpha_ * sqrt(abs(S)) * SlidingTerms::sign(S) + x[0];
  }
  // v = sat(v + beta sign(S) Ts, Kt_nom Imax).
  template <class T>
  FJTUNE_ALWAYS_INLINE States<T> advance(const ControlInputT<T>& in, const States<T>& x) const {
    return {saturate(T(x[0] + beta_Ts_ * SlidingTerms::sign(surface(in, x))), torque_limit_)};
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE T step(const ControlInputT<T>& in, States<T>& x, Channels<T>& channels) const {
    return SlidingTerms::step_then_advance(*this, in, x, channels, torque_limit_);
  }
  static std::string no_linearisation(const Gains&) { return std::string(kSuperTwistingNoLinearisation); }

 private:
  P K1_, alpha_, beta_Ts_;
  bool load_comp_, friction_at_reference_;
  PlantParams<double> nom_;
  double torque_limit_;
};
using SuperTwisting = SuperTwistingT<>;

class CurrentLoop {
 public:
  CurrentLoop(const CurrentLoopGains& g, const PlantParams<double>& nom, const DriveLimits& d,
              double Ts)
      : kp_(nom.L * 2.0 * M_PI * g.bandwidth_hz), ki_Ts_(nom.R * 2.0 * M_PI * g.bandwidth_hz * Ts),
        nom_KE_(nom.KE), Vdc_(d.Vdc) {}
  // u = L_nom wc e + KE_nom Omega_m + xi before the saturation, e = I* - I_m, over any scalar (the
  // linear analysis differentiates it: src/analysis/linearise.cpp), and xi after the sample.
  template <class T>
  FJTUNE_ALWAYS_INLINE T output(const T& I_ref, const MeasurementT<T>& m, const T& xi) const {
    return kp_ * (I_ref - m.I) + nom_KE_ * m.Omega + xi;
  }
  template <class T>
  FJTUNE_ALWAYS_INLINE T advance(const T& I_ref, const MeasurementT<T>& m, const T& xi) const {
    return xi + ki_Ts_ * (I_ref - m.I);
  }
  // V = sat(u, Vdc); xi advances under the clamping rule.
  template <class T>
  FJTUNE_ALWAYS_INLINE T step(const T& I_ref, const MeasurementT<T>& m, T& xi) const {
    const T u = output(I_ref, m, xi);
    const T V = saturate(u, Vdc_);
    advance_where(integrates(u, V, T(I_ref - m.I)), xi, [&] { return advance(I_ref, m, xi); });
    return V;
  }
  double voltage(double I_ref, const Measurement& m) { return step(I_ref, m, xi_); }
  void reset() { xi_ = 0.0; }

 private:
  double kp_;     // L_nom wc, V/A
  double ki_Ts_;  // R_nom wc Ts, V/A
  double nom_KE_, Vdc_;
  double xi_ = 0.0;  // the integral, V
};

// ---- The registry ------------------------------------------------------------------------
// Every position controller, in the order of the CLI's choices. Adding one here (and its class)
// is the whole change: the compiler names whatever the class still lacks.
using ControllerTypes =
    std::tuple<CascadePi, SlidingMode, IntegralSlidingMode, SuperTwisting, PdGravity, StateFeedback, Composite>;
inline constexpr std::size_t kControllerCount = std::tuple_size_v<ControllerTypes>;

// A link-side law (docs/model.md section 12): the loop fills ControlInput::link and ::w_m for it.
template <class C>
inline constexpr bool kUsesLink = requires { requires C::kUsesLink; };
// The inverse a link-side law's arm form reads (control_basics.hpp's ArmReference; None: the law
// has no arm form and runs on one joint only, as do the motor-side laws' none: they need none).
template <class C>
inline constexpr ArmReference kArmReferenceOf = [] {
  if constexpr (requires { C::kArmReference; }) return C::kArmReference;
  else return ArmReference::None;
}();
// Whether the law runs on an arm (docs/model.md 8 and 12.9): every motor-side law, and the
// link-side laws with an arm form.
template <class C>
inline constexpr bool kRunsOnArm = !kUsesLink<C> || kArmReferenceOf<C> != ArmReference::None;

// Builds controller C of one joint; a law whose design needs the joint's target (the sfb's
// design_q defaults to qf) takes it as a fifth argument.
template <class C>
C make_controller(const typename C::Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double Ts,
                  const JointTarget& target) {
  if constexpr (std::is_constructible_v<C, const typename C::Gains&, const PlantParams<double>&, const DriveLimits&, double,
                                        const JointTarget&>)
    return C(g, nom, d, Ts, target);
  else
    return C(g, nom, d, Ts);
}

// Which controller: an index into ControllerTypes.
struct ControllerKind {
  std::size_t index = 0;
  friend constexpr bool operator==(ControllerKind, ControllerKind) = default;
};

template <class C, std::size_t I = 0>
constexpr ControllerKind kind_of() {
  static_assert(I < kControllerCount, "not a registered controller");
  if constexpr (std::is_same_v<C, std::tuple_element_t<I, ControllerTypes>>) return {I};
  else return kind_of<C, I + 1>();
}

// Calls f(std::type_identity<C>{}) with C the controller of `kind`; all branches must compile.
template <class F, std::size_t I = 0>
decltype(auto) visit_controller(ControllerKind kind, F&& f) {
  if constexpr (I + 1 < kControllerCount) {
    if (kind.index != I) return visit_controller<F, I + 1>(kind, std::forward<F>(f));
  }
  return f(std::type_identity<std::tuple_element_t<I, ControllerTypes>>{});
}

// Calls f(std::type_identity<C>{}) for every controller, in registry order.
template <class F>
void for_each_controller(F&& f) {
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (f(std::type_identity<std::tuple_element_t<I, ControllerTypes>>{}), ...);
  }(std::make_index_sequence<kControllerCount>{});
}

}  // namespace fjtune
