// The loop L(z) = -C(z) P(z) broken at T*, its crossings, margins, sensitivity peak, closed-loop
// eigenvalues, resonance and anti-resonance (docs/model.md section 10). See analysis.hpp.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "fjtune/analysis.hpp"
#include "fjtune/plant.hpp"

namespace fjtune::analysis {
namespace {

// L = -C P in series: states [x_P; x_C], input T*, output -T*_C.
StateSpace series_loop(const StateSpace& P, const StateSpace& C) {
  const Eigen::Index np = P.A.rows(), nc = C.A.rows();
  StateSpace L;
  L.A = Eigen::MatrixXd::Zero(np + nc, np + nc);
  L.A.topLeftCorner(np, np) = P.A;
  L.A.bottomLeftCorner(nc, np) = C.B * P.C;
  L.A.bottomRightCorner(nc, nc) = C.A;
  L.B = Eigen::MatrixXd::Zero(np + nc, 1);
  L.B.topRows(np) = P.B;
  L.C = Eigen::MatrixXd::Zero(1, np + nc);
  L.C.leftCols(np) = -C.D * P.C;
  L.C.rightCols(nc) = -C.C;
  L.D = -C.D * P.D;
  return L;
}

// L(z) at many frequencies: A reduced once to upper Hessenberg form H = Q^T A Q (with Q^T B and
// C Q), so that each (z I - H) x = Q^T B is solved by Gaussian elimination with pivoting between
// adjacent rows, O(n^2) and without allocation, instead of a dense LU per frequency.
class LoopResponse {
 public:
  LoopResponse(const StateSpace& sys, double Ts) : Ts_(Ts), d_(sys.D(0, 0)) {
    if (sys.A.rows() == 0) return;
    const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(sys.A);
    H_ = hd.matrixH();
    const Eigen::MatrixXd Q = hd.matrixQ();
    b_ = Q.transpose() * sys.B.col(0);
    c_ = sys.C.row(0) * Q;
  }

  std::complex<double> operator()(double f_hz) const {
    using Complex = std::complex<double>;
    const Eigen::Index n = H_.rows();
    if (n == 0) return d_;
    const Complex z = std::polar(1.0, 2.0 * M_PI * f_hz * Ts_);
    Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax> M(n, n);
    Eigen::Matrix<Complex, Eigen::Dynamic, 1, 0, kMax, 1> x(n);
    M = -H_.cast<Complex>();
    M.diagonal().array() += z;
    x = b_.cast<Complex>();
    for (Eigen::Index k = 0; k + 1 < n; ++k) {  // rows k and k+1 hold column k
      if (std::abs(M(k + 1, k)) > std::abs(M(k, k))) {
        M.row(k).tail(n - k).swap(M.row(k + 1).tail(n - k));
        std::swap(x(k), x(k + 1));
      }
      if (M(k + 1, k) == 0.0) continue;
      const Complex m = M(k + 1, k) / M(k, k);
      M.row(k + 1).tail(n - k - 1) -= m * M.row(k).tail(n - k - 1);
      x(k + 1) -= m * x(k);
    }
    for (Eigen::Index k = n - 1; k >= 0; --k) {
      Complex v = x(k);
      for (Eigen::Index j = k + 1; j < n; ++j) v -= M(k, j) * x(j);
      x(k) = v / M(k, k);
    }
    Complex y = d_;
    for (Eigen::Index j = 0; j < n; ++j) y += c_(j) * x(j);
    return y;
  }

 private:
  static constexpr int kMax = 24;  // states (the loop has 6 to 8); larger: Eigen allocates
  double Ts_;
  double d_;
  Eigen::MatrixXd H_;
  Eigen::VectorXd b_;
  Eigen::RowVectorXd c_;
};

// Closing u = -y: x+ = (A - B (1 + D)^-1 C) x.
Eigen::MatrixXd closed_loop_matrix(const StateSpace& L) {
  return L.A - L.B * (L.C / (1.0 + L.D(0, 0)));
}

// Frequencies (Hz, 0 < f < Nyquist) of the roots near the unit circle.
void circle_frequencies(const std::vector<std::complex<double>>& roots, double Ts, std::vector<double>& f) {
  const double nyquist = 0.5 / Ts;
  for (const std::complex<double>& r : roots) {
    const double fr = std::arg(r) / (2.0 * M_PI * Ts);
    if (std::abs(r) > 0.2 && std::abs(r) < 5.0 && fr > 0.0 && fr < nyquist) f.push_back(fr);
  }
}

// Frequencies (Hz, 0 < f < Nyquist) of the loop's poles and transmission zeros near the unit
// circle: the grid is refined around them, where an undamped mode turns the phase abruptly.
std::vector<double> critical_frequencies(const StateSpace& L, double Ts) {
  std::vector<std::complex<double>> roots;
  const Eigen::VectorXcd poles = L.A.eigenvalues();
  roots.insert(roots.end(), poles.data(), poles.data() + poles.size());
  const Eigen::Index n = L.A.rows();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + 1, n + 1), E = Eigen::MatrixXd::Zero(n + 1, n + 1);
  M << L.A, L.B, L.C, L.D;
  E.topLeftCorner(n, n).setIdentity();
  Eigen::GeneralizedEigenSolver<Eigen::MatrixXd> zeros(M, E, false);
  for (Eigen::Index i = 0; i < zeros.betas().size(); ++i) {
    const double beta = zeros.betas()(i);
    if (std::abs(beta) > 1e-12 * std::abs(zeros.alphas()(i))) roots.push_back(zeros.alphas()(i) / beta);
  }
  std::vector<double> f;
  circle_frequencies(roots, Ts, f);
  return f;
}

// The grid: n log-spaced frequencies, and `refine` geometric steps (1e-10 … 0.1 relative) either
// side of each critical frequency of the loop and of each closed-loop pole near the circle. The
// closed-loop poles are the poles of S = 1/(1 + L): a lightly damped one is a sharp peak of |S|,
// narrower than the log spacing, which only points next to its frequency can see.
std::vector<double> analysis_grid(const StateSpace& L, const Eigen::MatrixXd& closed_loop, double Ts, int n, int refine) {
  const double nyquist = 0.5 / Ts, f_min = 1e-3, f_max = nyquist * (1.0 - 1e-9);
  std::vector<double> f;
  for (int i = 0; i < n; ++i) f.push_back(f_min * std::pow(f_max / f_min, double(i) / (n - 1)));
  std::vector<double> centres = critical_frequencies(L, Ts);
  const Eigen::VectorXcd cl = closed_loop.eigenvalues();
  circle_frequencies(std::vector<std::complex<double>>(cl.data(), cl.data() + cl.size()), Ts, centres);
  for (double fc : centres)
    for (int k = 0; k <= refine; ++k) {
      const double r = std::pow(10.0, -10.0 + 9.0 * k / refine);
      for (double s : {-1.0, 1.0}) {
        const double fk = fc * (1.0 + s * r);
        if (fk > f_min && fk < f_max) f.push_back(fk);
      }
    }
  std::sort(f.begin(), f.end());
  f.erase(std::unique(f.begin(), f.end()), f.end());
  return f;
}

// The root of g on [a, b] (g(a), g(b) of opposite signs) by bisection.
template <class G>
std::pair<double, double> bisect(const G& g, double a, double b) {
  double ga = g(a);
  for (int i = 0; i < 200 && b - a > 1e-14 * b; ++i) {
    const double m = 0.5 * (a + b);
    const double gm = g(m);
    if ((gm > 0) == (ga > 0)) { a = m; ga = gm; } else { b = m; }
  }
  return {a, b};
}

void find_crossings(LoopAnalysis& a, const std::vector<double>& grid) {
  const LoopResponse L(a.loop, a.Ts);
  const auto log_gain = [&](double f) { return std::log(std::abs(L(f))); };
  const auto imag = [&](double f) { return L(f).imag(); };
  std::complex<double> prev = L(grid[0]);
  for (std::size_t i = 1; i < grid.size(); ++i) {
    const std::complex<double> cur = L(grid[i]);
    if ((std::abs(prev) > 1.0) != (std::abs(cur) > 1.0)) {
      const auto [lo, hi] = bisect(log_gain, grid[i - 1], grid[i]);
      const double f = 0.5 * (lo + hi);
      const std::complex<double> l = L(f);
      if (std::abs(std::log(std::abs(l))) < 1e-6) {
        const double phase = std::arg(l) * 180.0 / M_PI;
        a.gain_crossovers.push_back({f, phase, 180.0 - std::abs(phase)});
      }
    }
    if ((prev.imag() > 0.0) != (cur.imag() > 0.0)) {
      // A genuine crossing of the negative real axis is continuous; passing through a zero or a
      // pole on the circle flips the sign of the real part or the size of |L| instead.
      const auto [lo, hi] = bisect(imag, grid[i - 1], grid[i]);
      const std::complex<double> la = L(lo), lb = L(hi);
      const double ratio = std::abs(la) / std::abs(lb);
      if (la.real() < 0.0 && lb.real() < 0.0 && std::abs(ratio - 1.0) < 1e-3) {
        const double f = 0.5 * (lo + hi), m = std::abs(L(f));
        a.phase_crossovers.push_back({f, m, 1.0 / m});
      }
    }
    prev = cur;
  }
  for (const GainCrossover& c : a.gain_crossovers)
    if (!a.phase_margin_deg || c.phase_margin_deg < *a.phase_margin_deg) {
      a.phase_margin_deg = c.phase_margin_deg;
      a.crossover_hz = c.frequency_hz;
    }
  for (const PhaseCrossover& c : a.phase_crossovers) {
    if (c.margin > 1.0 && (!a.gain_margin || c.margin < *a.gain_margin)) {
      a.gain_margin = c.margin;
      a.phase_crossover_hz = c.frequency_hz;
    }
    if (c.margin < 1.0 && (!a.gain_margin_low || c.margin > *a.gain_margin_low)) {
      a.gain_margin_low = c.margin;
      a.gain_margin_low_hz = c.frequency_hz;
    }
  }
}

// The largest value of g on [lo, hi] by golden section, to `rel` relative in frequency, given a
// sample at `x0` inside (its value g0) no lower than either end; one evaluation a step.
template <class G>
std::pair<double, double> golden_maximum(const G& g, double lo, double hi, double x0, double g0, double rel) {
  const double r = 0.5 * (3.0 - std::sqrt(5.0));  // 0.382
  double best_x = x0, best = g0;
  // Start from a golden point of [lo, hi] (x0 may sit anywhere in it).
  double x1 = lo + r * (hi - lo), x2 = hi - r * (hi - lo);
  double g1 = g(x1), g2 = g(x2);
  for (int i = 0; i < 200 && hi - lo > rel * hi; ++i) {
    if (g1 >= g2) {
      if (g1 > best) best = g1, best_x = x1;
      hi = x2, x2 = x1, g2 = g1;
      x1 = lo + r * (hi - lo), g1 = g(x1);
    } else {
      if (g2 > best) best = g2, best_x = x2;
      lo = x1, x1 = x2, g1 = g2;
      x2 = hi - r * (hi - lo), g2 = g(x2);
    }
  }
  if (g1 > best) best = g1, best_x = x1;
  if (g2 > best) best = g2, best_x = x2;
  return {best_x, best};
}

// Ms = max |1/(1 + L)|: the grid's samples, then a golden-section search (to 1e-9 relative in
// frequency) in the bracket of every local maximum of the samples that could be the peak: those
// at least kCandidate times the largest sample. The grid is dense about every closed-loop pole
// near the circle (analysis_grid), so a sharp peak has a sample within 1e-10 relative of the
// pole's frequency and a hump that the grid sees at less than half the largest sample cannot be
// the peak; the smaller bumps are left alone (the Monte Carlo runs this for every draw).
void sensitivity_peak(LoopAnalysis& a, const std::vector<double>& grid) {
  constexpr double kCandidate = 0.5, kRelative = 1e-9;
  const LoopResponse L(a.loop, a.Ts);
  const auto S = [&](double f) { return 1.0 / std::abs(1.0 + L(f)); };
  const std::size_t n = grid.size();
  std::vector<double> s(n);
  for (std::size_t i = 0; i < n; ++i) s[i] = S(grid[i]);
  const std::size_t top = static_cast<std::size_t>(std::max_element(s.begin(), s.end()) - s.begin());
  a.Ms = s[top];
  a.Ms_hz = grid[top];
  if (!std::isfinite(a.Ms)) return;
  for (std::size_t i = 0; i < n; ++i) {
    // A strict rise into i and no rise out of it (a plateau counts once); the ends, one-sided.
    const bool rises_in = i == 0 || s[i] > s[i - 1], falls_out = i + 1 == n || s[i] >= s[i + 1];
    if (!rises_in || !falls_out || s[i] < kCandidate * s[top]) continue;
    const double lo = grid[i > 0 ? i - 1 : 0], hi = grid[std::min(i + 1, n - 1)];
    const auto [f, value] = golden_maximum(S, lo, hi, grid[i], s[i], kRelative);
    if (value > a.Ms) a.Ms = value, a.Ms_hz = f;
  }
}

void eigen_analysis(LoopAnalysis& a, const PlantParams<double>& plant) {
  const Eigen::VectorXcd eig = a.closed_loop.eigenvalues();
  a.spectral_radius = eig.cwiseAbs().maxCoeff();
  a.stable = a.spectral_radius < 1.0;
  a.slowest_time_constant = -a.Ts / std::log(a.spectral_radius);

  const ContinuousPlant lin = linearise_plant(plant, a.q_hold);
  const Eigen::VectorXcd mech = Eigen::Matrix4d(lin.A.topLeftCorner(4, 4)).eigenvalues();
  a.resonance_hz = mech.imag().maxCoeff() / (2.0 * M_PI);
  const double d = (plant.Ds + plant.b1) / (2.0 * plant.J1);
  const double w2 = (plant.K + plant.m1 * kGravity * plant.l1 * std::cos(a.q_hold)) / plant.J1 - d * d;
  a.antiresonance_hz = w2 > 0.0 ? std::sqrt(w2) / (2.0 * M_PI) : 0.0;
}

}  // namespace

std::complex<double> frequency_response(const StateSpace& sys, double Ts, double f_hz) {
  const std::complex<double> z = std::polar(1.0, 2.0 * M_PI * f_hz * Ts);
  const Eigen::Index n = sys.A.rows();
  std::complex<double> d = sys.D(0, 0);
  if (n == 0) return d;
  Eigen::MatrixXcd M = -sys.A.cast<std::complex<double>>();
  M.diagonal().array() += z;
  const Eigen::VectorXcd x = M.partialPivLu().solve(sys.B.col(0).cast<std::complex<double>>());
  return (sys.C.row(0).cast<std::complex<double>>() * x)(0) + d;
}

LoopAnalysis analyze_loop(const Scenario& sc, const AnalysisOptions& options) {
  LoopAnalysis a;
  a.Ts = sc.simulation.Ts;
  a.q_hold = options.q_hold.value_or(sc.trajectory.final_angle());
  std::optional<StateSpace> C = controller_linear_part(sc, a.q_hold, &a.why_not);
  if (!C) return a;
  a.available = true;
  a.controller = *C;
  const bool link = visit_controller(sc.controller, [](auto tag) { return kUsesLink<typename decltype(tag)::type>; });
  a.plant = torque_to_measurement(sc.plant[0], sc.nominal[0], sc.current_loop, a.Ts, a.q_hold, link);
  a.loop = series_loop(a.plant, a.controller);
  a.closed_loop = closed_loop_matrix(a.loop);
  eigen_analysis(a, sc.plant[0]);
  if (options.frequency_response) {
    const std::vector<double> grid = analysis_grid(a.loop, a.closed_loop, a.Ts, std::max(options.grid_points, 100), std::max(options.refine_points, 4));
    find_crossings(a, grid);
    sensitivity_peak(a, grid);
    a.has_frequency_response = true;
  }
  return a;
}

Margins margins_of(const LoopAnalysis& a) {
  Margins m;
  m.available = a.available;
  m.why_not = a.why_not;
  if (!a.available) return m;
  m.stable = a.stable;
  m.spectral_radius = a.spectral_radius;
  m.slowest_time_constant = a.slowest_time_constant;
  m.has_frequency_response = a.has_frequency_response;
  m.phase_margin_deg = a.phase_margin_deg;
  m.crossover_hz = a.crossover_hz;
  m.gain_margin = a.gain_margin;
  m.phase_crossover_hz = a.phase_crossover_hz;
  m.gain_margin_low = a.gain_margin_low;
  m.Ms = a.Ms;
  return m;
}

std::vector<BodePoint> bode(const LoopAnalysis& a, int points, double f_min) {
  std::vector<BodePoint> out;
  if (!a.available || points < 2) return out;
  const double f_max = 0.5 / a.Ts * (1.0 - 1e-6);
  std::vector<double> grid;
  for (int i = 0; i < points; ++i) grid.push_back(f_min * std::pow(f_max / f_min, double(i) / (points - 1)));
  // Denser around the lightly damped poles and zeros, where the curves turn fast.
  for (double fc : critical_frequencies(a.loop, a.Ts))
    for (int k = 0; k <= 40; ++k)
      for (double sgn : {-1.0, 1.0}) {
        const double f = fc * (1.0 + sgn * std::pow(10.0, -5.0 + 4.0 * k / 40.0));
        if (f > f_min && f < f_max) grid.push_back(f);
      }
  std::sort(grid.begin(), grid.end());
  for (double f : grid) {
    const std::complex<double> L = frequency_response(a.loop, a.Ts, f);
    out.push_back({f, L, 1.0 / (1.0 + L), L / (1.0 + L)});
  }
  return out;
}

std::string summary_line(const LoopAnalysis& a) {
  if (!a.available) return "no linearisation: " + a.why_not;
  std::string s = a.stable ? fmt::format("stable (slowest mode {:.3g} s)", a.slowest_time_constant)
                           : fmt::format("UNSTABLE (slowest mode {:.3g} s, growing)", a.slowest_time_constant);
  s += a.phase_margin_deg ? fmt::format(", phase margin {:.2f} deg at {:.2f} Hz", *a.phase_margin_deg, *a.crossover_hz)
                          : ", no gain crossover";
  s += a.gain_margin ? fmt::format(", gain margin {:.4g} ({:.1f} dB) at {:.1f} Hz", *a.gain_margin,
                                   20.0 * std::log10(*a.gain_margin), *a.phase_crossover_hz)
                     : ", no gain margin above 1";
  s += fmt::format(", Ms {:.3g}", a.Ms);
  return s;
}

}  // namespace fjtune::analysis
