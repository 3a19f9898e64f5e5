// The batched lockstep loop (see include/fjtune/batch.hpp and batch_kernel.hpp), compiled once
// per Highway target (hwy/foreach_target.h) and dispatched at run time.
//
// Every lane computes what loop.hpp's run_loop computes for its scenario, operation for
// operation and in the same order (the derivative of plant.hpp, rk4_step of simulator.hpp, the
// controllers and the current loop of controllers.hpp, Sensors, MetricsAccumulator::add), with
// the vector forms of the same IEEE operations: +, -, *, / and sqrt round exactly as the scalar
// ones, comparisons and selections replace the branches (std::clamp and std::max keep their
// NaN behaviour: IfThenElse on the same comparison). This file is compiled with
// -ffp-contract=off so that no multiply-add is fused where the scalar code has two roundings.
// The sine of the plant's link angle and of the SMC family's load estimate is fjtune::sine's in
// its vector form (SLEEF's deterministic sin: the same bits on every target), so every lane is
// bit-identical to simulate() of its scenario.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "batch_kernel.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep

#include "hwy/highway.h"

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "batch_kernel.hpp"
#include "fjtune/random.hpp"
#include "fjtune/sine.hpp"

HWY_BEFORE_NAMESPACE();
namespace fjtune::batch_detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<double>;
using V = hn::Vec<D>;
using M = hn::Mask<D>;

// A pack of K vectors, operated on together so that K independent lane groups interleave at the
// instruction level (the loop is a long dependency chain: one vector alone leaves the core idle).
template <int K>
struct Pk {
  V v[K];
};
template <int K>
struct Pm {
  M m[K];
};
template <int K>
struct Ops {
  using P = Pk<K>;
  using Q = Pm<K>;
#define FJTUNE_UNARY(name)                                       \
  static HWY_INLINE P name(P a) {                                \
    P r;                                                         \
    for (int i = 0; i < K; ++i) r.v[i] = hn::name(a.v[i]);       \
    return r;                                                    \
  }
#define FJTUNE_BINARY(name)                                      \
  static HWY_INLINE P name(P a, P b) {                           \
    P r;                                                         \
    for (int i = 0; i < K; ++i) r.v[i] = hn::name(a.v[i], b.v[i]); \
    return r;                                                    \
  }
#define FJTUNE_COMPARE(name)                                     \
  static HWY_INLINE Q name(P a, P b) {                           \
    Q r;                                                         \
    for (int i = 0; i < K; ++i) r.m[i] = hn::name(a.v[i], b.v[i]); \
    return r;                                                    \
  }
#define FJTUNE_MASKS(name)                                       \
  static HWY_INLINE Q name(Q a, Q b) {                           \
    Q r;                                                         \
    for (int i = 0; i < K; ++i) r.m[i] = hn::name(a.m[i], b.m[i]); \
    return r;                                                    \
  }
  FJTUNE_BINARY(Add) FJTUNE_BINARY(Sub) FJTUNE_BINARY(Mul) FJTUNE_BINARY(Div)
  FJTUNE_UNARY(Abs) FJTUNE_UNARY(Sqrt) FJTUNE_UNARY(Floor) FJTUNE_UNARY(Neg)
  FJTUNE_COMPARE(Lt) FJTUNE_COMPARE(Gt) FJTUNE_COMPARE(Eq) FJTUNE_COMPARE(Ne) FJTUNE_COMPARE(Le)
  FJTUNE_MASKS(And) FJTUNE_MASKS(Or) FJTUNE_MASKS(AndNot)
#undef FJTUNE_UNARY
#undef FJTUNE_BINARY
#undef FJTUNE_COMPARE
#undef FJTUNE_MASKS
  static HWY_INLINE Q Not(Q a) {
    Q r;
    for (int i = 0; i < K; ++i) r.m[i] = hn::Not(a.m[i]);
    return r;
  }
  static HWY_INLINE Q IsFinite(P a) {
    Q r;
    for (int i = 0; i < K; ++i) r.m[i] = hn::IsFinite(a.v[i]);
    return r;
  }
  static HWY_INLINE P IfThenElse(Q m, P a, P b) {
    P r;
    for (int i = 0; i < K; ++i) r.v[i] = hn::IfThenElse(m.m[i], a.v[i], b.v[i]);
    return r;
  }
  static HWY_INLINE P Set(D d, double x) {
    P r;
    for (int i = 0; i < K; ++i) r.v[i] = hn::Set(d, x);
    return r;
  }
  static HWY_INLINE P Zero(D d) { return Set(d, 0.0); }
  static HWY_INLINE size_t Lanes(D d) { return K * hn::Lanes(d); }
  static HWY_INLINE P LoadU(D d, const double* p) {
    P r;
    for (int i = 0; i < K; ++i) r.v[i] = hn::LoadU(d, p + static_cast<size_t>(i) * hn::Lanes(d));
    return r;
  }
  static HWY_INLINE void StoreU(P a, D d, double* p) {
    for (int i = 0; i < K; ++i) hn::StoreU(a.v[i], d, p + static_cast<size_t>(i) * hn::Lanes(d));
  }
  static HWY_INLINE bool AllFalse(D d, Q m) {
    bool all = true;
    for (int i = 0; i < K; ++i) all = all && hn::AllFalse(d, m.m[i]);
    return all;
  }
};

// std::clamp(u, -limit, limit): (u < -limit) ? -limit : (limit < u) ? limit : u.
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE P LaneClamp(P u, P limit) {
  const P neg = O::Neg(limit);
  return O::IfThenElse(O::Lt(u, neg), neg, O::IfThenElse(O::Lt(limit, u), limit, u));
}
// std::max(a, b): (a < b) ? b : a.
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE P LaneMax(P a, P b) { return O::IfThenElse(O::Lt(a, b), b, a); }
// (S > 0) - (S < 0) as a double.
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE P LaneSign(D d, P S) {
  const P one = O::Set(d, 1.0), zero = O::Zero(d);
  return O::Sub(O::IfThenElse(O::Gt(S, zero), one, zero), O::IfThenElse(O::Lt(S, zero), one, zero));
}
// ClampedPi::step: u = u_wo + xi, y = sat(u), xi += ki_Ts e if u == y or e u < 0.
template <int K, class O = Ops<K>, class P = Pk<K>, class Q = Pm<K>>
HWY_INLINE P PiStep(D d, P& xi, P e, P u_wo, P ki_Ts, P limit) {
  const P u = O::Add(u_wo, xi);
  const P y = LaneClamp<K>(u, limit);
  const Q update = O::Or(O::Eq(u, y), O::Lt(O::Mul(e, u), O::Zero(d)));
  xi = O::IfThenElse(update, O::Add(xi, O::Mul(ki_Ts, e)), xi);
  return y;
}

// fjtune::sine (sine.hpp) on a vector: SLEEF's deterministic sin in the form for this target's
// vectors, the same bits as the scalar form the scalar loop calls. Its AVX and AVX-512 forms are
// declared here, inside the target's region: sleef.h declares them only when the whole file is
// compiled for that instruction set.
#if HWY_ARCH_X86 && HWY_TARGET <= HWY_AVX3
extern "C" __m512d Sleef_cinz_sind8_u35avx512fnofma(__m512d);
HWY_INLINE V SineV(D, V x) {
  V r;
  r.raw = Sleef_cinz_sind8_u35avx512fnofma(x.raw);
  return r;
}
#elif HWY_ARCH_X86 && HWY_TARGET == HWY_AVX2
extern "C" __m256d Sleef_cinz_sind4_u35avx(__m256d);
HWY_INLINE V SineV(D, V x) {
  V r;
  r.raw = Sleef_cinz_sind4_u35avx(x.raw);
  return r;
}
#elif HWY_ARCH_X86 && (HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_SSSE3)
extern "C" __m128d Sleef_cinz_sind2_u35sse2(__m128d);
HWY_INLINE V SineV(D, V x) {
  V r;
  r.raw = Sleef_cinz_sind2_u35sse2(x.raw);
  return r;
}
#else
HWY_INLINE V SineV(D d, V x) {  // lane by lane, with the scalar form
  double buf[hn::MaxLanes(D())];
  hn::StoreU(x, d, buf);
  for (size_t i = 0; i < hn::Lanes(d); ++i) buf[i] = ::fjtune::sine(buf[i]);
  return hn::LoadU(d, buf);
}
#endif
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE P SinOf(D d, P x) {
  P r;
  for (int i = 0; i < K; ++i) r.v[i] = SineV(d, x.v[i]);
  return r;
}

template <int K>
struct PlantV {
  using P = Pk<K>;
  P K_, N, Ds, m1gl1, b1, J1, Kt, f, etaN, Jm, R, KE, L;
};

// ArmPlant<1>::derivative, in its order.
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE void Derivative(D d, const PlantV<K>& p, const P (&x)[5], P u, P (&dx)[5]) {
  const P q = x[0], w = x[1], th = x[2], Om = x[3], I = x[4];
  const P G = O::Mul(p.m1gl1, SinOf<K>(d, q));  // m1 g l1 sin(q), (m1 g) l1 first as the scalar
  const P tau_s = O::Add(O::Mul(p.K_, O::Sub(O::Div(th, p.N), q)), O::Mul(p.Ds, O::Sub(O::Div(Om, p.N), w)));
  const P rhs = O::Sub(O::Sub(tau_s, G), O::Mul(p.b1, w));
  dx[0] = w;
  dx[2] = Om;
  dx[3] = O::Div(O::Sub(O::Sub(O::Mul(p.Kt, I), O::Mul(p.f, Om)), O::Div(tau_s, p.etaN)), p.Jm);
  dx[4] = O::Div(O::Sub(O::Sub(u, O::Mul(p.R, I)), O::Mul(p.KE, Om)), p.L);
  dx[1] = O::Div(rhs, p.J1);
}

// rk4_step<1>, in its order.
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE void Rk4Step(D d, const PlantV<K>& p, P (&x)[5], P u, double Ts, int n_sub) {
  const double h = Ts / n_sub;
  const P half_h = O::Set(d, 0.5 * h), hv = O::Set(d, h), h6 = O::Set(d, h / 6.0), two = O::Set(d, 2.0);
  P k1[5], k2[5], k3[5], k4[5], stage[5];
  for (int s = 0; s < n_sub; ++s) {
    Derivative<K>(d, p, x, u, k1);
    for (int i = 0; i < 5; ++i) stage[i] = O::Add(x[i], O::Mul(half_h, k1[i]));
    Derivative<K>(d, p, stage, u, k2);
    for (int i = 0; i < 5; ++i) stage[i] = O::Add(x[i], O::Mul(half_h, k2[i]));
    Derivative<K>(d, p, stage, u, k3);
    for (int i = 0; i < 5; ++i) stage[i] = O::Add(x[i], O::Mul(hv, k3[i]));
    Derivative<K>(d, p, stage, u, k4);
    for (int i = 0; i < 5; ++i)
      x[i] = O::Add(x[i], O::Mul(h6, O::Add(O::Add(O::Add(k1[i], O::Mul(two, k2[i])), O::Mul(two, k3[i])), k4[i])));
  }
}

// One vector of lanes [lane0, lane0 + Lanes) through the whole run, controller kCtl.
template <int kCtl, int K>
HWY_NOINLINE void RunVector(Job& job, size_t lane0) {
  using O = Ops<K>;
  using P = Pk<K>;
  using Q = Pm<K>;
  const D d;
  const size_t W = O::Lanes(d);
  auto in = [&](int f) { return O::LoadU(d, job.in_col(f) + lane0); };
  const PlantV<K> p{in(kPK), in(kPN), in(kPDs), in(kPm1gl1), in(kPb1), in(kPJ1), in(kPKt), in(kPf),
                 in(kPetaN), in(kPJm), in(kPR), in(kPKE), in(kPL)};
  const P zero = O::Zero(d);
  const double Ts = job.Ts;
  const long n = job.n;
  const P Tsv = O::Set(d, Ts);
  const SensorOptions& so = job.sensors;
  const bool ideal = so.ideal();
  const double motor_step = so.motor_counts > 0 ? 2.0 * M_PI / so.motor_counts : 0.0;
  const double link_step = so.link_counts > 0 ? 2.0 * M_PI / so.link_counts : 0.0;
  const double alpha = 1.0 - std::exp(-2.0 * M_PI * so.speed_filter_hz * Ts);
  const bool encoder_speed = so.speed == SpeedSensing::EncoderDifference;
  Rng rng(so.seed, 0);  // every lane's noise stream: the same seed and stream as the scalar Sensors
  bool started = false;
  P theta_previous = zero, speed_filtered = zero;

  P x[5] = {in(kX0q), in(kX0w), in(kX0th), in(kX0Om), in(kX0I)};
  P xi_speed = zero, xi_current = zero, S = zero, z = zero, v = zero;  // controller and current-loop state
  // Metrics (MetricsAccumulator).
  P iae = zero, ise = zero, itae = zero, itae_th = zero, copper = zero, max_abs = zero, final_e = zero, over = zero,
    settling = zero, peak_I = zero, sum_I2 = zero, peak_V = zero, hold_sum = zero, hold_sum2 = zero, hold_count = zero,
    tv = zero, V_previous = zero;
  const P one = O::Set(d, 1.0);
  P samples = zero, diverged = zero;
  Q active = O::Ne(one, zero);  // all true
  const P qf = O::Set(d, job.qf), direction = O::Set(d, job.direction), band = O::Set(d, job.band);
  const P hundred = O::Set(d, 100.0);
  const P trueN = p.N, trueR = p.R;
  const P nomN = in(kNN), nomJm = in(kNJm), nomf = in(kNf), nomm1gl1 = in(kNm1gl1), nometaN = in(kNetaN), nomKt = in(kNKt),
          defl = in(kNDefl), torque_limit = in(kTorqueLimit), Vdc = in(kVdc), cl_kp = in(kCLkp), cl_kiTs = in(kCLkiTs),
          nomKE = in(kNKE);
  const P g0 = in(kG0), g1 = in(kG1), g2 = in(kG2), g3 = in(kG3), g4 = in(kG4);
  const Q load_comp = O::Ne(in(kLoadComp), zero), friction_ref = O::Ne(in(kFrictionRef), zero),
          defl_comp = O::Ne(in(kDeflComp), zero);

  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const P tv_t = O::Set(d, t);
    // 1. Sensors.
    P mq = x[0], mth = x[2], mOm = x[3], mI = x[4];
    if (!ideal) {
      if (link_step > 0) mq = O::Mul(O::Floor(O::Div(x[0], O::Set(d, link_step))), O::Set(d, link_step));
      if (motor_step > 0) mth = O::Mul(O::Floor(O::Div(x[2], O::Set(d, motor_step))), O::Set(d, motor_step));
      if (encoder_speed) {
        const P raw = started ? O::Div(O::Sub(mth, theta_previous), Tsv) : zero;
        speed_filtered = O::Add(speed_filtered, O::Mul(O::Set(d, alpha), O::Sub(raw, speed_filtered)));
        theta_previous = mth;
        mOm = speed_filtered;
      }
      started = true;
      if (so.speed_noise_std > 0) mOm = O::Add(mOm, O::Set(d, so.speed_noise_std * rng.gaussian()));
      if (so.current_noise_std > 0) mI = O::Add(mI, O::Set(d, so.current_noise_std * rng.gaussian()));
    }
    // 2. References (shared), motor side per lane (motor_reference).
    const ReferenceSample ref = job.trajectory->at(t);
    P rth = O::Mul(nomN, O::Set(d, ref.q)), rOm = O::Mul(nomN, O::Set(d, ref.w)), rdOm = O::Mul(nomN, O::Set(d, ref.a));
    {
      const double s = std::sin(ref.q), co = std::cos(ref.q);
      const P th_c = O::Add(rth, O::Mul(defl, O::Set(d, s)));
      const P Om_c = O::Add(rOm, O::Mul(O::Mul(defl, O::Set(d, co)), O::Set(d, ref.w)));
      const P dOm_c = O::Add(rdOm, O::Mul(defl, O::Set(d, co * ref.a - s * ref.w * ref.w)));
      rth = O::IfThenElse(defl_comp, th_c, rth);
      rOm = O::IfThenElse(defl_comp, Om_c, rOm);
      rdOm = O::IfThenElse(defl_comp, dOm_c, rdOm);
    }
    // 3. Position controller.
    P T;
    if constexpr (kCtl == 0) {  // CascadePi
      const P Omega_star = O::Add(rOm, O::Mul(g0, O::Sub(rth, mth)));
      const P e = O::Sub(Omega_star, mOm);
      T = PiStep<K>(d, xi_speed, e, O::Mul(g1, e), g2, torque_limit);
    } else {
      const P gravity = O::Mul(nomm1gl1, SinOf<K>(d, O::Div(mth, nomN)));  // the nominal G(theta_m / N)
      const P e_th = O::Sub(rth, mth);
      const P e_Om = O::Sub(rOm, mOm);
      const P K1 = g0;
      // SlidingTerms::equivalent
      const P tauL = O::IfThenElse(load_comp, O::Div(gravity, nometaN), zero);
      const P friction_speed = O::IfThenElse(friction_ref, rOm, mOm);
      const P u_eq0 = O::Add(O::Add(O::Mul(nomJm, O::Add(rdOm, O::Mul(K1, e_Om))), O::Mul(nomf, friction_speed)), tauL);
      auto switching = [&](P Sv, P Ks, P phi) {
        const P layer = O::Mul(Ks, LaneClamp<K>(O::Div(Sv, phi), one));
        return O::IfThenElse(O::Gt(phi, zero), layer, O::Mul(Ks, LaneSign<K>(d, Sv)));
      };
      if constexpr (kCtl == 1) {  // SlidingMode: K1, Ks, phi
        S = O::Add(O::Mul(K1, e_th), e_Om);
        T = LaneClamp<K>(O::Add(u_eq0, switching(S, g1, g2)), torque_limit);
      } else if constexpr (kCtl == 2) {  // IntegralSlidingMode: K1, K0, Ks, phi, Jm K0
        S = O::Add(O::Add(O::Mul(K1, e_th), e_Om), O::Mul(g1, z));
        const P u_eq = O::Add(u_eq0, O::Mul(g4, e_th));
        T = LaneClamp<K>(O::Add(u_eq, switching(S, g2, g3)), torque_limit);
        z = O::IfThenElse(active, O::Add(z, O::Mul(e_th, Tsv)), z);
      } else {  // SuperTwisting: K1, alpha, beta Ts
        S = O::Add(O::Mul(K1, e_th), e_Om);
        const P sgn = LaneSign<K>(d, S);
        T = LaneClamp<K>(O::Add(O::Add(u_eq0, O::Mul(O::Mul(g1, O::Sqrt(O::Abs(S))), sgn)), v), torque_limit);
        v = O::IfThenElse(active, LaneClamp<K>(O::Add(v, O::Mul(g2, sgn)), torque_limit), v);
      }
    }
    // 4. Current loop (no dither: + 0.0 as the scalar loop adds its zero dither).
    const P I_ref = O::Add(O::Div(T, nomKt), zero);
    const P e_i = O::Sub(I_ref, mI);
    const P Vout = PiStep<K>(d, xi_current, e_i, O::Add(O::Mul(cl_kp, e_i), O::Mul(nomKE, mOm)), cl_kiTs, Vdc);
    // 5. Metrics (MetricsAccumulator::add), masked to the lanes still running.
    {
      const P e_q = O::Sub(O::Set(d, ref.q), x[0]);
      const P abs_e = O::Abs(e_q);
      if (k != n) {
        iae = O::IfThenElse(active, O::Add(iae, O::Mul(abs_e, Tsv)), iae);
        ise = O::IfThenElse(active, O::Add(ise, O::Mul(O::Mul(e_q, e_q), Tsv)), ise);
        itae = O::IfThenElse(active, O::Add(itae, O::Mul(O::Mul(tv_t, abs_e), Tsv)), itae);
        itae_th = O::IfThenElse(
            active, O::Add(itae_th, O::Mul(O::Div(O::Mul(tv_t, O::Abs(O::Sub(rth, x[2]))), trueN), Tsv)), itae_th);
        copper = O::IfThenElse(active, O::Add(copper, O::Mul(O::Mul(O::Mul(trueR, x[4]), x[4]), Tsv)), copper);
      }
      max_abs = O::IfThenElse(active, LaneMax<K>(max_abs, abs_e), max_abs);
      final_e = O::IfThenElse(active, e_q, final_e);
      over = O::IfThenElse(active, LaneMax<K>(over, O::Mul(O::Sub(x[0], qf), direction)), over);
      const Q outside = O::And(active, O::Gt(O::Abs(O::Sub(x[0], qf)), band));
      settling = O::IfThenElse(outside, O::Set(d, t + Ts), settling);
      peak_I = O::IfThenElse(active, LaneMax<K>(peak_I, O::Abs(x[4])), peak_I);
      sum_I2 = O::IfThenElse(active, O::Add(sum_I2, O::Mul(x[4], x[4])), sum_I2);
      peak_V = O::IfThenElse(active, LaneMax<K>(peak_V, O::Abs(Vout)), peak_V);
      if (t >= job.hold_from) {
        const P dq = O::Sub(x[0], qf);
        hold_sum = O::IfThenElse(active, O::Add(hold_sum, dq), hold_sum);
        hold_sum2 = O::IfThenElse(active, O::Add(hold_sum2, O::Mul(dq, dq)), hold_sum2);
        hold_count = O::IfThenElse(active, O::Add(hold_count, one), hold_count);
      }
      if (k > 0) tv = O::IfThenElse(active, O::Add(tv, O::Abs(O::Sub(Vout, V_previous))), tv);
      V_previous = O::IfThenElse(active, Vout, V_previous);
    }
    // 6. The log of the lanes still running.
    if (job.log_every > 0 && k % job.log_every == 0) {
      double c[21][K * hn::MaxLanes(D())];
      const P rows[21] = {tv_t, O::Set(d, ref.q), x[0], x[1], rth, x[2], rOm, x[3], I_ref, x[4], Vout, T, mq, mth, mOm, mI, S,
                          kCtl == 2 ? z : v, O::IfThenElse(active, one, zero), zero, zero};
      for (int r = 0; r < 19; ++r) O::StoreU(rows[r], d, c[r]);
      for (size_t i = 0; i < W; ++i) {
        const size_t lane = lane0 + i;
        if (c[18][i] == 0.0 || static_cast<int>(lane) >= job.real_lanes) continue;
        LogRow row{c[0][i], c[1][i], c[2][i], c[3][i], c[4][i], c[5][i], c[6][i], c[7][i], c[8][i], c[9][i], c[10][i],
                   c[11][i], c[12][i], c[13][i], c[14][i], c[15][i], {}};
        if constexpr (kCtl >= 1) row.channels[0] = c[16][i];
        if constexpr (kCtl >= 2) row.channels[1] = c[17][i];
        (*job.logs)[lane].push_back(row);
      }
    }
    samples = O::IfThenElse(active, O::Set(d, static_cast<double>(k + 1)), samples);
    if (k == n) break;
    // 7. Integrate the lanes still running; a lane that leaves the finite box stops here.
    P xn[5] = {x[0], x[1], x[2], x[3], x[4]};
    Rk4Step<K>(d, p, xn, Vout, Ts, job.n_sub);
    Q finite = O::IsFinite(xn[0]);
    for (int i = 1; i < 5; ++i) finite = O::And(finite, O::IsFinite(xn[i]));
    const Q blown = O::And(active, O::Not(O::And(finite, O::Le(O::Abs(xn[0]), hundred))));
    diverged = O::IfThenElse(blown, one, diverged);
    active = O::AndNot(blown, active);
    for (int i = 0; i < 5; ++i) x[i] = O::IfThenElse(active, xn[i], x[i]);
    if (O::AllFalse(d, active)) break;
  }
  double* out = job.out.data();
  const size_t L = static_cast<size_t>(job.lanes);
  const P results[kOutCount] = {iae, ise, itae, itae_th, copper, max_abs, final_e, over, settling, peak_I, sum_I2, peak_V,
                                hold_sum, hold_sum2, hold_count, tv, samples, samples, diverged};
  for (int f = 0; f < kOutCount; ++f) O::StoreU(results[f], d, out + static_cast<size_t>(f) * L + lane0);
}

// K vectors at a time while the job has them, then one.
template <int kCtl>
void RunController(Job& job) {
  const D d;
  const size_t W = hn::Lanes(d), L = static_cast<size_t>(job.lanes);
  size_t lane0 = 0;
  for (; lane0 + 2 * W <= L; lane0 += 2 * W) RunVector<kCtl, 2>(job, lane0);
  for (; lane0 < L; lane0 += W) RunVector<kCtl, 1>(job, lane0);
}

void RunJob(Job& job) {
  switch (job.controller) {
    case 0: RunController<0>(job); break;
    case 1: RunController<1>(job); break;
    case 2: RunController<2>(job); break;
    default: RunController<3>(job); break;
  }
}

const char* TargetName() { return hwy::TargetName(HWY_TARGET); }

}  // namespace HWY_NAMESPACE
}  // namespace fjtune::batch_detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace fjtune::batch_detail {
HWY_EXPORT(RunJob);
HWY_EXPORT(TargetName);

void run_job(Job& job) { HWY_DYNAMIC_DISPATCH(RunJob)(job); }
std::string dispatched_target() { return HWY_DYNAMIC_DISPATCH(TargetName)(); }

std::vector<std::string> available_targets() {
  std::vector<std::string> names;
  for (const std::int64_t t : hwy::SupportedAndGeneratedTargets()) names.push_back(hwy::TargetName(t));
  return names;
}

bool restrict_targets(const std::string& target) {
  hwy::SetSupportedTargetsForTest(0);  // the machine's own list again
  if (target.empty()) return true;
  for (const std::int64_t t : hwy::SupportedAndGeneratedTargets())
    if (target == hwy::TargetName(t)) {
      hwy::SetSupportedTargetsForTest(t);
      return true;
    }
  return false;
}
}  // namespace fjtune::batch_detail
#endif
