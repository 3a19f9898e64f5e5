// The loop L(z) = -C(z) P(z) broken at T*, its crossings, margins, sensitivity peak, closed-loop
// eigenvalues, resonance and anti-resonance (docs/model.md section 10). See analysis.hpp.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "fjtune/analysis.hpp"
#include "fjtune/error.hpp"
#include "fjtune/plant.hpp"
#include "loop_response.hpp"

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
std::vector<double> analysis_grid(const StateSpace& L, const Eigen::VectorXcd& cl, double Ts, int n, int refine) {
  const double nyquist = 0.5 / Ts, f_min = 1e-3, f_max = nyquist * (1.0 - 1e-9);
  std::vector<double> f;
  for (int i = 0; i < n; ++i) f.push_back(f_min * std::pow(f_max / f_min, double(i) / (n - 1)));
  std::vector<double> centres = critical_frequencies(L, Ts);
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

// Searches by multisection: each step evaluates L at the kLanes points that cut the bracket into
// kLanes + 1 equal parts, in one pass of the lanes kernel (as dear as a single point), so that a
// bracket shrinks 9-fold a step where bisection shrinks it 2-fold.
constexpr int kLanes = LoopResponse::kLanes;

// The points a + (b - a) k / (kLanes + 1), k = 1 … kLanes, and L there (g of it in gv).
template <class G>
void section(const LoopResponse& L, const G& g, double a, double b, double* x, double* gv) {
  std::complex<double> v[kLanes];
  for (int k = 0; k < kLanes; ++k) x[k] = a + (b - a) * (k + 1) / (kLanes + 1);
  L.evaluate(std::span<const double>(x, kLanes), std::span<std::complex<double>>(v, kLanes));
  for (int k = 0; k < kLanes; ++k) gv[k] = g(v[k]);
}

// A root of g(L(f)) on [a, b] (g of opposite signs at the ends): the bracket, to 1e-14 relative.
template <class G>
std::pair<double, double> bracket_root(const LoopResponse& L, const G& g, double a, double b, double ga) {
  for (int i = 0; i < 40 && b - a > 1e-14 * b; ++i) {
    double x[kLanes], gx[kLanes];
    section(L, g, a, b, x, gx);
    int k = 0;  // the first part [x_k-1, x_k] whose end differs in sign from a's side
    while (k < kLanes && (gx[k] > 0) == (ga > 0)) ++k;
    const double lo = k == 0 ? a : x[k - 1], hi = k == kLanes ? b : x[k];
    if (k > 0) ga = gx[k - 1];
    if (!(lo > a || hi < b)) break;  // no progress in floating point
    a = lo, b = hi;
  }
  return {a, b};
}

void find_crossings(LoopAnalysis& a, const LoopResponse& L, const std::vector<double>& grid,
                    const std::vector<std::complex<double>>& values) {
  const auto log_gain = [](std::complex<double> l) { return std::log(std::abs(l)); };
  const auto imag = [](std::complex<double> l) { return l.imag(); };
  std::complex<double> prev = values[0];
  for (std::size_t i = 1; i < grid.size(); ++i) {
    const std::complex<double> cur = values[i];
    if ((std::norm(prev) > 1.0) != (std::norm(cur) > 1.0)) {
      const auto [lo, hi] = bracket_root(L, log_gain, grid[i - 1], grid[i], log_gain(prev));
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
      const auto [lo, hi] = bracket_root(L, imag, grid[i - 1], grid[i], imag(prev));
      const double ends[3] = {lo, hi, 0.5 * (lo + hi)};
      std::complex<double> at[3];
      L.evaluate(ends, at);
      const std::complex<double> la = at[0], lb = at[1];
      const double ratio = std::abs(la) / std::abs(lb);
      if (la.real() < 0.0 && lb.real() < 0.0 && std::abs(ratio - 1.0) < 1e-3) {
        const double f = ends[2], m = std::abs(at[2]);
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

// The largest value of g(L(f)) on [lo, hi], to `rel` relative in frequency, given a sample at x0
// inside (its value g0) no lower than either end: each step samples the bracket at kLanes interior
// points and keeps the two parts either side of the largest sample seen.
template <class G>
std::pair<double, double> bracket_maximum(const LoopResponse& L, const G& g, double lo, double hi, double x0, double g0,
                                          double rel) {
  double best_x = x0, best = g0;
  for (int i = 0; i < 60 && hi - lo > rel * hi; ++i) {
    double x[kLanes], gx[kLanes];
    section(L, g, lo, hi, x, gx);
    int top = -1;
    for (int k = 0; k < kLanes; ++k)
      if (gx[k] > best) best = gx[k], best_x = x[k], top = k;
    // The best sample (a new one, or the earlier best, which lies in the bracket) and its neighbours.
    double new_lo = lo, new_hi = hi;
    if (top >= 0) {
      new_lo = top == 0 ? lo : x[top - 1];
      new_hi = top == kLanes - 1 ? hi : x[top + 1];
    } else {
      for (int k = 0; k < kLanes; ++k) {
        if (x[k] < best_x) new_lo = x[k];
        if (x[k] > best_x && new_hi == hi) new_hi = x[k];
      }
    }
    if (!(new_lo > lo || new_hi < hi)) break;  // no progress in floating point
    lo = new_lo, hi = new_hi;
  }
  return {best_x, best};
}

// Ms = max |1/(1 + L)|: the grid's samples, then a golden-section search (to 1e-9 relative in
// frequency) in the bracket of every local maximum of the samples that could be the peak: those
// at least kCandidate times the largest sample. The grid is dense about every closed-loop pole
// near the circle (analysis_grid), so a sharp peak has a sample within 1e-10 relative of the
// pole's frequency and a hump that the grid sees at less than half the largest sample cannot be
// the peak; the smaller bumps are left alone (the Monte Carlo runs this for every draw).
void sensitivity_peak(LoopAnalysis& a, const LoopResponse& L, const std::vector<double>& grid,
                      const std::vector<std::complex<double>>& values) {
  constexpr double kCandidate = 0.5, kRelative = 1e-9;
  const auto S = [](std::complex<double> l) { return 1.0 / std::sqrt(std::norm(1.0 + l)); };
  const std::size_t n = grid.size();
  std::vector<double> s(n);
  for (std::size_t i = 0; i < n; ++i) s[i] = S(values[i]);
  const std::size_t top = static_cast<std::size_t>(std::max_element(s.begin(), s.end()) - s.begin());
  a.Ms = s[top];
  a.Ms_hz = grid[top];
  if (!std::isfinite(a.Ms)) return;
  for (std::size_t i = 0; i < n; ++i) {
    // A strict rise into i and no rise out of it (a plateau counts once); the ends, one-sided.
    const bool rises_in = i == 0 || s[i] > s[i - 1], falls_out = i + 1 == n || s[i] >= s[i + 1];
    if (!rises_in || !falls_out || s[i] < kCandidate * s[top]) continue;
    const double lo = grid[i > 0 ? i - 1 : 0], hi = grid[std::min(i + 1, n - 1)];
    const auto [f, value] = bracket_maximum(L, S, lo, hi, grid[i], s[i], kRelative);
    if (value > a.Ms) a.Ms = value, a.Ms_hz = f;
  }
}

// The closed loop's eigenvalues (returned: the grid is refined about those near the circle).
Eigen::VectorXcd eigen_analysis(LoopAnalysis& a, const PlantParams<double>& plant) {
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
  return eig;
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
  // The three-phase drive is analysed as its DC-equivalent (docs/model.md 11.8): commutation, the
  // inverter and a hysteresis comparator have no linearisation.
  const PlantParams<double> truth = sc.bldc.enabled ? dc_equivalent(sc.bldc, sc.plant[0]) : sc.plant[0];
  a.plant = torque_to_measurement(truth, sc.nominal[0], sc.current_loop, a.Ts, a.q_hold, link, sc.sensors);
  a.loop = series_loop(a.plant, a.controller);
  a.closed_loop = closed_loop_matrix(a.loop);
  const Eigen::VectorXcd closed_loop_poles = eigen_analysis(a, truth);
  if (options.frequency_response) {
    const std::vector<double> grid = analysis_grid(a.loop, closed_loop_poles, a.Ts, std::max(options.grid_points, 100), std::max(options.refine_points, 4));
    // L on the grid once; the crossings and the peak read it and refine with further evaluations.
    const LoopResponse L(a.loop, a.Ts);
    std::vector<std::complex<double>> values(grid.size());
    L.evaluate(grid, values);
    find_crossings(a, L, grid, values);
    sensitivity_peak(a, L, grid, values);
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
  if (!a.stable) s += kUnstableCrossings;
  return s;
}

void check_hold_angle(double q, const std::string& what) {
  if (!std::isfinite(q) || std::abs(q) > 2.0 * M_PI)
    throw InputError(fmt::format("{}: the link angle of the hold must be finite and within one turn either way, |q| <= 2 pi "
                                 "= 6.283 rad (q and q + 2 pi k are the same hold); got {:g}",
                                 what, q));
}

}  // namespace fjtune::analysis
