#pragma once
// The frequency response of a SISO sampled loop, L(z) = C (zI - A)^-1 B + D on z = exp(j 2 pi f Ts),
// at many frequencies (docs/model.md section 10's margins and Ms). A is reduced once to upper Hessenberg
// form H = Q^T A Q (with Q^T B and C Q), so that each (z I - H) x = Q^T B is solved by Gaussian
// elimination with pivoting between adjacent rows: O(n^2) a frequency, no allocation, instead of a
// dense complex LU. The frequencies go kLanes at a time through one real-arithmetic kernel (the
// complex products written out, the pivot chosen by |.|^2, per lane), which the compiler
// vectorises across the lanes; a single frequency takes the same kernel, so that every value is
// the same bits however it was asked for. Internal to the analysis library.
#include <complex>
#include <optional>
#include <span>
#include <vector>

#include "fjtune/analysis.hpp"

namespace fjtune::analysis {

class LoopResponse {
 public:
  using Complex = std::complex<double>;
  static constexpr int kLanes = 8;
  // The kernel's work space is on the stack: up to kMaxStates states (a loop has 6 to 12 with ideal
  // sensors; a current-sensor delay of d samples adds d). A larger loop is evaluated by the dense
  // solve of frequency_response() instead, frequency by frequency.
  static constexpr int kMaxStates = 24;

  LoopResponse(const StateSpace& sys, double Ts);

  // L at each frequency of f (Hz) into out (the same size).
  void evaluate(std::span<const double> f, std::span<Complex> out) const;
  Complex operator()(double f_hz) const;

 private:
  void block(const double* f, int count, Complex* out) const;  // count <= kLanes

  double Ts_;
  double d_;
  int n_ = 0;
  std::vector<double> h_;  // H, row-major n x n
  std::vector<double> b_, c_;
  std::optional<StateSpace> dense_;  // more than kMaxStates states
};

}  // namespace fjtune::analysis
