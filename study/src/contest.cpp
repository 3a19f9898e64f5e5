// The study's contest (see fjtune/study/contest.hpp).
#include "fjtune/study/contest.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "fjtune/parallel.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune::study {
namespace {

// SplitMix64: a small generator whose output is the same on every platform (std::
// uniform_int_distribution's is not), so a bootstrap interval is reproducible anywhere.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in 0 … n-1 (the modulo's bias is n / 2^64: below 1e-15 for any draw count here).
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(next() % n); }
};

// The `level` percentile interval of the sorted resampled statistics.
Interval percentile_interval(double estimate, std::vector<double> stats, double level) {
  Interval out;
  out.estimate = estimate;
  std::erase_if(stats, [](double v) { return !std::isfinite(v); });
  if (stats.empty()) return out;
  std::sort(stats.begin(), stats.end());
  const double tail = 0.5 * (1.0 - level);
  const auto at = [&](double p) {  // linear interpolation between order statistics
    const double pos = p * static_cast<double>(stats.size() - 1);
    const std::size_t k = static_cast<std::size_t>(std::floor(pos));
    const double frac = pos - static_cast<double>(k);
    return k + 1 < stats.size() ? stats[k] + frac * (stats[k + 1] - stats[k]) : stats[k];
  };
  out.lo = at(tail);
  out.hi = at(1.0 - tail);
  return out;
}

double median_of(std::vector<double>& v) {  // reorders v
  if (v.empty()) return Interval::kNone;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid));
  return 0.5 * (lower + upper);
}

double mean_of(const std::vector<char>& v) {
  long n = 0;
  for (char c : v) n += c ? 1 : 0;
  return v.empty() ? Interval::kNone : static_cast<double>(n) / static_cast<double>(v.size());
}

}  // namespace

Interval bootstrap_probability(const std::vector<char>& met, int resamples, std::uint64_t seed, double level) {
  if (met.empty()) return {};
  SplitMix64 rng{seed};
  std::vector<double> stats(static_cast<std::size_t>(resamples));
  for (double& s : stats) {
    long n = 0;
    for (std::size_t k = 0; k < met.size(); ++k) n += met[rng.below(met.size())] ? 1 : 0;
    s = static_cast<double>(n) / static_cast<double>(met.size());
  }
  return percentile_interval(mean_of(met), std::move(stats), level);
}

Interval bootstrap_probability_difference(const std::vector<char>& a, const std::vector<char>& b, int resamples,
                                          std::uint64_t seed, double level) {
  if (a.empty() || a.size() != b.size()) return {};
  SplitMix64 rng{seed};
  std::vector<double> stats(static_cast<std::size_t>(resamples));
  for (double& s : stats) {
    long d = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
      const std::size_t i = rng.below(a.size());
      d += (a[i] ? 1 : 0) - (b[i] ? 1 : 0);
    }
    s = static_cast<double>(d) / static_cast<double>(a.size());
  }
  return percentile_interval(mean_of(a) - mean_of(b), std::move(stats), level);
}

Interval bootstrap_median_ratio(const std::vector<double>& a, const std::vector<double>& b, int resamples,
                                std::uint64_t seed, double level) {
  if (a.empty() || a.size() != b.size()) return {};
  std::vector<double> ra = a, rb = b;
  const double estimate = median_of(ra) / median_of(rb);
  SplitMix64 rng{seed};
  std::vector<double> stats(static_cast<std::size_t>(resamples));
  for (double& s : stats) {
    for (std::size_t k = 0; k < a.size(); ++k) {
      const std::size_t i = rng.below(a.size());
      ra[k] = a[i];
      rb[k] = b[i];
    }
    s = median_of(ra) / median_of(rb);
  }
  return percentile_interval(estimate, std::move(stats), level);
}

Demand reference_demand(const Scenario& scenario, const PlantParams<double>& p) {
  const Trajectory trajectory(scenario.trajectory);
  const double Ts = scenario.simulation.Ts;
  Demand d;
  for (long k = 0, n = scenario.sample_count(); k <= n; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const ReferenceSample r = trajectory.at(t);
    const double Omega = p.N * r.w, dOmega = p.N * r.a;
    const double link = p.J1 * r.a + p.b1 * r.w + gravity_torque(p, r.q);
    const double current = (p.Jm * dOmega + motor_friction(p, Omega) + link / (p.eta * p.N)) / p.Kt;
    const double voltage = p.R * current + p.KE * Omega;
    if (std::abs(current) > d.peak_current) d.peak_current = std::abs(current), d.current_at = t;
    if (std::abs(voltage) > d.peak_voltage) d.peak_voltage = std::abs(voltage), d.voltage_at = t;
  }
  return d;
}

bool within_limits(const Demand& d, const DriveLimits& limits) {
  return d.peak_current <= limits.Imax && d.peak_voltage <= limits.Vdc;
}

std::string design_name(DesignKind k, double Ms_bound, bool link_side) {
  switch (k) {
    case DesignKind::Paper: return link_side ? "defaults" : "paper";
    case DesignKind::Nominal: return "nominal";
    case DesignKind::SensitivityBound: return fmt::format("Ms<={:g}", Ms_bound);
    case DesignKind::Robust: return "robust";
    case DesignKind::Bound: return "bound";
    case DesignKind::Compensated: return "comp";
  }
  return "?";
}

bool ranked_on_motor(ControllerKind c) {
  return visit_controller(c, [](auto tag) { return kRankedOnMotor<typename decltype(tag)::type>; });
}

namespace {

bool has_linearisation(const Scenario& s, std::string* why_not) {
  return analysis::controller_linear_part(s, s.trajectory.final_angle(), why_not).has_value();
}

Entry tuned_entry(Entry e, const tuning::Problem& problem, const std::atomic<bool>* stop) {
  tuning::TuneResult r = tuning::tune(problem, stop);
  e.scenario = problem.scenario_with(r.gains);
  e.tuned = std::move(r);
  return e;
}

}  // namespace

namespace {

// Entry e's spec verdicts and costs on the trackable draws, in draw order (`link`: on the link).
std::vector<char> trackable_met(const Contest& k, std::size_t e, bool link) {
  std::vector<char> v;
  for (std::size_t i = 0; i < k.trackable.size(); ++i)
    if (k.trackable[i]) v.push_back(link ? k.link_met[e][i] : (k.outcomes[e][i].meets_spec() ? 1 : 0));
  return v;
}
std::vector<double> trackable_cost(const Contest& k, std::size_t e, bool link) {
  std::vector<double> v;
  for (std::size_t i = 0; i < k.trackable.size(); ++i)
    if (k.trackable[i]) v.push_back(link ? k.link_cost[e][i] : k.outcomes[e][i].cost);
  return v;
}

}  // namespace

std::string ineligible_because(const Contest& k, std::size_t e) {
  const Entry& x = k.entries[e];
  const ContestOptions& o = k.options;
  if (!x.available) return "not available";
  if (!x.loop.available) return "";  // no linear model: nothing to check (marked in the tables)
  if (!x.loop.stable) return "unstable at the hold";
  if (x.loop.has_frequency_response && x.loop.Ms > (1.0 + o.Ms_tolerance) * o.Ms_bound)
    return fmt::format("Ms {:.3g} > {:g}", x.loop.Ms, o.Ms_bound);
  const double p = k.standings.size() > e ? k.standings[e].p_stable : Interval::kNone;
  if (std::isfinite(p) && p < o.min_stable)
    return fmt::format("hold stable on {:.1f} % of its draws (< {:g} %)", 100 * p, 100 * o.min_stable);
  return "";
}

std::size_t best_of(const Contest& k, ControllerKind controller, const std::function<bool(std::size_t)>& keep, bool link) {
  const std::size_t E = k.entries.size();
  if (!link && !ranked_on_motor(controller)) return E;
  const auto p = [&](std::size_t e) { return link ? k.standings[e].p_spec_link.estimate : k.standings[e].p_spec.estimate; };
  const auto cost = [&](std::size_t e) { return link ? k.standings[e].median_link_cost : k.standings[e].median_cost; };
  std::size_t b = E;
  for (std::size_t e = 0; e < E; ++e) {
    const Entry& x = k.entries[e];
    if (!x.available || x.controller != controller || (!link && x.link_cost) || !ineligible_because(k, e).empty() ||
        (keep && !keep(e)))
      continue;
    if (b == E || p(e) > p(b) || (p(e) == p(b) && cost(e) < cost(b))) b = e;
  }
  return b;
}

Duel duel(const Contest& k, std::size_t a, std::size_t b, std::uint64_t seed, bool link) {
  Duel d;
  d.a = a;
  d.b = b;
  const int B = k.options.bootstrap_resamples;
  d.p_difference = bootstrap_probability_difference(trackable_met(k, a, link), trackable_met(k, b, link), B, seed, k.options.level);
  d.cost_ratio = bootstrap_median_ratio(trackable_cost(k, a, link), trackable_cost(k, b, link), B, seed, k.options.level);
  return d;
}

Contest run_contest(const Config& config, const ContestOptions& options,
                    const std::vector<std::pair<ControllerKind, tuning::TuneResult>>& tuned_nominal,
                    const BoundDesigner& bound_designer, const std::atomic<bool>* stop) {
  const auto stopped = [&] { return stop && stop->load(); };
  Contest out;
  out.options = options;

  Config robust_config = config;
  robust_config.uncertainty.set = ScenarioSet::Samples;
  robust_config.uncertainty.samples = options.tuning_draws;
  robust_config.uncertainty.aggregate = options.robust_aggregate;
  robust_config.tuning.starts = options.robust_starts;
  robust_config.tuning.global_evaluations = options.robust_global_evaluations;
  robust_config.tuning.local_evaluations = options.robust_local_evaluations;
  Config sensitivity_config = config;
  sensitivity_config.tuning.loop.Ms = options.Ms_bound;
  // The link-side laws' tuned designs and the compensated ones: the same searches on the link cost.
  const auto on_link = [](Config c) {
    c.tuning.weights = *TuningSpec::named_weights("link");
    return c;
  };
  const Config link_config = on_link(config), link_robust_config = on_link(robust_config),
               link_sensitivity_config = on_link(sensitivity_config);
  out.link_weights = link_config.tuning.weights;
  out.link_spec = config.robustness;
  out.link_spec.spec[metric_index("itae_theta")].reset();

  // Whether the sensitivity design's bound is the one every search already has (the default, Ms <= 2).
  const bool same_bound = config.tuning.loop.Ms == sensitivity_config.tuning.loop.Ms;
  const auto finish = [&](Entry e) {
    if (e.tuned && e.tuned->status == tuning::TuneStatus::Interrupted) out.interrupted = true;
    // The fine grid (analyze's): a coarse one misses the sharp peak of a nearly undamped crossover.
    if (e.available) e.loop = robustness::loop_margins({e.label, e.scenario}, Deltas{}, true);
    out.entries.push_back(std::move(e));
  };
  // 1. The designs, controller by controller in registry order; then the compensated designs (after
  // the others, so that adding them moved no earlier entry's index, nor its seeded intervals).
  for_each_controller([&]<class C>(std::type_identity<C>) {
    const ControllerKind c = kind_of<C>();
    constexpr bool link_side = kUsesLink<C>;
    for (DesignKind k : kDesignKinds) {
      Entry e;
      e.controller = c;
      e.design = k;
      e.label = display_name(c) + " " + design_name(k, options.Ms_bound, link_side);
      e.scenario = config.scenario;
      e.scenario.controller = c;
      e.link_cost = link_side && k != DesignKind::Paper;
      if (stopped()) {
        out.interrupted = true;
        return;
      }
      switch (k) {
        case DesignKind::Paper: break;
        case DesignKind::Nominal: {
          const auto it = std::find_if(tuned_nominal.begin(), tuned_nominal.end(), [&](const auto& p) { return p.first == c; });
          const tuning::Problem problem(link_side ? link_config : config, c, false);
          if (it != tuned_nominal.end() && !link_side) {
            e.scenario = problem.scenario_with(it->second.gains);
            e.tuned = it->second;
          } else {
            e = tuned_entry(std::move(e), problem, stop);
          }
          break;
        }
        case DesignKind::SensitivityBound:
          if (!has_linearisation(e.scenario, &e.why_not)) {
            e.available = false;
          } else if (same_bound && !out.entries.empty() && out.entries.back().design == DesignKind::Nominal &&
                     out.entries.back().controller == c && out.entries.back().tuned) {
            // The config's own tuning already bounds Ms by the same value: the nominal design's
            // search is this one (the same problem, the same seeded result), not run twice.
            e.scenario = out.entries.back().scenario;
            e.tuned = out.entries.back().tuned;
          } else {
            e = tuned_entry(std::move(e), tuning::Problem(link_side ? link_sensitivity_config : sensitivity_config, c, false), stop);
          }
          break;
        case DesignKind::Robust: {
          const tuning::Problem problem(link_side ? link_robust_config : robust_config, c, true);
          if (out.tuning_draws.empty()) out.tuning_draws = problem.scenarios();
          e = tuned_entry(std::move(e), problem, stop);
          break;
        }
        case DesignKind::Bound:
          // Only a law with a switching gain Ks has a bound to size (the PI, pdg and sfb have none).
          if (std::none_of(C::kGains.begin(), C::kGains.end(), [](const auto& g) { return g.name == "Ks"; }) &&
              c != kind_of<SuperTwisting>()) {
            e.available = false;
            e.why_not = fmt::format("the {} has no switching gain to size", display_name(c));
          } else if (!bound_designer) {
            e.available = false;
            e.why_not = "no bound designer";
          } else {
            Entry designed = bound_designer(config, c, stop);
            designed.controller = c;
            designed.design = k;
            designed.label = e.label;
            e = std::move(designed);
          }
          break;
        case DesignKind::Compensated: break;  // not in kDesignKinds
      }
      finish(std::move(e));
    }
  });
  for_each_controller([&]<class C>(std::type_identity<C>) {
    if constexpr (kHasDeflectionComp<C>) {
      if (stopped() || out.interrupted) {
        out.interrupted = true;
        return;
      }
      const ControllerKind c = kind_of<C>();
      Config comp = link_config;
      comp.scenario.controller = c;
      for (int j = 0; j < comp.scenario.joints; ++j) comp.scenario.template gains_of<C>(j).deflection_comp = true;
      Entry e;
      e.controller = c;
      e.design = DesignKind::Compensated;
      e.label = display_name(c) + " " + design_name(DesignKind::Compensated);
      e.scenario = comp.scenario;
      e.link_cost = true;
      if (!has_linearisation(e.scenario, &e.why_not)) {  // the STA
        e.why_not.clear();
        e.note = "no linear model, so no loop bound to hold: tuned for the nominal plant alone";
      }
      e = tuned_entry(std::move(e), tuning::Problem(comp, c, false), stop);
      finish(std::move(e));
    }
  });
  if (out.interrupted || stopped()) {
    out.interrupted = true;
    return out;
  }

  // 2. The held-out draws and what each plant asks of the drive.
  UncertaintySpec held_out = config.uncertainty;
  held_out.seed = config.uncertainty.seed + options.evaluation_seed_offset;
  out.evaluation_seed = held_out.seed;
  const long n = config.robustness.samples;
  out.evaluation_draws.resize(static_cast<std::size_t>(n));
  out.demand.resize(static_cast<std::size_t>(n));
  out.trackable.resize(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    out.evaluation_draws[u] = sample_deltas(held_out, i);
    PlantParams<double> truth = perturbed(config.scenario.nominal[0], out.evaluation_draws[u].joint[0]);
    truth.N = config.scenario.nominal[0].N;
    out.demand[u] = reference_demand(config.scenario, truth);
    out.trackable[u] = within_limits(out.demand[u], config.scenario.drive) ? 1 : 0;
    out.trackable_count += out.trackable[u];
  }

  // 3. Every available entry on every draw, in parallel; each result belongs to its index. The
  // held-out runs carry the disturbance (the config's, or the options' load step).
  const std::size_t E = out.entries.size();
  out.disturbance = config.scenario.disturbance.active() ? config.scenario.disturbance : options.hold_disturbance;
  std::vector<robustness::Candidate> scored(E);
  for (std::size_t e = 0; e < E; ++e) {
    scored[e] = {out.entries[e].label, out.entries[e].scenario};
    scored[e].scenario.disturbance = out.disturbance;
  }
  out.outcomes.assign(E, {});
  out.link_cost.assign(E, {});
  out.link_met.assign(E, {});
  for (std::size_t e = 0; e < E; ++e)
    if (out.entries[e].available) {
      out.outcomes[e].resize(static_cast<std::size_t>(n));
      out.link_cost[e].resize(static_cast<std::size_t>(n));
      out.link_met[e].resize(static_cast<std::size_t>(n));
    }
  const double t_end = config.scenario.simulation.t_end;
  parallel_for(static_cast<long>(E) * n, config.robustness.threads, [&](long job) {
    const std::size_t e = static_cast<std::size_t>(job / n), i = static_cast<std::size_t>(job % n);
    if (!out.entries[e].available || stopped()) return;
    SimResult r;
    const robustness::Outcome o = robustness::evaluate(scored[e], out.evaluation_draws[i], config, 0, &r);
    out.link_cost[e][i] = weighted_cost(r.metrics, r.status == RunStatus::Ok, r.t_stop, t_end, out.link_weights);
    out.link_met[e][i] = std::min(robustness::spec_margin(r.metrics, r.status, out.link_spec), o.stability) >= 0.0 ? 1 : 0;
    out.outcomes[e][i] = o;
  });
  if (stopped()) {
    out.interrupted = true;
    return out;
  }

  // 4. Standings over the trackable draws.
  out.standings.resize(E);
  const auto p95_of = [](std::vector<double> v) {
    if (v.empty()) return Interval::kNone;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1)];
  };
  for (std::size_t e = 0; e < E; ++e) {
    if (!out.entries[e].available) continue;
    std::vector<char> met, met_link;
    std::vector<double> cost, link_cost;
    Standing& s = out.standings[e];
    s.nominal = robustness::evaluate(scored[e], Deltas{}, config);
    std::vector<double> itae_q, max_e, tv, vibration, final_e;
    long diverged = 0, stable = 0;
    for (long i = 0; i < n; ++i) {
      const std::size_t u = static_cast<std::size_t>(i);
      const robustness::Outcome& o = out.outcomes[e][u];
      if (!out.trackable[u]) {
        s.met_on_untrackable += o.meets_spec() ? 1 : 0;
        continue;
      }
      met.push_back(o.meets_spec() ? 1 : 0);
      cost.push_back(o.cost);
      met_link.push_back(out.link_met[e][u]);
      link_cost.push_back(out.link_cost[e][u]);
      itae_q.push_back(o.metrics.itae_q);
      max_e.push_back(o.metrics.max_abs_e_q);
      tv.push_back(o.metrics.tv_voltage);
      vibration.push_back(o.metrics.residual_vibration);
      final_e.push_back(std::abs(o.metrics.final_e_q));
      diverged += o.status == RunStatus::Ok ? 0 : 1;
      stable += std::isinf(o.stability) ? 1 : 0;
    }
    s.p_spec = bootstrap_probability(met, options.bootstrap_resamples, options.bootstrap_seed + e, options.level);
    std::vector<double> sorted = cost;
    s.median_cost = median_of(sorted);
    s.p95_cost = p95_of(cost);
    s.median_itae_q = median_of(itae_q);
    s.median_max_abs_e_q = median_of(max_e);
    s.median_tv_voltage = median_of(tv);
    s.median_residual_vibration = median_of(vibration);
    s.diverged = met.empty() ? 0.0 : static_cast<double>(diverged) / static_cast<double>(met.size());
    if (out.entries[e].loop.available && config.robustness.stable && !met.empty())
      s.p_stable = static_cast<double>(stable) / static_cast<double>(met.size());
    // On the link; seeds apart from the motor's (bootstrap_seed + e), so the motor's are as before.
    s.p_spec_link = bootstrap_probability(met_link, options.bootstrap_resamples, options.bootstrap_seed + 50021 + e, options.level);
    sorted = link_cost;
    s.median_link_cost = median_of(sorted);
    s.p95_link_cost = p95_of(link_cost);
    s.median_abs_final_e_q = median_of(final_e);
  }

  // 5. The best design of each controller, and the duels.
  out.best.assign(kControllerCount, E);
  out.best_link.assign(kControllerCount, E);
  for (std::size_t c = 0; c < kControllerCount; ++c) {
    out.best[c] = best_of(out, ControllerKind{c});
    out.best_link[c] = best_of(out, ControllerKind{c}, nullptr, true);
  }
  const auto find = [&](ControllerKind c, DesignKind k) {
    for (std::size_t e = 0; e < E; ++e)
      if (out.entries[e].controller == c && out.entries[e].design == k && out.entries[e].available) return e;
    return E;
  };
  std::uint64_t duel_seed = options.bootstrap_seed + 7919;
  const auto add_duel = [&](std::size_t a, std::size_t b) {
    if (a == E || b == E) return;
    out.duels.push_back(duel(out, a, b, duel_seed++));
  };
  const ControllerKind pi = kind_of<CascadePi>();
  for (std::size_t e = 0; e < E; ++e) {
    const Entry& x = out.entries[e];
    if (x.controller == pi || !x.available || !ranked_on_motor(x.controller) || x.link_cost) continue;
    add_duel(e, find(pi, x.design == DesignKind::Bound ? DesignKind::Robust : x.design));
  }
  for (std::size_t c = 0; c < kControllerCount; ++c)
    if (c != pi.index) add_duel(out.best[c], out.best[pi.index]);
  // On the link: each controller's best against the PI's best, seeds of their own.
  for (std::size_t c = 0; c < kControllerCount; ++c)
    if (c != pi.index && out.best_link[c] != E && out.best_link[pi.index] != E)
      out.link_duels.push_back(duel(out, out.best_link[c], out.best_link[pi.index], options.bootstrap_seed + 15485863 + c, true));
  return out;
}

}  // namespace fjtune::study
