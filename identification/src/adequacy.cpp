// The verdict on the model: noise floors from the raw log, the whiteness of the residuals, and
// the rule that joins them (see include/fjtune/identification/identify.hpp and docs/model.md,
// "Is the model adequate?"). No Ceres here.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "fjtune/identification/identify.hpp"

namespace fjtune::identification {
namespace {

// 1.4826 × the median absolute deviation from the median (the standard deviation for normal data).
double mad(std::vector<double> d) {
  if (d.empty()) return 0.0;
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  const double median = *mid;
  for (double& v : d) v = std::abs(v - median);
  std::nth_element(d.begin(), mid, d.end());
  return 1.4826 * *mid;
}

// The regularised lower incomplete gamma function P(a, x) (series below a + 1, continued
// fraction above; Numerical Recipes 6.2).
double gamma_p(double a, double x) {
  if (x <= 0) return 0.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < 1e-16 * std::abs(sum)) break;
    }
    return sum * std::exp(log_prefix);
  }
  const double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return 1.0 - std::exp(log_prefix) * h;
}

}  // namespace

double chi_square_quantile(double p, int dof) {
  if (!(p > 0 && p < 1) || dof < 1) return std::numeric_limits<double>::quiet_NaN();
  const double a = 0.5 * dof;
  double lo = 0.0, hi = std::max(1.0, 2.0 * dof);
  while (gamma_p(a, 0.5 * hi) < p) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (gamma_p(a, 0.5 * mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

NoiseFloor noise_floor(const std::vector<double>& y) {
  const std::size_t n = y.size();
  if (n < 4) return {0.0, "too few samples"};
  std::vector<double> d2;
  d2.reserve(n - 2);
  for (std::size_t k = 1; k + 1 < n; ++k) d2.push_back(y[k + 1] - 2 * y[k] + y[k - 1]);
  // The lattice of an encoder: the smallest change, and whether (nearly) every change is a whole
  // number of it (to 1 % of a step: the printed digits of another tool's log round them).
  double step = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < n; ++k) {
    const double change = std::abs(y[k] - y[k - 1]);
    if (change > 0) step = std::min(step, change);
  }
  if (!std::isfinite(step)) return {0.0, "constant signal"};
  // A log printed to a few significant digits rounds every sample (1e-6 rad at 116 rad with 9
  // digits), so the smallest change misses the step by up to twice that, and a change of n steps
  // would miss the lattice by n times as much: the lattice is tested against the step refined by
  // least squares over the changes of one to three steps (|change| = units x step), and a change
  // is on it when it is within 1 % of a step of a whole number of steps.
  double fit_num = 0, fit_den = 0;
  for (std::size_t k = 1; k < n; ++k) {
    const double change = std::abs(y[k] - y[k - 1]), units = std::round(change / step);
    if (units >= 1 && units <= 3 && std::abs(change / step - units) <= 0.1) fit_num += change * units, fit_den += units * units;
  }
  const double lattice = fit_den > 0 ? fit_num / fit_den : step;
  std::size_t changes = 0, on_lattice = 0;
  for (std::size_t k = 1; k < n; ++k) {
    const double change = std::abs(y[k] - y[k - 1]);
    if (change == 0) continue;
    ++changes;
    if (std::abs(change - std::round(change / lattice) * lattice) <= 0.01 * lattice) ++on_lattice;
  }
  if (changes > 0 && static_cast<double>(on_lattice) >= 0.99 * static_cast<double>(changes)) {
    // On a lattice the rounding error is at least uniform over a step, step / sqrt(12); when the
    // samples scatter over several steps (noise before the quantiser), the mean square of the
    // second differences / 6 says more (the median of few integer levels would not).
    double sum = 0;
    for (double v : d2) sum += v * v;
    const double rounding = step / std::sqrt(12.0), spread = std::sqrt(sum / static_cast<double>(d2.size()) / 6.0);
    if (spread > rounding)
      return {spread, fmt::format("quantised (step {:.4g}): root mean square of the second differences / sqrt(6)", step)};
    return {rounding, fmt::format("quantised: step {:.4g} / sqrt(12)", step)};
  }
  return {mad(d2) / std::sqrt(6.0), "1.4826 MAD of the second differences / sqrt(6)"};
}

Whiteness whiteness(const std::vector<double>& r, int lags, double significance) {
  Whiteness w;
  const std::size_t n = r.size();
  const int m = std::max(1, std::min(lags, static_cast<int>(n) / 4));
  w.threshold = chi_square_quantile(1.0 - significance, m);
  if (n < 8) return w;
  const double mean = std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(n);
  double den = 0;
  for (double v : r) den += (v - mean) * (v - mean);
  w.autocorrelation.assign(static_cast<std::size_t>(m), 0.0);
  if (!(den > 0)) return w;  // a constant residual: nothing correlated to test
  const double nn = static_cast<double>(n);
  for (int k = 1; k <= m; ++k) {
    double num = 0;
    for (std::size_t i = static_cast<std::size_t>(k); i < n; ++i) num += (r[i] - mean) * (r[i - static_cast<std::size_t>(k)] - mean);
    const double rho = num / den;
    w.autocorrelation[static_cast<std::size_t>(k - 1)] = rho;
    w.ljung_box += rho * rho / (nn - k);
  }
  w.ljung_box *= nn * (nn + 2);
  w.white = w.ljung_box <= w.threshold;
  return w;
}

ChannelAdequacy assess_channel(const NoiseFloor& floor, const std::vector<double>& residuals, const AdequacyRule& rule) {
  ChannelAdequacy a;
  a.noise_floor = floor;
  double s = 0;
  for (double v : residuals) s += v * v;
  const double rms = std::sqrt(s / static_cast<double>(std::max<std::size_t>(1, residuals.size())));
  // A floor of exactly 0 (a noiseless, constant channel): any residual is above it.
  a.floor_ratio = floor.value > 0 ? rms / floor.value : rms > 0 ? std::numeric_limits<double>::infinity() : 0.0;
  a.unexplained_fraction = rms > 0 ? std::max(0.0, 1.0 - (floor.value * floor.value) / (rms * rms)) : 0.0;
  a.whiteness = whiteness(residuals, rule.lags, rule.significance);
  a.adequate = !(a.floor_ratio > rule.max_floor_ratio && !a.whiteness.white);
  return a;
}

void judge_model(IdentifyResult& result, double Ts) {
  const AdequacyRule& rule = result.adequacy_rule;
  result.inadequacy.clear();
  bool current = false, mechanical = false, link = false;
  for (const ChannelFit& c : result.fit) {
    const ChannelAdequacy& a = c.adequacy;
    if (a.adequate) continue;
    const double rho1 = a.whiteness.autocorrelation.empty() ? 0.0 : a.whiteness.autocorrelation.front();
    result.inadequacy.push_back(fmt::format(
        "channel {}: the residual RMS {:.4g} is {:.3g} times its noise floor {:.4g} ({}, from the raw log before the "
        "fit), more than {:g}: {:.0f} % of the residual variance is not noise; and the residuals are not white "
        "(Ljung-Box Q = {:.4g} over {} lags, above {:.4g} at {:g} % significance; lag-1 autocorrelation {:.3f})",
        c.log_label.empty() ? c.name : c.name + " of " + c.log_label, c.rms, a.floor_ratio, a.noise_floor.value, a.noise_floor.method, rule.max_floor_ratio,
        100 * a.unexplained_fraction, a.whiteness.ljung_box, a.whiteness.autocorrelation.size(), a.whiteness.threshold,
        100 * rule.significance, rho1));
    const std::string base = c.name.substr(0, c.name.find('_'));
    (base == "I" ? current : base == "q" ? link : mechanical) = true;
  }
  result.adequate = result.inadequacy.empty();
  result.standard_errors_honest = result.adequate;
  if (result.adequate) return;
  if (current)
    result.inadequacy.push_back(
        "try: the current sensor's terms (--free ...,current_offset,current_gain,current_delay: an offset, a gain "
        "error, a delay in samples); free Kt (--free ...,Kt) if the torque constant may differ from KE");
  if (mechanical)
    result.inadequacy.push_back(
        "try: Coulomb and Stribeck friction (--free ...,Tc,Tst: a constant torque opposing the motion shows as residuals "
        "that change sign with Omega); check that Omega is the motor speed itself (a filtered or differenced speed lags it)");
  if (link)
    result.inadequacy.push_back(
        "try: free the link's terms (--free ...,J1,Ds,b1,eta: the link's inertia, the joint's damping, the link's "
        "viscous friction, the gear efficiency; K and m1 where they are not free yet) and check the link encoder's "
        "zero and counts");
  result.inadequacy.push_back(fmt::format(
      "try: log at the control rate (the log's step is {:.6g} s: a log that keeps every n-th row of a faster loop "
      "does not hold V between its rows); check the time column and that V is the voltage applied from each row to the next",
      Ts));
  result.warnings.push_back(
      "the model does not explain the log (adequate: false): the standard errors assume it does and are not honest");
}

}  // namespace fjtune::identification
