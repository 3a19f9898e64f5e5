#pragma once
// The sine and cosine of the model's angles (the links' gravity, mass-matrix and Coriolis terms,
// the SMC family's load estimate): SLEEF's deterministic sin and cos (Sleef_cinz_sind*_u35: within 3.5 ulp, no fused
// multiply-add), which returns the same bits on every instruction set and vector width. (The
// 1.0-ulp form costs 2.4 times as much per lane and 1.5 times the latency; the model's angles
// need neither bound: a relative 1e-15 in the gravity torque is far below any parameter's error.) The scalar loop and
// every lane of the batched loop (batch.hpp) take it, so a lane is bit-identical to simulate()
// of its scenario on any machine fjtune dispatches to. std::sin (glibc) is not: its vector forms
// are a few ulp from it, and its own result differs between its FMA and non-FMA builds.
#include <cmath>

namespace fjtune {

// sin(x) and cos(x) for a double.
double sine(double x) noexcept;
double cosine(double x) noexcept;

// For any other scalar type: a ceres::Jet (members a, v) gets the same value part and cos(a) v as
// its derivative part; anything else takes its own sin.
template <typename T>
T sine(const T& x) {
  if constexpr (requires { x.a; x.v; }) {
    using std::cos;
    T r;
    r.a = sine(x.a);
    r.v = cos(x.a) * x.v;
    return r;
  } else {
    using std::sin;
    return sin(x);
  }
}
// Likewise: a ceres::Jet gets cosine(a) and -sin(a) v; anything else its own cos.
template <typename T>
T cosine(const T& x) {
  if constexpr (requires { x.a; x.v; }) {
    using std::sin;
    T r;
    r.a = cosine(x.a);
    r.v = -sin(x.a) * x.v;
    return r;
  } else {
    using std::cos;
    return cos(x);
  }
}

}  // namespace fjtune
