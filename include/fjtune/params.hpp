#pragma once
// Physical parameters of one flexible joint and its BLDC drive (docs/model.md section 1, Table I; the
// link length `a` of section 8). One struct, templated on the scalar so the same set runs in
// double (simulation) and in ceres::Jet (identification). The true plant and the controllers'
// nominal model are two instances of it (docs/model.md section 3); an arm has one per joint.
//
// The parameters are listed once, in FJTUNE_JOINT_PARAMETERS: that one list makes the struct's
// members, their defaults, the table kParamInfo (name, unit, meaning, rule, relations) and the
// member pointers for any scalar type. Validation, casting, perturbation, config keys and
// identification all loop over the table; nothing else names a parameter.
#include <array>
#include <cmath>
#include <cstddef>
#include <string_view>
#include <type_traits>

#include "fjtune/sine.hpp"

// The sample maps of the laws and the functions they call, always inlined: the batched loop runs
// them on its per-target lanes scalar, which only the kernel's per-target code may call
// (src/core/lanes-inl.h); and the scalar loop's innermost calls.
#ifndef FJTUNE_ALWAYS_INLINE
#if defined(__GNUC__)
#define FJTUNE_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define FJTUNE_ALWAYS_INLINE inline
#endif
#endif

namespace fjtune {

inline constexpr double kGravity = 9.81;  // m/s², docs/model.md section 1

// What a parameter's value must satisfy.
enum class ParamRule {
  Positive,     // > 0
  NonNegative,  // >= 0
  Efficiency,   // in (0, 1]
};

// Relations of a parameter to the others (bit flags).
enum ParamFlag : unsigned {
  kNoFlag = 0,
  kShared = 1u << 0,    // one value for the plant and the nominal model (known exactly): N
  kTiedToKE = 1u << 1,  // follows KE's relative error when the uncertainty ties them: Kt
  kArmOnly = 1u << 2,   // geometry of a chain: has no effect on one joint (not shown, not varied)
};

// X(name, default, unit, meaning, rule, flags)
#define FJTUNE_JOINT_PARAMETERS(X)                                                                   \
  X(R, 0.625, "ohm", "winding resistance", Positive, kNoFlag)                                        \
  X(L, 1.595e-3, "H", "winding inductance", Positive, kNoFlag)                                       \
  X(Jm, 1e-5, "kg m^2", "motor inertia", Positive, kNoFlag)                                          \
  X(m1, 0.8619, "kg", "link mass", NonNegative, kNoFlag)                                             \
  X(l1, 0.3, "m", "link centre-of-mass distance", NonNegative, kNoFlag)                              \
  X(J1, 0.0065, "kg m^2", "link inertia about the joint", Positive, kNoFlag)                         \
  X(N, 74.0, "1", "gear ratio, known exactly (shared by plant and nominal)", Positive, kShared)      \
  X(eta, 0.72, "1", "gearbox efficiency, in (0, 1]", Efficiency, kNoFlag)                            \
  X(f, 1.164e-3, "N m s/rad", "motor viscous friction", NonNegative, kNoFlag)                        \
  X(Kt, 0.0382, "N m/A", "torque constant", Positive, kTiedToKE)                                     \
  X(KE, 0.0382, "V s/rad", "back-EMF constant", NonNegative, kNoFlag)                                \
  X(K, 50.0, "N m/rad", "joint stiffness", Positive, kNoFlag)                                        \
  X(Ds, 0.0, "N m s/rad", "joint damping", NonNegative, kNoFlag)                                     \
  X(b1, 0.0, "N m s/rad", "link viscous friction", NonNegative, kNoFlag)                             \
  X(a, 0.0, "m", "link length to the next joint (arms)", NonNegative, kArmOnly)                      \
  X(Tc, 0.0, "N m", "motor Coulomb friction", NonNegative, kNoFlag)                                  \
  X(Tst, 0.0, "N m", "motor Stribeck breakaway excess over Coulomb", NonNegative, kNoFlag)           \
  X(omega_s, 10.0, "rad/s", "Stribeck speed", Positive, kNoFlag)                                     \
  X(omega_c, 0.05, "rad/s", "friction smoothing speed (tanh)", Positive, kNoFlag)

template <typename T>
struct PlantParams {
#define FJTUNE_PARAM_MEMBER(name, value, unit, meaning, rule, flags) T name{value};
  FJTUNE_JOINT_PARAMETERS(FJTUNE_PARAM_MEMBER)
#undef FJTUNE_PARAM_MEMBER

  template <typename U>
  PlantParams<U> cast() const;
  bool operator==(const PlantParams&) const = default;
};

// The members of PlantParams<T> in the table's order, for any scalar type.
template <typename T>
inline constexpr std::array kParamMembers = {
#define FJTUNE_PARAM_POINTER(name, value, unit, meaning, rule, flags) &PlantParams<T>::name,
    FJTUNE_JOINT_PARAMETERS(FJTUNE_PARAM_POINTER)
#undef FJTUNE_PARAM_POINTER
};

inline constexpr std::size_t kParamCount = kParamMembers<double>.size();

struct ParamInfo {
  std::string_view name;
  std::string_view unit;
  std::string_view meaning;
  double PlantParams<double>::*member;
  double default_value;
  ParamRule rule;
  unsigned flags;

  bool has(ParamFlag f) const { return (flags & f) != 0; }
};

inline constexpr std::array<ParamInfo, kParamCount> kParamInfo{{
#define FJTUNE_PARAM_INFO(name, value, unit, meaning, rule, flags) \
  {#name, unit, meaning, &PlantParams<double>::name, value, ParamRule::rule, flags},
    FJTUNE_JOINT_PARAMETERS(FJTUNE_PARAM_INFO)
#undef FJTUNE_PARAM_INFO
}};

// Parameter i of p, for any scalar type.
template <typename T>
T& param(PlantParams<T>& p, std::size_t i) {
  return p.*kParamMembers<T>[i];
}
template <typename T>
const T& param(const PlantParams<T>& p, std::size_t i) {
  return p.*kParamMembers<T>[i];
}

template <typename T>
template <typename U>
PlantParams<U> PlantParams<T>::cast() const {
  PlantParams<U> p;
  for (std::size_t i = 0; i < kParamCount; ++i) param(p, i) = U(param(*this, i));
  return p;
}

// Index of a parameter in kParamInfo by name; kParamInfo.size() when there is none.
constexpr std::size_t param_index(std::string_view name) {
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    if (kParamInfo[i].name == name) return i;
  return kParamInfo.size();
}

// The parameter whose flag `f` is set (e.g. the shared gear ratio); kParamCount if none.
constexpr std::size_t param_with(ParamFlag f) {
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    if (kParamInfo[i].flags & f) return i;
  return kParamInfo.size();
}

// The rule as words ("> 0", ...), and whether v satisfies it.
constexpr std::string_view rule_text(ParamRule r) {
  switch (r) {
    case ParamRule::Positive: return "> 0";
    case ParamRule::NonNegative: return ">= 0";
    case ParamRule::Efficiency: return "in (0, 1] (an efficiency)";
  }
  return "";
}
// The part of the rule that v breaks, as "must be …" would say it.
inline std::string_view broken_rule(ParamRule r, double v) {
  if (r == ParamRule::Efficiency && v > 1) return "<= 1 (an efficiency)";
  return r == ParamRule::NonNegative ? ">= 0" : "> 0";
}
inline bool satisfies(ParamRule r, double v) {
  if (!std::isfinite(v)) return false;
  switch (r) {
    case ParamRule::Positive: return v > 0;
    case ParamRule::NonNegative: return v >= 0;
    case ParamRule::Efficiency: return v > 0 && v <= 1;
  }
  return false;
}

// The parameters of docs/model.md sections 1 and 8; those after them (section 9's friction) were
// added later. Random draws keep this order: the first kOriginalParamCount of every joint first,
// so that adding parameters left every earlier draw alone (uncertainty.cpp).
inline constexpr std::size_t kOriginalParamCount = 15;
static_assert(kParamInfo[kOriginalParamCount - 1].name == "a");

// Motor friction torque at speed Omega (docs/model.md section 9): viscous f Omega plus Coulomb and
// Stribeck, (Tc + Tst exp(-(Omega/omega_s)²)) tanh(Omega/omega_c). In double, with Tc = Tst = 0
// it is f Omega exactly (sections 1-8 number for number), and likewise in a Jet or AutoDiff
// scalar unless Tc or Tst carries a derivative (a free Tc at 0 is differentiated through the law).
// Whether x is zero with zero derivatives (double, ceres::Jet, Eigen::AutoDiffScalar).
template <typename T>
inline bool exactly_zero(const T& x) {
  if constexpr (std::is_same_v<T, double>) {
    return x == 0.0;
  } else if constexpr (requires { x.a; x.v; }) {  // ceres::Jet
    return x.a == 0.0 && x.v.isZero(0.0);
  } else if constexpr (requires { x.value(); x.derivatives(); }) {  // Eigen::AutoDiffScalar
    return x.value() == 0.0 && (x.derivatives().size() == 0 || x.derivatives().isZero(0.0));
  } else {
    return false;
  }
}

// The Coulomb and Stribeck part alone, (Tc + Tst exp(-(Omega/omega_s)²)) tanh(Omega/omega_c). P is
// the parameters' scalar, T the speed's: the same (a Jet in identification), or double parameters
// with a differentiated speed (the linear analysis of a law's friction feedforward).
template <typename P, typename T>
FJTUNE_ALWAYS_INLINE T coulomb_stribeck(const PlantParams<P>& p, const T& Omega) {
  using std::exp;
  using std::tanh;
  const T x = Omega / p.omega_s;
  return T((p.Tc + p.Tst * exp(-(x * x))) * tanh(T(Omega / p.omega_c)));
}
template <typename P, typename T>
FJTUNE_ALWAYS_INLINE T motor_friction(const PlantParams<P>& p, const T& Omega) {
  // Without Coulomb and Stribeck terms (nor derivatives of them) the law is f Omega exactly.
  if (exactly_zero(p.Tc) && exactly_zero(p.Tst)) return T(p.f * Omega);
  return T(p.f * Omega + coulomb_stribeck(p, Omega));
}

// Gravity torque on the link at angle q, N·m (q = 0 hangs straight down).
template <typename T>
T gravity_torque(const PlantParams<T>& p, const T& q) {
  return p.m1 * T(kGravity) * p.l1 * sine(q);
}

}  // namespace fjtune
