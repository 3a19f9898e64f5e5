// Sizing the sliding-mode switching gain from the uncertainty set: see
// tuning/include/fjtune/tuning/design.hpp and docs/model.md.
#include "fjtune/tuning/design.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "fjtune/error.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune::tuning {

namespace {

// The Coulomb and Stribeck part of the friction error, truth/kappa - nominal (0 without them).
double coulomb_stribeck_excess(const PlantParams<double>& truth, const PlantParams<double>& nom, double kappa, double Omega) {
  if (truth.Tc == 0.0 && truth.Tst == 0.0 && nom.Tc == 0.0 && nom.Tst == 0.0) return 0.0;
  return coulomb_stribeck(truth, Omega) / kappa - coulomb_stribeck(nom, Omega);
}

// The load estimate and deflection flags of the sliding controllers the bound is for.
struct SlidingFlags {
  bool load_comp = true;
  bool deflection_comp = false;
};

SlidingFlags sliding_flags(const Scenario& s, ControllerKind controller) {
  if (controller == kind_of<SlidingMode>()) {
    const SlidingMode::Gains& g = s.gains_of<SlidingMode>();
    return {g.load_comp, g.deflection_comp};
  }
  if (controller == kind_of<IntegralSlidingMode>()) {
    const IntegralSlidingMode::Gains& g = s.gains_of<IntegralSlidingMode>();
    return {g.load_comp, g.deflection_comp};
  }
  if (controller == kind_of<SuperTwisting>())
    throw InputError("--design bound: the super-twisting law (sta) has no switching gain Ks to size: its alpha and beta "
                     "follow from a bound of the derivative of the matched uncertainty, which --design bound does not "
                     "compute; use --controller smc or ismc");
  throw InputError(fmt::format("--design bound: the {} controller has no switching gain Ks: the bound sizes the sliding "
                               "modes' Ks (--controller smc or ismc)",
                               display_name(controller)));
}

// The link driven by the motor's ideal motion (theta = theta_ref, Omega = Omega_ref):
// J1 w' = K (theta/N - q) + Ds (Omega/N - w) - m1 g l1 sin q - b1 w.
struct LinkState {
  double q = 0.0, w = 0.0;
};

LinkState link_rate(const LinkState& x, const MotorReference& r, const PlantParams<double>& p) {
  const double tau_s = p.K * (r.theta / p.N - x.q) + p.Ds * (r.Omega / p.N - x.w);
  return {x.w, (tau_s - p.m1 * kGravity * p.l1 * std::sin(x.q) - p.b1 * x.w) / p.J1};
}

// The link at rest with the motor held at theta: K (theta/N - q) = m1 g l1 sin q (Newton).
double link_equilibrium(double theta, const PlantParams<double>& p) {
  double q = theta / p.N;
  const double mgl = p.m1 * kGravity * p.l1;
  for (int i = 0; i < 50; ++i) {
    const double F = p.K * (theta / p.N - q) - mgl * std::sin(q);
    const double dF = -p.K - mgl * std::cos(q);
    const double step = F / dF;
    q -= step;
    if (std::abs(step) < 1e-15) break;
  }
  return q;
}

}  // namespace

std::vector<MatchedTerms> matched_uncertainty_along_reference(const Scenario& s, ControllerKind controller,
                                                              const PlantParams<double>& truth) {
  const SlidingFlags flags = sliding_flags(s, controller);
  const PlantParams<double>& nom = s.nominal[0];
  const Trajectory trajectory(s.trajectory);
  const auto reference = [&](double t) {
    const ReferenceSample r = trajectory.at(t);
    return motor_reference(r.q, r.w, r.a, nom, flags.deflection_comp);
  };
  const double Ts = s.simulation.Ts;
  const long n = s.sample_count();
  const double kappa = truth.Kt / nom.Kt;  // motor torque per unit of T*, with an ideal current loop
  const double N = nom.N;

  std::vector<MatchedTerms> out;
  out.reserve(static_cast<std::size_t>(n + 1));
  LinkState x{link_equilibrium(reference(0.0).theta, truth), 0.0};
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const MotorReference r = reference(t);
    const double tau_s = truth.K * (r.theta / N - x.q) + truth.Ds * (r.Omega / N - x.w);
    const double tauL = flags.load_comp ? nom.m1 * kGravity * nom.l1 * std::sin(r.theta / N) / (nom.eta * N) : 0.0;
    out.push_back({t, (truth.Jm / kappa - nom.Jm) * r.dOmega, (truth.f / kappa - nom.f) * r.Omega + coulomb_stribeck_excess(truth, nom, kappa, r.Omega),
                   tau_s / (truth.eta * N * kappa) - tauL});
    if (k == n) break;
    // RK4 over [t, t + Ts), the reference evaluated where each stage is.
    const MotorReference rm = reference(t + 0.5 * Ts), r1 = reference(t + Ts);
    const auto add = [](const LinkState& a, const LinkState& d, double h) { return LinkState{a.q + h * d.q, a.w + h * d.w}; };
    const LinkState k1 = link_rate(x, r, truth);
    const LinkState k2 = link_rate(add(x, k1, 0.5 * Ts), rm, truth);
    const LinkState k3 = link_rate(add(x, k2, 0.5 * Ts), rm, truth);
    const LinkState k4 = link_rate(add(x, k3, Ts), r1, truth);
    x.q += Ts / 6.0 * (k1.q + 2.0 * k2.q + 2.0 * k3.q + k4.q);
    x.w += Ts / 6.0 * (k1.w + 2.0 * k2.w + 2.0 * k3.w + k4.w);
  }
  return out;
}

UncertaintyBound matched_uncertainty_bound(const Config& config, ControllerKind controller) {
  const Scenario& s = config.scenario;
  if (s.joints != 1)
    throw InputError(fmt::format("--design bound is for a single joint: plant.joints = {} (the bound of an arm's coupled "
                                 "links is not derived)",
                                 s.joints));
  sliding_flags(s, controller);  // refuses a controller without a switching gain before any work
  UncertaintyBound b;
  b.controller = controller;
  b.margin = config.tuning.bound_margin;
  b.set = to_string(config.uncertainty.set);
  b.torque_limit = s.nominal[0].Kt * s.drive.Imax;
  const std::vector<Deltas> set = scenario_deltas(config.uncertainty, 1);
  b.scenarios = static_cast<long>(set.size());
  // The u_eq of the ideal motion (what the feedforward commands on it), for the torque check.
  const std::vector<MatchedTerms> nominal_terms = matched_uncertainty_along_reference(s, controller, s.nominal[0]);
  double peak_needed = 0.0;
  const Trajectory trajectory(s.trajectory);
  const SlidingFlags flags = sliding_flags(s, controller);
  const PlantParams<double>& nom = s.nominal[0];
  std::vector<double> u_eq(nominal_terms.size());
  for (std::size_t k = 0; k < nominal_terms.size(); ++k) {
    const ReferenceSample r = trajectory.at(nominal_terms[k].t);
    const MotorReference m = motor_reference(r.q, r.w, r.a, nom, flags.deflection_comp);
    const double tauL = flags.load_comp ? nom.m1 * kGravity * nom.l1 * std::sin(m.theta / nom.N) / (nom.eta * nom.N) : 0.0;
    u_eq[k] = nom.Jm * m.dOmega + motor_friction(nom, m.Omega) + tauL;
  }
  for (std::size_t i = 0; i < set.size(); ++i) {
    PerJoint<PlantParams<double>> plant = s.plant;
    perturb_plant(plant, s.nominal, 1, set[i]);
    const std::vector<MatchedTerms> terms = matched_uncertainty_along_reference(s, controller, plant[0]);
    for (std::size_t k = 0; k < terms.size(); ++k) {
      const double v = std::abs(terms[k].total());
      peak_needed = std::max(peak_needed, std::abs(u_eq[k] + terms[k].total()));
      if (v > b.bound) {  // strictly larger: ties go to the earlier scenario and time
        b.bound = v;
        b.at_time = terms[k].t;
        b.scenario = static_cast<long>(i);
        b.deltas = set[i];
        b.terms = terms[k];
      }
    }
  }
  b.Ks = b.margin * b.bound;
  b.peak_torque = peak_needed;
  return b;
}

Config with_designed_switching_gain(Config config, const UncertaintyBound& b) {
  if (!(b.Ks > 0))
    throw InputError(fmt::format("--design bound: the matched uncertainty is {} N·m on every scenario of [uncertainty] "
                                 "(nothing uncertain?): no Ks to size",
                                 b.bound));
  if (b.Ks > b.torque_limit)
    throw InputError(fmt::format("--design bound: tuning.bound_margin = {} sizes Ks = {:.4g} N·m, above the torque limit "
                                 "Kt_nom Imax = {:.4g} N·m: the switching term alone would saturate the drive (the "
                                 "limit, not Ks, would decide the sliding condition); use a margin of at most {:.4g}",
                                 b.margin, b.Ks, b.torque_limit, b.torque_limit / b.bound));
  const GainBounds& given = config.tuning.bounds[bound_index("Ks")];
  if (!given.is_default && (b.Ks < given.lo || b.Ks > given.hi))
    throw InputError(fmt::format("--design bound sizes Ks = {:.6g} N·m (tuning.bound_margin x the bound), outside "
                                 "tuning.bounds.Ks = [{:.6g}, {:.6g}] that the configuration gives: the design holds Ks "
                                 "at its size, so leave tuning.bounds.Ks unset or let it contain that value",
                                 b.Ks, given.lo, given.hi));
  for (const GainInfo& g : gains_of(b.controller))
    if (g.name == "Ks") {
      gain(config.scenario, g) = b.Ks;
      config.tuning.bounds[bound_index("Ks")] = {b.Ks, b.Ks, true};
      return config;
    }
  throw InputError(fmt::format("--design bound: {} has no gain Ks", display_name(b.controller)));
}

std::string bound_line(const UncertaintyBound& b) {
  std::string deltas;
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    if (b.deltas[i] != 0) deltas += fmt::format("{}{} {:+.3g}", deltas.empty() ? "" : ", ", kParamInfo[i].name, b.deltas[i]);
  std::string out = fmt::format(
      "matched uncertainty bound {:.4g} N·m at t = {:.4f} s on scenario {} of {} (uncertainty.set = {}): {}\n"
      "  inertia {:+.4g}, friction {:+.4g}, load {:+.4g} N·m;  Ks = {} × {:.4g} = {:.4g} N·m (held; the other gains searched)\n",
      b.bound, b.at_time, b.scenario, b.scenarios, b.set, deltas.empty() ? "the nominal plant" : deltas, b.terms.inertia,
      b.terms.friction, b.terms.load, b.margin, b.bound, b.Ks);
  if (b.margin < 1)
    out += fmt::format("  note: tuning.bound_margin = {} < 1: Ks is below the bound, so the sliding condition fails "
                       "where the matched uncertainty exceeds Ks (on scenario {} at least)\n",
                       b.margin, b.scenario);
  if (b.peak_torque + b.Ks > b.torque_limit)
    out += fmt::format("  note: the ideal motion needs up to |u_eq + delta| = {:.4g} N·m on some scenario ({:.4g} with Ks), "
                       "above the torque limit Kt_nom Imax = {:.4g} N·m: there the limit, not Ks, decides the sliding "
                       "condition\n",
                       b.peak_torque, b.peak_torque + b.Ks, b.torque_limit);
  return out;
}

}  // namespace fjtune::tuning
