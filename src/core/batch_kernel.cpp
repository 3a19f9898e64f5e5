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
// The sines of the plant's link angles and of the SMC family's load estimate, and the cosines of
// the arm's joint angles, are fjtune::sine's and fjtune::cosine's in their vector forms (SLEEF's
// deterministic sin and cos: the same bits on every target), so every lane is bit-identical to
// simulate() of its scenario.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "batch_kernel.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep

#include "hwy/highway.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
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

// fjtune::sine and fjtune::cosine (sine.hpp) on a vector: SLEEF's deterministic sin and cos in
// the form for this target's vectors, the same bits as the scalar forms the scalar loop calls.
// Their AVX and AVX-512 forms are declared here, inside the target's region: sleef.h declares them
// only when the whole file is compiled for that instruction set.
#if HWY_ARCH_X86 && HWY_TARGET <= HWY_AVX3
extern "C" __m512d Sleef_cinz_sind8_u35avx512fnofma(__m512d);
extern "C" __m512d Sleef_cinz_cosd8_u35avx512fnofma(__m512d);
#define FJTUNE_SLEEF(f) Sleef_cinz_##f##d8_u35avx512fnofma
#elif HWY_ARCH_X86 && HWY_TARGET == HWY_AVX2
extern "C" __m256d Sleef_cinz_sind4_u35avx(__m256d);
extern "C" __m256d Sleef_cinz_cosd4_u35avx(__m256d);
#define FJTUNE_SLEEF(f) Sleef_cinz_##f##d4_u35avx
#elif HWY_ARCH_X86 && (HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_SSSE3)
extern "C" __m128d Sleef_cinz_sind2_u35sse2(__m128d);
extern "C" __m128d Sleef_cinz_cosd2_u35sse2(__m128d);
#define FJTUNE_SLEEF(f) Sleef_cinz_##f##d2_u35sse2
#endif
#ifdef FJTUNE_SLEEF
HWY_INLINE V SineV(D, V x) {
  V r;
  r.raw = FJTUNE_SLEEF(sin)(x.raw);
  return r;
}
HWY_INLINE V CosineV(D, V x) {
  V r;
  r.raw = FJTUNE_SLEEF(cos)(x.raw);
  return r;
}
#undef FJTUNE_SLEEF
#else
template <double (*F)(double) noexcept>
HWY_INLINE V LaneByLane(D d, V x) {  // with the scalar form
  double buf[hn::MaxLanes(D())];
  hn::StoreU(x, d, buf);
  for (size_t i = 0; i < hn::Lanes(d); ++i) buf[i] = F(buf[i]);
  return hn::LoadU(d, buf);
}
HWY_INLINE V SineV(D d, V x) { return LaneByLane<::fjtune::sine>(d, x); }
HWY_INLINE V CosineV(D d, V x) { return LaneByLane<::fjtune::cosine>(d, x); }
#endif
template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE P SinOf(D d, P x) {
  P r;
  for (int i = 0; i < K; ++i) r.v[i] = SineV(d, x.v[i]);
  return r;
}

template <int K, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE P CosOf(D d, P x) {
  P r;
  for (int i = 0; i < K; ++i) r.v[i] = CosineV(d, x.v[i]);
  return r;
}

// One joint's true plant: the single joint's terms and the arm's parameter-only link terms.
template <int K>
struct JointV {
  using P = Pk<K>;
  P K_, N, Ds, m1gl1, b1, J1, Kt, f, etaN, Jm, R, KE, L;
  P M, gs;  // kAM, kAgs
};
template <int K, int NJ>
struct PlantV {
  JointV<K> j[NJ];
  Pk<K> h[NJ][NJ];  // h[i][l] = a_i s_l for i < l (kAh)
};

// Joint j's signal s in the state.
template <int NJ>
constexpr int Ix(int signal, int j) { return ArmPlant<NJ>::index(signal, j); }

// ArmPlant<NJ>::links: A(q), c(q, w) and G(q) in its order (the absolute angles' sines and cosines
// by angle addition, the pairs' terms, chain_transform's sums, the backward sums).
template <int K, int NJ, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE void Links(D d, const PlantV<K, NJ>& p, const P (&x)[5 * NJ], P (&A)[NJ][NJ], P (&c)[NJ], P (&G)[NJ]) {
  const P zero = O::Zero(d);
  P sp[NJ], cp[NJ], rate[NJ], c_abs[NJ], M[NJ][NJ];
  sp[0] = SinOf<K>(d, x[Ix<NJ>(kQ, 0)]), cp[0] = CosOf<K>(d, x[Ix<NJ>(kQ, 0)]);
  rate[0] = x[Ix<NJ>(kW, 0)];
  for (int i = 1; i < NJ; ++i) {
    const P sq = SinOf<K>(d, x[Ix<NJ>(kQ, i)]), cq = CosOf<K>(d, x[Ix<NJ>(kQ, i)]);
    sp[i] = O::Add(O::Mul(sp[i - 1], cq), O::Mul(cp[i - 1], sq));
    cp[i] = O::Sub(O::Mul(cp[i - 1], cq), O::Mul(sp[i - 1], sq));
    rate[i] = O::Add(rate[i - 1], x[Ix<NJ>(kW, i)]);
  }
  for (int i = 0; i < NJ; ++i) M[i][i] = p.j[i].M, c_abs[i] = zero;
  for (int i = 0; i < NJ; ++i)
    for (int l = i + 1; l < NJ; ++l) {
      const P h = p.h[i][l];
      M[i][l] = M[l][i] = O::Mul(h, O::Add(O::Mul(cp[i], cp[l]), O::Mul(sp[i], sp[l])));  // h cos(phi_i - phi_l)
      const P hs = O::Mul(h, O::Sub(O::Mul(sp[i], cp[l]), O::Mul(cp[i], sp[l])));       // h sin(phi_i - phi_l)
      c_abs[i] = O::Add(c_abs[i], O::Mul(O::Mul(hs, rate[l]), rate[l]));
      c_abs[l] = O::Sub(c_abs[l], O::Mul(O::Mul(hs, rate[i]), rate[i]));
    }
  // chain_transform: A_jk = Σ_{i>=j, l>=k} M_il (the entries the solve reads: Cramer's A(0, 1),
  // the Cholesky's lower triangle).
  for (int jr = 0; jr < NJ; ++jr)
    for (int k = 0; k < NJ; ++k) {
      if (NJ > 2 && k > jr) continue;
      if (NJ == 2 && jr == 1 && k == 0) continue;
      P sum = zero;
      for (int i = jr; i < NJ; ++i)
        for (int l = k; l < NJ; ++l) sum = O::Add(sum, M[i][l]);
      A[jr][k] = sum;
    }
  for (int jr = NJ - 1; jr >= 0; --jr) {
    const P Gj = O::Mul(p.j[jr].gs, sp[jr]);
    G[jr] = jr < NJ - 1 ? O::Add(Gj, G[jr + 1]) : Gj;
    c[jr] = jr < NJ - 1 ? O::Add(c_abs[jr], c[jr + 1]) : c_abs[jr];
  }
}

// ArmPlant<NJ>::cholesky_solve, in its order: A x = b from A's lower triangle.
template <int K, int NJ, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE void CholeskySolve(const P (&A)[NJ][NJ], const P (&b)[NJ], P (&x)[NJ]) {
  P L[NJ][NJ], y[NJ];
  for (int i = 0; i < NJ; ++i) {
    for (int k = 0; k < i; ++k) {
      P sum = A[i][k];
      for (int m = 0; m < k; ++m) sum = O::Sub(sum, O::Mul(L[i][m], L[k][m]));
      L[i][k] = O::Div(sum, L[k][k]);
    }
    P diagonal = A[i][i];
    for (int m = 0; m < i; ++m) diagonal = O::Sub(diagonal, O::Mul(L[i][m], L[i][m]));
    L[i][i] = O::Sqrt(diagonal);
  }
  for (int i = 0; i < NJ; ++i) {
    P sum = b[i];
    for (int m = 0; m < i; ++m) sum = O::Sub(sum, O::Mul(L[i][m], y[m]));
    y[i] = O::Div(sum, L[i][i]);
  }
  for (int i = NJ - 1; i >= 0; --i) {
    P sum = y[i];
    for (int m = i + 1; m < NJ; ++m) sum = O::Sub(sum, O::Mul(L[m][i], x[m]));
    x[i] = O::Div(sum, L[i][i]);
  }
}

// ArmPlant<NJ>::derivative, in its order: for NJ = 1 MODEL.md section 1's joint, for NJ = 2 the
// links and Cramer's rule, for more the links and the Cholesky solve.
template <int K, int NJ, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE void Derivative(D d, const PlantV<K, NJ>& p, const P (&x)[5 * NJ], const P (&u)[NJ], P (&dx)[5 * NJ]) {
  P G[NJ], c[NJ], rhs[NJ];
  P A[NJ][NJ];
  if constexpr (NJ == 1) {
    G[0] = O::Mul(p.j[0].m1gl1, SinOf<K>(d, x[0]));  // m1 g l1 sin(q), (m1 g) l1 first as the scalar
  } else {
    Links<K, NJ>(d, p, x, A, c, G);
  }
  for (int j = 0; j < NJ; ++j) {
    const JointV<K>& pj = p.j[j];
    const P q = x[Ix<NJ>(kQ, j)], w = x[Ix<NJ>(kW, j)], th = x[Ix<NJ>(kTheta, j)], Om = x[Ix<NJ>(kOmega, j)],
            I = x[Ix<NJ>(kI, j)];
    const P tau_s = O::Add(O::Mul(pj.K_, O::Sub(O::Div(th, pj.N), q)), O::Mul(pj.Ds, O::Sub(O::Div(Om, pj.N), w)));
    rhs[j] = O::Sub(O::Sub(tau_s, G[j]), O::Mul(pj.b1, w));
    dx[Ix<NJ>(kQ, j)] = w;
    dx[Ix<NJ>(kTheta, j)] = Om;
    dx[Ix<NJ>(kOmega, j)] = O::Div(O::Sub(O::Sub(O::Mul(pj.Kt, I), O::Mul(pj.f, Om)), O::Div(tau_s, pj.etaN)), pj.Jm);
    dx[Ix<NJ>(kI, j)] = O::Div(O::Sub(O::Sub(u[j], O::Mul(pj.R, I)), O::Mul(pj.KE, Om)), pj.L);
  }
  if constexpr (NJ == 1) {
    dx[1] = O::Div(rhs[0], p.j[0].J1);
  } else if constexpr (NJ == 2) {
    const P r0 = O::Sub(rhs[0], c[0]), r1 = O::Sub(rhs[1], c[1]);
    const P det = O::Sub(O::Mul(A[0][0], A[1][1]), O::Mul(A[0][1], A[0][1]));
    dx[Ix<NJ>(kW, 0)] = O::Div(O::Sub(O::Mul(A[1][1], r0), O::Mul(A[0][1], r1)), det);
    dx[Ix<NJ>(kW, 1)] = O::Div(O::Sub(O::Mul(A[0][0], r1), O::Mul(A[0][1], r0)), det);
  } else {
    P r[NJ], acc[NJ];
    for (int j = 0; j < NJ; ++j) r[j] = O::Sub(rhs[j], c[j]);
    CholeskySolve<K, NJ>(A, r, acc);
    for (int j = 0; j < NJ; ++j) dx[Ix<NJ>(kW, j)] = acc[j];
  }
}

// rk4_step<NJ>, in its order.
template <int K, int NJ, class O = Ops<K>, class P = Pk<K>>
HWY_INLINE void Rk4Step(D d, const PlantV<K, NJ>& p, P (&x)[5 * NJ], const P (&u)[NJ], double Ts, int n_sub) {
  constexpr int kS = 5 * NJ;
  const double h = Ts / n_sub;
  const P half_h = O::Set(d, 0.5 * h), hv = O::Set(d, h), h6 = O::Set(d, h / 6.0), two = O::Set(d, 2.0);
  P k1[kS], k2[kS], k3[kS], k4[kS], stage[kS];
  for (int s = 0; s < n_sub; ++s) {
    Derivative<K, NJ>(d, p, x, u, k1);
    for (int i = 0; i < kS; ++i) stage[i] = O::Add(x[i], O::Mul(half_h, k1[i]));
    Derivative<K, NJ>(d, p, stage, u, k2);
    for (int i = 0; i < kS; ++i) stage[i] = O::Add(x[i], O::Mul(half_h, k2[i]));
    Derivative<K, NJ>(d, p, stage, u, k3);
    for (int i = 0; i < kS; ++i) stage[i] = O::Add(x[i], O::Mul(hv, k3[i]));
    Derivative<K, NJ>(d, p, stage, u, k4);
    for (int i = 0; i < kS; ++i)
      x[i] = O::Add(x[i], O::Mul(h6, O::Add(O::Add(O::Add(k1[i], O::Mul(two, k2[i])), O::Mul(two, k3[i])), k4[i])));
  }
}

// MetricsAccumulator's sums of one joint.
template <int K>
struct MetricsV {
  using P = Pk<K>;
  P iae, ise, itae, itae_th, copper, max_abs, final_e, over, settling, peak_I, sum_I2, peak_V, hold_sum, hold_sum2,
      hold_count, tv, V_previous;
};

// One vector of lanes [lane0, lane0 + Lanes) through the whole run, controller kCtl, NJ joints.
template <int kCtl, int K, int NJ>
HWY_NOINLINE void RunVector(Job& job, size_t lane0) {
  using O = Ops<K>;
  using P = Pk<K>;
  using Q = Pm<K>;
  constexpr int kS = 5 * NJ;
  const D d;
  const size_t W = O::Lanes(d);
  auto in = [&](int f, int j) { return O::LoadU(d, job.in_col(f, j) + lane0); };
  PlantV<K, NJ> p;
  for (int j = 0; j < NJ; ++j)
    p.j[j] = {in(kPK, j), in(kPN, j), in(kPDs, j), in(kPm1gl1, j), in(kPb1, j), in(kPJ1, j), in(kPKt, j), in(kPf, j),
              in(kPetaN, j), in(kPJm, j), in(kPR, j), in(kPKE, j), in(kPL, j), in(kAM, j), in(kAgs, j)};
  for (int i = 0; i < NJ; ++i)
    for (int l = i + 1; l < NJ; ++l) p.h[i][l] = in(kAh + i, l);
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
  // Every lane's noise streams: the same seed and streams as the scalar loop's Sensors of joint j.
  auto rng = [&]<size_t... J>(std::index_sequence<J...>) {
    return std::array<Rng, NJ>{Rng(so.seed, noise_stream(static_cast<int>(J)))...};
  }(std::make_index_sequence<NJ>{});
  bool started = false;
  P theta_previous[NJ], speed_filtered[NJ];

  P x[kS];
  for (int j = 0; j < NJ; ++j)
    for (int s = 0; s < 5; ++s) x[Ix<NJ>(s, j)] = in(kX0q + s, j);
  // Controller and current-loop state.
  P xi_speed[NJ], xi_current[NJ], S[NJ], z[NJ], v[NJ];
  MetricsV<K> mt[NJ];
  for (int j = 0; j < NJ; ++j) {
    theta_previous[j] = speed_filtered[j] = zero;
    xi_speed[j] = xi_current[j] = S[j] = z[j] = v[j] = zero;
    mt[j] = {zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero};
  }
  const P one = O::Set(d, 1.0);
  P samples = zero, diverged = zero;
  Q active = O::Ne(one, zero);  // all true
  const P hundred = O::Set(d, 100.0);
  struct Nominal {
    P N, Jm, f, m1gl1, etaN, Kt, defl, torque_limit, Vdc, cl_kp, cl_kiTs, KE, bga;
    P g0, g1, g2, g3, g4;
    Q load_comp, friction_ref, defl_comp;
  };
  Nominal nm[NJ];
  for (int j = 0; j < NJ; ++j)
    nm[j] = {in(kNN, j), in(kNJm, j), in(kNf, j), in(kNm1gl1, j), in(kNetaN, j), in(kNKt, j), in(kNDefl, j),
             in(kTorqueLimit, j), in(kVdc, j), in(kCLkp, j), in(kCLkiTs, j), in(kNKE, j), in(kNbga, j),
             in(kG0, j), in(kG1, j), in(kG2, j), in(kG3, j), in(kG4, j),
             O::Ne(in(kLoadComp, j), zero), O::Ne(in(kFrictionRef, j), zero), O::Ne(in(kDeflComp, j), zero)};

  P mq[NJ], mth[NJ], mOm[NJ], mI[NJ], rth[NJ], rOm[NJ], T[NJ], I_ref[NJ], Vout[NJ];
  ReferenceSample ref[NJ];
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const P tv_t = O::Set(d, t);
    // 1. Sensors.
    for (int j = 0; j < NJ; ++j) {
      mq[j] = x[Ix<NJ>(kQ, j)], mth[j] = x[Ix<NJ>(kTheta, j)], mOm[j] = x[Ix<NJ>(kOmega, j)], mI[j] = x[Ix<NJ>(kI, j)];
      if (ideal) continue;
      if (link_step > 0) mq[j] = O::Mul(O::Floor(O::Div(mq[j], O::Set(d, link_step))), O::Set(d, link_step));
      if (motor_step > 0) mth[j] = O::Mul(O::Floor(O::Div(mth[j], O::Set(d, motor_step))), O::Set(d, motor_step));
      if (encoder_speed) {
        const P raw = started ? O::Div(O::Sub(mth[j], theta_previous[j]), Tsv) : zero;
        speed_filtered[j] = O::Add(speed_filtered[j], O::Mul(O::Set(d, alpha), O::Sub(raw, speed_filtered[j])));
        theta_previous[j] = mth[j];
        mOm[j] = speed_filtered[j];
      }
      if (so.speed_noise_std > 0) mOm[j] = O::Add(mOm[j], O::Set(d, so.speed_noise_std * rng[static_cast<size_t>(j)].gaussian()));
      if (so.current_noise_std > 0) mI[j] = O::Add(mI[j], O::Set(d, so.current_noise_std * rng[static_cast<size_t>(j)].gaussian()));
    }
    started = true;
    // The SMC family's load estimate: the nominal G at the rigid-joint angles theta_m / N
    // (ArmPlant::gravity, in its order).
    P gravity[NJ];
    if constexpr (kCtl != 0) {
      P phi[NJ];
      phi[0] = O::Div(mth[0], nm[0].N);
      for (int i = 1; i < NJ; ++i) phi[i] = O::Add(phi[i - 1], O::Div(mth[i], nm[i].N));
      for (int i = NJ - 1; i >= 0; --i) {
        const P sn = SinOf<K>(d, phi[i]);
        P Gi = O::Mul(nm[i].m1gl1, sn);
        if (i < NJ - 1) Gi = O::Add(O::Add(Gi, O::Mul(nm[i].bga, sn)), gravity[i + 1]);
        gravity[i] = Gi;
      }
    }
    for (int j = 0; j < NJ; ++j) {
      const Nominal& nj = nm[j];
      // 2. References (shared), motor side per lane (motor_reference).
      ref[j] = job.trajectory[static_cast<size_t>(j)]->at(t);
      const ReferenceSample& r = ref[j];
      rth[j] = O::Mul(nj.N, O::Set(d, r.q));
      rOm[j] = O::Mul(nj.N, O::Set(d, r.w));
      P rdOm = O::Mul(nj.N, O::Set(d, r.a));
      {
        const double s = std::sin(r.q), co = std::cos(r.q);
        const P th_c = O::Add(rth[j], O::Mul(nj.defl, O::Set(d, s)));
        const P Om_c = O::Add(rOm[j], O::Mul(O::Mul(nj.defl, O::Set(d, co)), O::Set(d, r.w)));
        const P dOm_c = O::Add(rdOm, O::Mul(nj.defl, O::Set(d, co * r.a - s * r.w * r.w)));
        rth[j] = O::IfThenElse(nj.defl_comp, th_c, rth[j]);
        rOm[j] = O::IfThenElse(nj.defl_comp, Om_c, rOm[j]);
        rdOm = O::IfThenElse(nj.defl_comp, dOm_c, rdOm);
      }
      // 3. Position controller.
      if constexpr (kCtl == 0) {  // CascadePi
        const P Omega_star = O::Add(rOm[j], O::Mul(nj.g0, O::Sub(rth[j], mth[j])));
        const P e = O::Sub(Omega_star, mOm[j]);
        T[j] = PiStep<K>(d, xi_speed[j], e, O::Mul(nj.g1, e), nj.g2, nj.torque_limit);
      } else {
        const P e_th = O::Sub(rth[j], mth[j]);
        const P e_Om = O::Sub(rOm[j], mOm[j]);
        const P K1 = nj.g0;
        // SlidingTerms::equivalent
        const P tauL = O::IfThenElse(nj.load_comp, O::Div(gravity[j], nj.etaN), zero);
        const P friction_speed = O::IfThenElse(nj.friction_ref, rOm[j], mOm[j]);
        const P u_eq0 = O::Add(O::Add(O::Mul(nj.Jm, O::Add(rdOm, O::Mul(K1, e_Om))), O::Mul(nj.f, friction_speed)), tauL);
        auto switching = [&](P Sv, P Ks, P phi) {
          const P layer = O::Mul(Ks, LaneClamp<K>(O::Div(Sv, phi), one));
          return O::IfThenElse(O::Gt(phi, zero), layer, O::Mul(Ks, LaneSign<K>(d, Sv)));
        };
        if constexpr (kCtl == 1) {  // SlidingMode: K1, Ks, phi
          S[j] = O::Add(O::Mul(K1, e_th), e_Om);
          T[j] = LaneClamp<K>(O::Add(u_eq0, switching(S[j], nj.g1, nj.g2)), nj.torque_limit);
        } else if constexpr (kCtl == 2) {  // IntegralSlidingMode: K1, K0, Ks, phi, Jm K0
          S[j] = O::Add(O::Add(O::Mul(K1, e_th), e_Om), O::Mul(nj.g1, z[j]));
          const P u_eq = O::Add(u_eq0, O::Mul(nj.g4, e_th));
          T[j] = LaneClamp<K>(O::Add(u_eq, switching(S[j], nj.g2, nj.g3)), nj.torque_limit);
          z[j] = O::IfThenElse(active, O::Add(z[j], O::Mul(e_th, Tsv)), z[j]);
        } else {  // SuperTwisting: K1, alpha, beta Ts
          S[j] = O::Add(O::Mul(K1, e_th), e_Om);
          const P sgn = LaneSign<K>(d, S[j]);
          T[j] = LaneClamp<K>(O::Add(O::Add(u_eq0, O::Mul(O::Mul(nj.g1, O::Sqrt(O::Abs(S[j]))), sgn)), v[j]), nj.torque_limit);
          v[j] = O::IfThenElse(active, LaneClamp<K>(O::Add(v[j], O::Mul(nj.g2, sgn)), nj.torque_limit), v[j]);
        }
      }
      // 4. Current loop (no dither: + 0.0 as the scalar loop adds its zero dither).
      I_ref[j] = O::Add(O::Div(T[j], nj.Kt), zero);
      const P e_i = O::Sub(I_ref[j], mI[j]);
      Vout[j] = PiStep<K>(d, xi_current[j], e_i, O::Add(O::Mul(nj.cl_kp, e_i), O::Mul(nj.KE, mOm[j])), nj.cl_kiTs, nj.Vdc);
      // 5. Metrics (MetricsAccumulator::add), masked to the lanes still running.
      MetricsV<K>& a = mt[j];
      const size_t jj = static_cast<size_t>(j);
      const P q = x[Ix<NJ>(kQ, j)], I = x[Ix<NJ>(kI, j)];
      const P qf = O::Set(d, job.qf[jj]);
      const P e_q = O::Sub(O::Set(d, r.q), q);
      const P abs_e = O::Abs(e_q);
      if (k != n) {
        a.iae = O::IfThenElse(active, O::Add(a.iae, O::Mul(abs_e, Tsv)), a.iae);
        a.ise = O::IfThenElse(active, O::Add(a.ise, O::Mul(O::Mul(e_q, e_q), Tsv)), a.ise);
        a.itae = O::IfThenElse(active, O::Add(a.itae, O::Mul(O::Mul(tv_t, abs_e), Tsv)), a.itae);
        a.itae_th = O::IfThenElse(
            active, O::Add(a.itae_th, O::Mul(O::Div(O::Mul(tv_t, O::Abs(O::Sub(rth[j], x[Ix<NJ>(kTheta, j)]))), p.j[j].N), Tsv)),
            a.itae_th);
        a.copper = O::IfThenElse(active, O::Add(a.copper, O::Mul(O::Mul(O::Mul(p.j[j].R, I), I), Tsv)), a.copper);
      }
      a.max_abs = O::IfThenElse(active, LaneMax<K>(a.max_abs, abs_e), a.max_abs);
      a.final_e = O::IfThenElse(active, e_q, a.final_e);
      a.over = O::IfThenElse(active, LaneMax<K>(a.over, O::Mul(O::Sub(q, qf), O::Set(d, job.direction[jj]))), a.over);
      const Q outside = O::And(active, O::Gt(O::Abs(O::Sub(q, qf)), O::Set(d, job.band[jj])));
      a.settling = O::IfThenElse(outside, O::Set(d, t + Ts), a.settling);
      a.peak_I = O::IfThenElse(active, LaneMax<K>(a.peak_I, O::Abs(I)), a.peak_I);
      a.sum_I2 = O::IfThenElse(active, O::Add(a.sum_I2, O::Mul(I, I)), a.sum_I2);
      a.peak_V = O::IfThenElse(active, LaneMax<K>(a.peak_V, O::Abs(Vout[j])), a.peak_V);
      if (t >= job.hold_from[jj]) {
        const P dq = O::Sub(q, qf);
        a.hold_sum = O::IfThenElse(active, O::Add(a.hold_sum, dq), a.hold_sum);
        a.hold_sum2 = O::IfThenElse(active, O::Add(a.hold_sum2, O::Mul(dq, dq)), a.hold_sum2);
        a.hold_count = O::IfThenElse(active, O::Add(a.hold_count, one), a.hold_count);
      }
      if (k > 0) a.tv = O::IfThenElse(active, O::Add(a.tv, O::Abs(O::Sub(Vout[j], a.V_previous))), a.tv);
      a.V_previous = O::IfThenElse(active, Vout[j], a.V_previous);
    }
    // 6. The log of the lanes still running: per sample, a row per joint in the joints' order.
    if (job.log_every > 0 && k % job.log_every == 0) {
      double c[NJ][18][K * hn::MaxLanes(D())];
      double running[K * hn::MaxLanes(D())];
      O::StoreU(O::IfThenElse(active, one, zero), d, running);
      for (int j = 0; j < NJ; ++j) {
        const P rows[18] = {tv_t, O::Set(d, ref[j].q), x[Ix<NJ>(kQ, j)], x[Ix<NJ>(kW, j)], rth[j], x[Ix<NJ>(kTheta, j)], rOm[j],
                            x[Ix<NJ>(kOmega, j)], I_ref[j], x[Ix<NJ>(kI, j)], Vout[j], T[j], mq[j], mth[j], mOm[j], mI[j], S[j],
                            kCtl == 2 ? z[j] : v[j]};
        for (int r = 0; r < 18; ++r) O::StoreU(rows[r], d, c[j][r]);
      }
      for (size_t i = 0; i < W; ++i) {
        const size_t lane = lane0 + i;
        if (running[i] == 0.0 || static_cast<int>(lane) >= job.real_lanes) continue;
        for (int j = 0; j < NJ; ++j) {
          const auto& cj = c[j];
          LogRow row{cj[0][i], cj[1][i], cj[2][i], cj[3][i], cj[4][i], cj[5][i], cj[6][i], cj[7][i], cj[8][i], cj[9][i],
                     cj[10][i], cj[11][i], cj[12][i], cj[13][i], cj[14][i], cj[15][i], {}};
          if constexpr (kCtl >= 1) row.channels[0] = cj[16][i];
          if constexpr (kCtl >= 2) row.channels[1] = cj[17][i];
          (*job.logs)[lane].push_back(row);
        }
      }
    }
    samples = O::IfThenElse(active, O::Set(d, static_cast<double>(k + 1)), samples);
    if (k == n) break;
    // 7. Integrate the lanes still running; a lane that leaves the finite box stops here.
    P xn[kS];
    for (int i = 0; i < kS; ++i) xn[i] = x[i];
    Rk4Step<K, NJ>(d, p, xn, Vout, Ts, job.n_sub);
    Q finite = O::IsFinite(xn[0]);
    for (int i = 1; i < kS; ++i) finite = O::And(finite, O::IsFinite(xn[i]));
    for (int j = 0; j < NJ; ++j) finite = O::And(finite, O::Le(O::Abs(xn[Ix<NJ>(kQ, j)]), hundred));
    const Q blown = O::And(active, O::Not(finite));
    diverged = O::IfThenElse(blown, one, diverged);
    active = O::AndNot(blown, active);
    for (int i = 0; i < kS; ++i) x[i] = O::IfThenElse(active, xn[i], x[i]);
    if (O::AllFalse(d, active)) break;
  }
  double* out = job.out.data();
  for (int j = 0; j < NJ; ++j) {
    const MetricsV<K>& a = mt[j];
    const P results[kSamples] = {a.iae,    a.ise,    a.itae,   a.itae_th, a.copper,   a.max_abs,    a.final_e,
                                 a.over,   a.settling, a.peak_I, a.sum_I2, a.peak_V, a.hold_sum, a.hold_sum2,
                                 a.hold_count, a.tv, samples};
    for (int f = 0; f < kSamples; ++f) O::StoreU(results[f], d, out + job.column(f, j) + lane0);
  }
  O::StoreU(samples, d, out + job.column(kSamples, 0) + lane0);
  O::StoreU(diverged, d, out + job.column(kDiverged, 0) + lane0);
}

// K vectors at a time while the job has them, then one. An arm goes one vector at a time: its
// state alone fills the registers, and a second one only spills (the 2-link arm's runs per second
// on AVX-512: 815 two vectors at a time, 1,171 one at a time).
template <int kCtl, int NJ>
void RunController(Job& job) {
  const D d;
  const size_t W = hn::Lanes(d), L = static_cast<size_t>(job.lanes);
  size_t lane0 = 0;
  if constexpr (NJ == 1)
    for (; lane0 + 2 * W <= L; lane0 += 2 * W) RunVector<kCtl, 2, NJ>(job, lane0);
  for (; lane0 < L; lane0 += W) RunVector<kCtl, 1, NJ>(job, lane0);
}

template <int NJ>
void RunJoints(Job& job) {
  switch (job.controller) {
    case 0: RunController<0, NJ>(job); break;
    case 1: RunController<1, NJ>(job); break;
    case 2: RunController<2, NJ>(job); break;
    default: RunController<3, NJ>(job); break;
  }
}

void RunJob(Job& job) {
  static_assert(kMaxBatchJoints == 6);
  switch (job.joints) {
    case 1: RunJoints<1>(job); break;
    case 2: RunJoints<2>(job); break;
    case 3: RunJoints<3>(job); break;
    case 4: RunJoints<4>(job); break;
    case 5: RunJoints<5>(job); break;
    default: RunJoints<6>(job); break;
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
