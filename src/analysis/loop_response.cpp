// See loop_response.hpp. Compiled with -ffp-contract=off (src/analysis/CMakeLists.txt): no fused
// multiply-add, so that each instruction-set copy of the kernel gives the same bits.
#include "loop_response.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>

namespace fjtune::analysis {
namespace {

constexpr int W = LoopResponse::kLanes;

// kLanes doubles as one value of GCC's (and clang's) vector extension: each operation below is
// one AVX-512 instruction, two AVX2 or four SSE2 ones, lane by lane the same IEEE operation.
typedef double Lanes __attribute__((vector_size(8 * W)));
typedef long long Mask __attribute__((vector_size(8 * W)));
static_assert(sizeof(Lanes) == sizeof(double) * W);

[[gnu::always_inline]] inline Lanes pick(Mask m, Lanes a, Lanes b) {  // a where m, else b
  return reinterpret_cast<Lanes>((reinterpret_cast<Mask>(a) & m) | (reinterpret_cast<Mask>(b) & ~m));
}

constexpr int kMax = LoopResponse::kMaxStates;

// (zI - H) x = b for the W frequencies of z = (zr, zi), then y = d + c x; lanes past `count` are
// computed and dropped. M is stored row-major, x by row, a Lanes value each. GCC compiles a copy
// for AVX-512, one for AVX2 and the baseline, and picks one at load time (the lanes are
// independent: the same operations in the same order, whatever the vector width).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void solve_lanes(int n, const double* h, const double* b, const double* c, double d, const double* zr_in,
                 const double* zi_in, double* yr_out, double* yi_out) {
  // Work space on the stack, left uninitialised (only what is written is read).
  Lanes mr[kMax * kMax], mi[kMax * kMax], xr[kMax], xi[kMax];
  Lanes zr, zi;
  __builtin_memcpy(&zr, zr_in, sizeof zr);
  __builtin_memcpy(&zi, zi_in, sizeof zi);
  const Lanes zero{};
  for (int i = 0; i < n; ++i) {
    for (int j = i > 0 ? i - 1 : 0; j < n; ++j) {  // H is upper Hessenberg: nothing below is read
      mr[i * n + j] = zero - h[i * n + j];
      mi[i * n + j] = zero;
    }
    mr[i * n + i] += zr;
    mi[i * n + i] += zi;
    xr[i] = zero + b[i];
    xi[i] = zero;
  }
  for (int k = 0; k + 1 < n; ++k) {  // rows k and k+1 hold column k
    const int kk = k * n + k, lk = (k + 1) * n + k;
    const Mask swap = mr[lk] * mr[lk] + mi[lk] * mi[lk] > mr[kk] * mr[kk] + mi[kk] * mi[kk];
    for (int j = k; j < n; ++j) {
      const int u = k * n + j, v = (k + 1) * n + j;
      const Lanes ar = mr[u], ai = mi[u], br = mr[v], bi = mi[v];
      mr[u] = pick(swap, br, ar), mi[u] = pick(swap, bi, ai);
      mr[v] = pick(swap, ar, br), mi[v] = pick(swap, ai, bi);
    }
    {
      const Lanes ar = xr[k], ai = xi[k], br = xr[k + 1], bi = xi[k + 1];
      xr[k] = pick(swap, br, ar), xi[k] = pick(swap, bi, ai);
      xr[k + 1] = pick(swap, ar, br), xi[k + 1] = pick(swap, ai, bi);
    }
    // The multiplier M(k+1,k) / M(k,k) (0 where M(k+1,k) is 0: nothing to eliminate).
    const Lanes pr = mr[kk], pi = mi[kk], qr = mr[lk], qi = mi[lk];
    const Lanes den = pr * pr + pi * pi;
    const Mask none = (qr == zero) & (qi == zero);
    const Lanes fr = pick(none, zero, (qr * pr + qi * pi) / den);
    const Lanes fi = pick(none, zero, (qi * pr - qr * pi) / den);
    for (int j = k + 1; j < n; ++j) {
      const int u = k * n + j, v = (k + 1) * n + j;
      const Lanes ur = mr[u], ui = mi[u];
      mr[v] -= fr * ur - fi * ui;
      mi[v] -= fr * ui + fi * ur;
    }
    const Lanes ur = xr[k], ui = xi[k];
    xr[k + 1] -= fr * ur - fi * ui;
    xi[k + 1] -= fr * ui + fi * ur;
  }
  for (int k = n - 1; k >= 0; --k) {
    Lanes vr = xr[k], vi = xi[k];
    for (int j = k + 1; j < n; ++j) {
      const Lanes ar = mr[k * n + j], ai = mi[k * n + j], br = xr[j], bi = xi[j];
      vr -= ar * br - ai * bi;
      vi -= ar * bi + ai * br;
    }
    const Lanes pr = mr[k * n + k], pi = mi[k * n + k];
    const Lanes den = pr * pr + pi * pi;
    xr[k] = (vr * pr + vi * pi) / den;
    xi[k] = (vi * pr - vr * pi) / den;
  }
  Lanes yr = zero + d, yi = zero;
  for (int j = 0; j < n; ++j) yr += c[j] * xr[j], yi += c[j] * xi[j];
  __builtin_memcpy(yr_out, &yr, sizeof yr);
  __builtin_memcpy(yi_out, &yi, sizeof yi);
}

}  // namespace

LoopResponse::LoopResponse(const StateSpace& sys, double Ts) : Ts_(Ts), d_(sys.D(0, 0)) {
  n_ = static_cast<int>(sys.A.rows());
  if (n_ == 0) return;
  if (n_ > kMaxStates) {
    dense_ = sys;
    return;
  }
  const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(sys.A);
  const Eigen::MatrixXd H = hd.matrixH();
  const Eigen::MatrixXd Q = hd.matrixQ();
  const Eigen::VectorXd b = Q.transpose() * sys.B.col(0);
  const Eigen::RowVectorXd c = sys.C.row(0) * Q;
  h_.resize(static_cast<std::size_t>(n_ * n_));
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j < n_; ++j) h_[static_cast<std::size_t>(i * n_ + j)] = H(i, j);
  b_.assign(b.data(), b.data() + n_);
  c_.assign(c.data(), c.data() + n_);
}

void LoopResponse::block(const double* f, int count, Complex* out) const {
  if (n_ == 0) {
    for (int l = 0; l < count; ++l) out[l] = d_;
    return;
  }
  if (dense_) {
    for (int l = 0; l < count; ++l) out[l] = frequency_response(*dense_, Ts_, f[l]);
    return;
  }
  double zr[W], zi[W], yr[W], yi[W];
  for (int l = 0; l < W; ++l) {
    const Complex z = std::polar(1.0, 2.0 * M_PI * f[l < count ? l : 0] * Ts_);
    zr[l] = z.real(), zi[l] = z.imag();
  }
  solve_lanes(n_, h_.data(), b_.data(), c_.data(), d_, zr, zi, yr, yi);
  for (int l = 0; l < count; ++l) out[l] = {yr[l], yi[l]};
}

void LoopResponse::evaluate(std::span<const double> f, std::span<Complex> out) const {
  if (f.size() != out.size()) throw std::logic_error("LoopResponse::evaluate: sizes differ");
  for (std::size_t i = 0; i < f.size(); i += W)
    block(f.data() + i, static_cast<int>(std::min<std::size_t>(W, f.size() - i)), out.data() + i);
}

LoopResponse::Complex LoopResponse::operator()(double f_hz) const {
  Complex y;
  block(&f_hz, 1, &y);
  return y;
}

}  // namespace fjtune::analysis
