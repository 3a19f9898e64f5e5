// The lanes scalar: one SIMD vector of doubles that a control law's step() (controllers.hpp,
// link_controllers.hpp) and the current loop's run on in the batched loop (batch_kernel.cpp),
// one lane per scenario. Internal to fjtune_core; a Highway per-target header (included once per
// target after hwy/foreach_target.h, hence the toggled guard).
//
// Each operation is the IEEE operation of the double code, lane by lane (Highway's Add, Mul, Lt,
// IfThenElse, Sqrt, ...). A double converts to every lane, so `gain * e` is the scalar code's
// product in each lane. A law is a class template over its parameters' scalar (CascadePiT<P>):
// the kernel builds each lane's law in double, as the scalar loop does, and gathers the members
// that may differ per lane (the law's per_lane(): its gains) into one law over this scalar, the
// others (shared(): flags, nominal model, limits) once, equal in every lane (checked). A comparison gives a LaneMask, and select() (found by
// argument-dependent lookup from control_basics.hpp's templates) chooses per lane where the
// double code branches. So a law is written once, and each lane computes what the scalar loop
// computes for its scenario, bit for bit (the kernel is compiled with -ffp-contract=off: no
// multiply-add fused where the scalar code rounds twice).
//
// How the per-target code reaches a law written outside Highway's regions: the laws' templates
// are compiled for the baseline instruction set, so these operations are ordinary inline
// functions with the target's attribute (HWY_ATTR, written on each: GCC does not apply the
// region's pragma to functions defined in a class), which a baseline body may call but not
// inline; the kernel's RunVector is flattened (HWY_FLATTEN), which inlines the law and these
// operations into it, where the target's instructions are allowed. Nothing of a law is then left
// as a call.
#if defined(FJTUNE_LANES_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef FJTUNE_LANES_INL_H_
#undef FJTUNE_LANES_INL_H_
#else
#define FJTUNE_LANES_INL_H_
#endif

#include <cmath>

#include "fjtune/sine.hpp"
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace fjtune::batch_detail::lanes {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using LaneTag = hn::ScalableTag<double>;

// A comparison's outcome per lane.
struct LaneMask {
  hn::Mask<LaneTag> m;
  friend HWY_ATTR inline LaneMask operator|(LaneMask a, LaneMask b) { return {hn::Or(a.m, b.m)}; }
  friend HWY_ATTR inline LaneMask operator&(LaneMask a, LaneMask b) { return {hn::And(a.m, b.m)}; }
};

struct Lane {
  hn::Vec<LaneTag> v;

  Lane() = default;
  // Every lane x: the scalar code's constant.
  HWY_ATTR Lane(double x) : v(hn::Set(LaneTag(), x)) {}  // NOLINT(google-explicit-constructor)
  HWY_ATTR explicit Lane(hn::Vec<LaneTag> x) : v(x) {}

  friend HWY_ATTR inline Lane operator+(const Lane& a, const Lane& b) { return Lane(hn::Add(a.v, b.v)); }
  friend HWY_ATTR inline Lane operator-(const Lane& a, const Lane& b) { return Lane(hn::Sub(a.v, b.v)); }
  friend HWY_ATTR inline Lane operator*(const Lane& a, const Lane& b) { return Lane(hn::Mul(a.v, b.v)); }
  friend HWY_ATTR inline Lane operator/(const Lane& a, const Lane& b) { return Lane(hn::Div(a.v, b.v)); }
  friend HWY_ATTR inline Lane operator-(const Lane& a) { return Lane(hn::Neg(a.v)); }
  friend HWY_ATTR inline LaneMask operator<(const Lane& a, const Lane& b) { return {hn::Lt(a.v, b.v)}; }
  friend HWY_ATTR inline LaneMask operator>(const Lane& a, const Lane& b) { return {hn::Gt(a.v, b.v)}; }
  friend HWY_ATTR inline LaneMask operator<=(const Lane& a, const Lane& b) { return {hn::Le(a.v, b.v)}; }
  friend HWY_ATTR inline LaneMask operator>=(const Lane& a, const Lane& b) { return {hn::Ge(a.v, b.v)}; }
  friend HWY_ATTR inline LaneMask operator==(const Lane& a, const Lane& b) { return {hn::Eq(a.v, b.v)}; }
  friend HWY_ATTR inline LaneMask operator!=(const Lane& a, const Lane& b) { return {hn::Ne(a.v, b.v)}; }
  // a where m, else b: the double code's ternary, per lane.
  friend HWY_ATTR inline Lane select(const LaneMask& m, const Lane& a, const Lane& b) {
    return Lane(hn::IfThenElse(m.m, a.v, b.v));
  }
  friend HWY_ATTR inline Lane abs(const Lane& a) { return Lane(hn::Abs(a.v)); }
  friend HWY_ATTR inline Lane sqrt(const Lane& a) { return Lane(hn::Sqrt(a.v)); }
  // Lane by lane through the scalar code's own functions: the friction law's Coulomb and Stribeck
  // terms (exp, tanh; a batched scenario has them at zero: batch.cpp) and the composite law's
  // gravity feedforward (fjtune::sine).
  friend HWY_ATTR inline Lane exp(const Lane& a) { return a.each<[](double x) { return std::exp(x); }>(); }
  friend HWY_ATTR inline Lane tanh(const Lane& a) { return a.each<[](double x) { return std::tanh(x); }>(); }
  friend HWY_ATTR inline Lane sine(const Lane& a) { return a.each<[](double x) { return ::fjtune::sine(x); }>(); }
  friend HWY_ATTR inline Lane cosine(const Lane& a) { return a.each<[](double x) { return ::fjtune::cosine(x); }>(); }

  template <auto F>
  HWY_ATTR Lane each() const {
    const LaneTag d;
    double buf[hn::MaxLanes(LaneTag())];
    hn::StoreU(v, d, buf);
    for (size_t i = 0; i < hn::Lanes(d); ++i) buf[i] = F(buf[i]);
    return Lane(hn::LoadU(d, buf));
  }
};

}  // namespace HWY_NAMESPACE
}  // namespace fjtune::batch_detail::lanes
HWY_AFTER_NAMESPACE();

#endif  // FJTUNE_LANES_INL_H_
