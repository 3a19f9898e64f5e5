// fjtune study (see fjtune/study/study.hpp): the six parts, their files and report.md.
#include "fjtune/study/study.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <regex>
#include <limits>
#include <sstream>

#include "fjtune/analysis.hpp"
#include "fjtune/arm_toml.hpp"
#include "fjtune/experiment_toml.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/html.hpp"
#include "fjtune/report/identify.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/report/robustness.hpp"
#include "fjtune/report/tune.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/study/comparison.hpp"
#include "fjtune/study/contest.hpp"
#include "fjtune/trajectory.hpp"
#include "fjtune/tuning/design.hpp"
#include "fjtune/tuning/tuner.hpp"
#include "fjtune/version.hpp"

namespace fjtune::study {
namespace {

// Motor-side tracking error referred to the link, |theta_ref - theta| / N, at the last sample.
double final_motor_error(const SimResult& r, double N) {
  return r.log.empty() ? 0.0 : std::abs(r.log.back().theta_ref - r.log.back().theta) / N;
}

std::string claim_text(const SimResult& pi_run, const SimResult& smc_run, double N, double deflection) {
  const Metrics& pi = pi_run.metrics;
  const Metrics& smc = smc_run.metrics;
  const double pi_final_motor = final_motor_error(pi_run, N), smc_final_motor = final_motor_error(smc_run, N);
  const bool holds = smc.itae_theta < pi.itae_theta;
  const bool pi_settles_closer = pi_final_motor < smc_final_motor;
  return fmt::format(
      "The paper claims that the SMC reaches its target more precisely than the PI. On the motor "
      "side, which both controllers regulate, this {} for the tracking during the move: the ITAE "
      "of the motor error (referred to the link) is {:.4g} rad·s² for SMC against {:.4g} for PI "
      "({:.1f}× {}). At t_end the motor error is {:.3g} rad for SMC against {:.3g} rad for PI{}. "
      "On the link both keep the static spring deflection m1 g l1 / K = {:.4f} rad at the target "
      "(final link error {:.4f} rad for SMC, {:.4f} rad for PI): neither compensates it "
      "(controller.*.deflection_comp = false), so on the link neither is more precise.",
      holds ? "holds" : "does not hold", smc.itae_theta, pi.itae_theta,
      holds ? pi.itae_theta / smc.itae_theta : smc.itae_theta / pi.itae_theta, holds ? "lower" : "higher",
      smc_final_motor, pi_final_motor,
      pi_settles_closer ? ": once the move is over the PI's integral action removes the static "
                          "error, which the SMC, having no integral term, keeps"
                        : "",
      deflection, smc.final_e_q, pi.final_e_q);
}

struct Pair {
  Scenario pi, smc;
  SimResult r_pi, r_smc;
};

Pair run_pair(const Scenario& pi, const Scenario& smc) {
  Pair p{pi, smc, simulate(pi, {1}), simulate(smc, {1})};
  return p;
}

// The runs, their figures (PI left, SMC right) and the markdown of one comparison.
std::string write_comparison(const report::OutputFolder& folder, const std::string& subdir, const Pair& p,
                             const nlohmann::ordered_json& prov, const std::vector<std::string>& header,
                             const report::FigureBounds& bounds, std::vector<std::string>& figures) {
  const std::string prefix = subdir.empty() ? "" : subdir + "/";
  report::write_run(folder, prefix + "pi", p.pi, p.r_pi, prov, header);
  report::write_run(folder, prefix + "smc", p.smc, p.r_smc, prov, header);
  const std::filesystem::path where = subdir.empty() ? folder.staging() : folder.staged(prefix + "plots.gp").parent_path();
  figures = report::plot_figures(where, {{"PI", "pi/trajectory.csv", p.pi.plant[0].Kt, p.r_pi.log.size()}, {"SMC", "smc/trajectory.csv", p.smc.plant[0].Kt, p.r_smc.log.size()}},
                                 p.pi.plant[0].N, bounds);
  const double deflection = gravity_torque(p.pi.plant[0], p.pi.trajectory.final_angle()) / p.pi.plant[0].K;
  std::string md = fmt::format("Status: PI {}, SMC {}.\n\n{}\n{}\n\n", to_string(p.r_pi.status), to_string(p.r_smc.status),
                               report::metrics_table({"PI", "SMC"}, {p.r_pi.metrics, p.r_smc.metrics}, true),
                               claim_text(p.r_pi, p.r_smc, p.pi.plant[0].N, deflection));
  md += "Figures, PI left and SMC right, on a shared y axis:\n\n";
  for (const std::string& f : figures) md += fmt::format("![{}]({}{})\n\n", f, prefix, f);
  if (figures.empty()) md += fmt::format("(gnuplot was not available: run `gnuplot plots.gp` in `{}` to draw them.)\n\n", prefix.empty() ? "." : prefix);
  return md;
}

std::string tuning_table(const tuning::Problem& pp, const tuning::TuneResult& rp, const tuning::Problem& ps,
                         const tuning::TuneResult& rs) {
  std::string md = "| controller | gain | default | tuned | unit |\n|---|---|---:|---:|---|\n";
  for (const auto& [p, r] : {std::pair{&pp, &rp}, std::pair{&ps, &rs}}) {
    const std::vector<double> g0 = p->initial_gains();
    for (std::size_t i = 0; i < p->gains().size(); ++i)
      md += fmt::format("| {} | `{}` | {:.4g} | {:.4g} | {} |\n", to_string(p->controller()), p->gain_label(i), g0[i],
                        r->gains[i], p->gains()[i].unit);
    md += fmt::format("| {} | **cost** | {:.4g} | {:.4g} | ({:.0f} % lower; {} evaluations, {}) |\n", to_string(p->controller()),
                      r->initial.cost, r->best.cost, 100.0 * (1.0 - r->best.cost / r->initial.cost), r->evaluations(),
                      to_string(r->status));
  }
  return md;
}

std::string round_trip_table(const std::vector<std::pair<ControllerKind, std::vector<Design>>>& rows) {
  std::string md = "| controller | gains tuned on | cost on the true plant | against tuning on the true plant | `itae_theta` | "
                   "`tv_voltage` | `final_e_q` |\n|---|---|---:|---:|---:|---:|---:|\n";
  for (const auto& [c, designs] : rows) {
    const double optimum = designs.back().on_truth.cost;
    for (const Design& d : designs)
      md += fmt::format("| {} | {} | {:.4g} | {:+.1f} % | {:.4g} | {:.4g} | {:.4g} |\n", to_string(c), d.label, d.on_truth.cost,
                        100.0 * (d.on_truth.cost / optimum - 1.0), d.on_truth.metrics.itae_theta,
                        d.on_truth.metrics.tv_voltage, d.on_truth.metrics.final_e_q);
  }
  md += "\n";
  for (const auto& [c, designs] : rows) {
    const double ref = designs.back().on_truth.cost;
    md += fmt::format("{}: tuned on the datasheet, its cost on the true plant is {:.3g} ({:+.1f} % against tuning on the "
                      "true plant); tuned on the identified model, {:.3g} ({:+.2f} %). ",
                      c == kind_of<CascadePi>() ? "PI" : "SMC", designs[0].on_truth.cost, 100.0 * (designs[0].on_truth.cost / ref - 1.0),
                      designs[1].on_truth.cost, 100.0 * (designs[1].on_truth.cost / ref - 1.0));
  }
  md += "(A controller tuned on the datasheet also keeps the datasheet as its nominal model, so it is a different "
        "controller, and it may even beat the reference.)\n";
  return md;
}

// "×3.2" (how many times worse the other is), for quantities where lower is better.
std::string ratio_text(double better, double worse) {
  if (!(better > 0) || !std::isfinite(worse / better)) return "-";
  const double r = worse / better;
  return r >= 100 ? fmt::format("×{:.0f}", r) : fmt::format("×{:.2f}", r);
}

std::string conclusion_table(const std::vector<Row>& rows) {
  std::string md = "| situation | measure | PI | SMC | better | by |\n|---|---|---:|---:|---|---:|\n";
  for (const Row& r : rows) {
    const Winner w = winner(r);
    const bool tie = w == Winner::Tie;
    const std::string by = tie ? "-"
                           : r.higher_is_better ? fmt::format("{:+.1f} points", 100 * std::abs(r.pi - r.smc))
                                                : ratio_text(std::min(r.pi, r.smc), std::max(r.pi, r.smc));
    const auto value = [&](double v) {
      if (!std::isfinite(v)) return std::string("-");  // no draw counted
      return r.higher_is_better ? fmt::format("{:.1f} %", 100 * v) : fmt::format("{:.4g}", v);
    };
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", r.situation, r.measure, value(r.pi), value(r.smc),
                      tie ? "tie" : w == Winner::Pi ? "**PI**" : "**SMC**", by);
  }
  return md;
}

// The linearised loops at the hold (docs/model.md section 10) of the paper's and the tuned gains: the
// margins table, loops/<label>_bode.csv and the Bode, sensitivity and Nyquist figures of all four.
std::string loop_section(const report::OutputFolder& folder, const std::vector<std::pair<std::string, Scenario>>& loops,
                         nlohmann::ordered_json& summary) {
  std::vector<std::string> names;
  std::vector<analysis::LoopAnalysis> analyses;
  std::vector<report::BodeCurve> curves;
  nlohmann::ordered_json margins = nlohmann::ordered_json::object();
  for (const auto& [label, scenario] : loops) {
    const analysis::LoopAnalysis a = analysis::analyze_loop(scenario);
    std::string file = label;
    std::replace(file.begin(), file.end(), ' ', '_');
    std::transform(file.begin(), file.end(), file.begin(), [](unsigned char ch) { return std::tolower(ch); });
    file = "loops/" + file + "_bode.csv";
    folder.write(file, report::bode_csv(a));
    names.push_back(label);
    curves.push_back({label, file});
    margins[label] = report::margins_json(analysis::margins_of(a));
    analyses.push_back(a);
  }
  summary["margins"] = margins;
  std::string md = "### The linearised loops at the hold\n\ndocs/model.md section 10: the sampled loop linearised at rest at `qf`, "
                   "broken at `T*`. A 2 s metric cannot see an unstable hold; these can.\n\n";
  md += report::margins_table(names, analyses, true) + "\n";
  if (report::run_gnuplot(folder.staging(), "loops.gp", report::analysis_figures_script(curves, "loops_"))) {
    for (const std::string& f : report::analysis_figure_names("loops_")) md += fmt::format("![{}]({})\n\n", f, f);
  } else {
    md += "(gnuplot was not available: run `gnuplot loops.gp` to draw the Bode figures.)\n\n";
  }
  return md;
}

// Part 6's arm: configs/arm2.toml with the study's budget (two starts, 200 draws) and a spec for
// two joints: the sums of itae_theta and tv_voltage get twice the single joint's bound, the link
// error the room of the shoulder's static deflection (about 0.09 rad at qf; neither controller
// compensates it). The study's seeds and thread counts.
constexpr const char* kArmStudySettings = R"toml(
# fjtune study, part 6: the study's budget and a spec for two joints
[tuning]
starts = 2
[robustness]
samples = 200
worst_evaluations = 100
[spec]
itae_theta = 1e-3
max_abs_e_q = 0.2
tv_voltage = 1000.0
)toml";

Config arm_config(const Config& study) {
  Config arm = load_config_text(std::string(kArmToml) + kArmStudySettings, "configs/arm2.toml (part 6)");
  arm.tuning.seed = study.tuning.seed;
  arm.tuning.threads = study.tuning.threads;
  arm.robustness.threads = study.robustness.threads;
  arm.uncertainty.seed = study.uncertainty.seed;
  arm.robustness.samples = std::min(arm.robustness.samples, study.robustness.samples);  // a smaller study, a smaller arm
  arm.robustness.worst_evaluations = std::min(arm.robustness.worst_evaluations, study.robustness.worst_evaluations);
  return arm;
}

std::string robustness_rows(const std::vector<const robustness::Analysis*>& analyses) {
  auto pct = [](double p) { return std::isfinite(p) ? fmt::format("{:.1f} %", 100 * p) : std::string("-"); };
  std::string md = "| candidate | nominal cost | median cost | 95 % cost | worst case | P(spec met) | diverged |\n|---|---:|---:|---:|---:|---:|---:|\n";
  for (const robustness::Analysis* an : analyses)
    for (std::size_t c = 0; c < an->labels.size(); ++c)
      md += fmt::format("| {} | {:.4g} | {:.4g} | {:.4g} | {:.4g} | {} | {} |\n", an->labels[c], an->nominal[c].cost,
                        an->cost_summary[c].p50, an->cost_summary[c].p95, an->worst_cost[c].outcome.cost,
                        pct(an->spec_probability[c]), pct(an->divergence_rate[c]));
  return md;
}


// The peak motor speed of the reference, N max |w_ref|, rad/s (on the sampling grid).
double peak_motor_speed(const Scenario& s) {
  const Trajectory trajectory(s.trajectory);
  double peak = 0.0;
  for (long k = 0, n = s.sample_count(); k <= n; ++k)
    peak = std::max(peak, std::abs(trajectory.at(static_cast<double>(k) * s.simulation.Ts).w));
  return s.plant[0].N * peak;
}

// The SMC's boundary-layer gain Ks / phi (infinite without a layer), N·m·s/rad.
double smc_ks_over_phi(const Scenario& s) {
  const SlidingMode::Gains& g = s.gains_of<SlidingMode>();
  return g.phi > 0 ? g.Ks / g.phi : std::numeric_limits<double>::infinity();
}

// The contest's controllers (every law, in registry order) for the progress line: "PI, SMC, ..., SFB and Composite".
std::string contest_names() {
  std::vector<std::string> names;
  for_each_controller([&]<class C>(std::type_identity<C>) { names.push_back(display_name(kind_of<C>())); });
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return out;
}

// The bound design of the contest: Ks = tuning.bound_margin × the matched-uncertainty bound over
// the corners of the uncertainty box (a design for every plant of the box; the study's 16 random
// draws miss the worst corner), held, and the other gains tuned on the nominal model with the
// cost of part 2 (tune --design bound with uncertainty.set = "corners").
BoundDesigner bound_designer() {
  return [](const Config& config, ControllerKind c, const std::atomic<bool>* stop) {
    Entry e;
    e.controller = c;
    e.scenario = config.scenario;
    e.scenario.controller = c;
    if (c == kind_of<SuperTwisting>()) {
      e.available = false;
      e.why_not = "the super-twisting gains are sized from the derivative of the matched uncertainty, which the bound "
                  "helper does not compute";
      return e;
    }
    Config corners = config;
    corners.uncertainty.set = ScenarioSet::Corners;
    const tuning::UncertaintyBound b = tuning::matched_uncertainty_bound(corners, c);
    const tuning::Problem problem(tuning::with_designed_switching_gain(config, b), c, false);
    tuning::TuneResult r = tuning::tune(problem, stop);
    e.scenario = problem.scenario_with(r.gains);
    e.tuned = std::move(r);
    e.note = fmt::format("Ks = {:g} × {:.4g} N·m = {:.4g} N·m, the bound at t = {:.3f} s on scenario {} of {} of the box's corners (friction {:+.3g}, "
                         "load {:+.3g}, inertia {:+.3g} N·m){}",
                         b.margin, b.bound, b.Ks, b.at_time, b.scenario, b.scenarios, b.terms.friction, b.terms.load,
                         b.terms.inertia,
                         b.peak_torque + b.Ks > b.torque_limit
                             ? fmt::format("; the ideal motion with Ks needs up to {:.3g} N·m on some corner, above the "
                                           "torque limit {:.3g} N·m: there the limit, not Ks, decides",
                                           b.peak_torque + b.Ks, b.torque_limit)
                             : "");
    return e;
  };
}

// Part 5: the contest's tables, its reading and its JSON.
// "77.6 % [74.9, 80.2]" (digits after the point), or with digits < 0, -digits significant ones.
std::string interval_text(const Interval& i, double scale, const char* unit, int digits) {
  if (!std::isfinite(i.estimate)) return "-";
  if (digits < 0)
    return fmt::format("{:.{}g}{} [{:.{}g}, {:.{}g}]", scale * i.estimate, -digits, unit, scale * i.lo, -digits, scale * i.hi, -digits);
  return fmt::format("{:.{}f}{} [{:.{}f}, {:.{}f}]", scale * i.estimate, digits, unit, scale * i.lo, digits, scale * i.hi, digits);
}

std::string gains_text(const Scenario& s) {
  std::string t;
  for (const GainInfo& g : gains_of(s.controller)) t += fmt::format("{}{} {:.4g}", t.empty() ? "" : ", ", g.name, gain(s, g));
  return t;
}

std::string loop_text(const analysis::Margins& m) {
  if (!m.available) return "-";
  if (!m.stable) return "**unstable**";
  return m.has_frequency_response ? fmt::format("Ms {:.3g}", m.Ms) : std::string("stable");
}

// "a 0.25 N·m load step on the link at t = 1.5 s" (and the sinusoid's part).
std::string disturbance_text(const LinkDisturbance& d) {
  std::string t;
  if (d.step_amplitude != 0) t = fmt::format("a {:g} N·m load step on link {} at t = {:g} s", d.step_amplitude, d.joint, d.step_time);
  if (d.sine_amplitude != 0)
    t += fmt::format("{}a {:g} N·m, {:g} Hz sinusoidal load on link {} from t = {:g} s", t.empty() ? "" : " and ", d.sine_amplitude,
                     d.sine_frequency, d.joint, d.sine_start);
  return t.empty() ? std::string("no disturbance") : t;
}

// A spec's bounds as the report words them: "`max_abs_e_q <= 0.08`, `peak_current <= 8`".
std::string spec_rules_text(const RobustnessSpec& spec) {
  std::string t;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (spec.spec[i]) t += fmt::format("{}`{} <= {:g}`", t.empty() ? "" : ", ", kMetricInfo[i].name, *spec.spec[i]);
  return t;
}

// A cost's weights as a sum, "itae_q + 1e-6 tv_voltage" (the zero weights left out).
std::string weights_text(const std::array<double, kMetricInfo.size()>& weights) {
  std::string cost;
  for (std::size_t m = 0; m < kMetricInfo.size(); ++m)
    if (weights[m] > 0)
      cost += fmt::format("{}{}{}", cost.empty() ? "" : " + ",
                          weights[m] == 1.0 ? "" : std::regex_replace(fmt::format("{:g} ", weights[m]), std::regex("e([-+])0"), "e$1"),
                          kMetricInfo[m].name);
  return cost;
}

// An entry's gains by name, as study.json holds them.
nlohmann::ordered_json gains_json(const Scenario& s) {
  nlohmann::ordered_json gains = nlohmann::ordered_json::object();
  for (const GainInfo& g : gains_of(s.controller)) gains[std::string(g.name)] = gain(s, g);
  return gains;
}

// The notes of the entries `shown` accepts, one line each after a table.
std::string notes_text(const Contest& k, const std::function<bool(std::size_t)>& shown) {
  std::string t;
  for (std::size_t e = 0; e < k.entries.size(); ++e)
    if (shown(e) && k.entries[e].available && !k.entries[e].note.empty()) t += fmt::format("\n{}: {}", k.entries[e].label, k.entries[e].note);
  return t;
}

// Ranked on the motor: a motor-side law's design tuned on the motor cost (see fjtune/study/contest.hpp).
bool motor_ranked(const Contest& k, std::size_t e) {
  return ranked_on_motor(k.entries[e].controller) && !k.entries[e].link_cost;
}

std::string stable_text(const Standing& s) {
  return std::isfinite(s.p_stable) ? fmt::format("{:.1f} %", 100 * s.p_stable) : std::string("-");
}

std::string link_section(const Contest& k, const Config& config, nlohmann::ordered_json& json);

// The table's design cell: bold when best, "(not eligible: why)" when the rule sets it aside.
std::string design_cell(const Contest& k, std::size_t e, bool best) {
  const std::string why = ineligible_because(k, e);
  return fmt::format("{}{}{}{}", best ? "**" : "", k.entries[e].label, best ? "**" : "", why.empty() ? "" : " (not eligible: " + why + ")");
}

// A duel's table row and its JSON (the motor's and the link's duels alike).
std::string duel_row(const Contest& k, const Duel& d) {
  const std::string a = k.entries[d.a].label, b = k.entries[d.b].label;
  return fmt::format("| {} against {} | {} | {} | {} | {} |\n", a, b, interval_text(d.p_difference, 100, "", 1),
                     d.p_significant() ? (d.p_difference.estimate > 0 ? "yes: " + a : "yes: " + b) : "no",
                     interval_text(d.cost_ratio, 1, "", -3),
                     d.cost_significant() ? (d.cost_ratio.estimate < 1 ? "yes: " + a : "yes: " + b) : "no");
}
nlohmann::ordered_json duel_json(const Contest& k, const Duel& d) {
  return {{"a", k.entries[d.a].label}, {"b", k.entries[d.b].label},
          {"p_difference", {{"estimate", d.p_difference.estimate}, {"lo", d.p_difference.lo}, {"hi", d.p_difference.hi}}},
          {"cost_ratio", {{"estimate", report::json_number(d.cost_ratio.estimate)}, {"lo", report::json_number(d.cost_ratio.lo)},
                          {"hi", report::json_number(d.cost_ratio.hi)}}},
          {"p_significant", d.p_significant()}, {"cost_significant", d.cost_significant()}};
}

std::string contest_section(const Contest& k, const Config& config, nlohmann::ordered_json& json) {
  const ContestOptions& o = k.options;
  const long n = static_cast<long>(k.evaluation_draws.size());
  const long untrackable = n - k.trackable_count;
  double worst_current = 0.0;
  for (std::size_t i = 0; i < k.demand.size(); ++i)
    if (!k.trackable[i]) worst_current = std::max(worst_current, k.demand[i].peak_current);
  std::string md = fmt::format(
      "## 5. The contest: every law under every design, on the motor and on the link\n\n"
      "Each controller under the same designs: the paper's gains (section 4 and 9 defaults), tuned on the nominal model "
      "(the cost of part 2), tuned under the sensitivity bound `Ms <= {:g}` of the linearised loop at the hold (section 10), "
      "robust-tuned (CVaR of the worst {:.0f} % over {} seeded draws of the uncertainty set, {} starts of {} + {} "
      "evaluations) and, for the sliding-mode family, `Ks` sized by the matched-uncertainty bound. Every design is "
      "scored on **{} held-out draws** (seed {}: never a draw a design was tuned on; part 4's draws are seed {}), "
      "each run with {}, which no design knows of.\n\n"
      "**Plants no controller can track.** Following the reference on the true plant asks the drive for the rigid-joint "
      "inverse dynamics `Kt I = Jm dOmega_ref + f Omega_ref + (J1 a_ref + m1 g l1 sin q_ref)/(eta N)`; {} of the {} draws "
      "({:.1f} %) ask for more than `Imax = {:g} A` (up to {:.1f} A) or more than `Vdc = {:g} V`. No design can meet the "
      "reference there: they are counted apart, and every P(spec) and median below is over the {} others.\n\n",
      o.Ms_bound, 100 * config.uncertainty.cvar_alpha, o.tuning_draws, o.robust_starts, o.robust_global_evaluations,
      o.robust_local_evaluations, n, k.evaluation_seed, config.uncertainty.seed, disturbance_text(k.disturbance), untrackable, n,
      n ? 100.0 * static_cast<double>(untrackable) / static_cast<double>(n) : 0.0, config.scenario.drive.Imax, worst_current,
      config.scenario.drive.Vdc, k.trackable_count);
  // The spec's ceiling: trackable draws on which no design ranked on the motor met the spec (e.g. a
  // static link deflection beyond max_abs_e_q, which none of them compensates).
  long nobody = 0;
  std::array<long, kMetricInfo.size()> failed_bound{};  // on those draws, the best PI's failed bounds
  const std::size_t best_pi_entry = k.best[kind_of<CascadePi>().index];
  for (std::size_t i = 0; i < k.trackable.size(); ++i) {
    if (!k.trackable[i]) continue;
    bool any = false;
    for (std::size_t e = 0; e < k.entries.size() && !any; ++e)
      any = motor_ranked(k, e) && k.entries[e].available && k.outcomes[e][i].meets_spec();
    if (any) continue;
    ++nobody;
    for (std::size_t m = 0; best_pi_entry < k.entries.size() && m < kMetricInfo.size(); ++m)
      if (config.robustness.spec[m] && k.outcomes[best_pi_entry][i].metrics.*kMetricInfo[m].member > *config.robustness.spec[m])
        ++failed_bound[m];
  }
  std::string failed_text;
  for (std::size_t m = 0; m < kMetricInfo.size(); ++m)
    if (failed_bound[m] > 0)
      failed_text += fmt::format("{}`{} <= {:g}` on {}", failed_text.empty() ? "" : ", ", kMetricInfo[m].name,
                                 *config.robustness.spec[m], failed_bound[m]);
  md += fmt::format("On {} of the {} trackable draws no design ranked on the motor meets the spec: {:.1f} % is the ceiling of P(spec) below.\n\n", nobody,
                    k.trackable_count, k.trackable_count ? 100.0 * static_cast<double>(k.trackable_count - nobody) / static_cast<double>(k.trackable_count) : 0.0);
  md += "**On the motor.** The motor-side laws' designs, each scored with the cost of part 2 and the whole spec "
        "(the link-side laws and the compensated designs are scored on the link below: their motor error is their "
        "deliberate deflection offset, docs/model.md 12.7).\n\n";
  md += "| design | gains | loop at the hold | hold stable | nominal cost | P(spec met), 95 % CI | median cost | 95 % cost | median `itae_q` | "
        "median `max_abs_e_q` | median `residual_vibration` | diverged | met on untrackable |\n"
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  nlohmann::ordered_json entries = nlohmann::ordered_json::array();
  for (std::size_t e = 0; e < k.entries.size(); ++e) {
    const Entry& x = k.entries[e];
    if (!motor_ranked(k, e)) continue;
    if (!x.available) {
      md += fmt::format("| {} | not available: {} | | | | | | | | | | | |\n", x.label, x.why_not);
      entries.push_back({{"label", x.label}, {"available", false}, {"why_not", x.why_not}});
      continue;
    }
    const Standing& s = k.standings[e];
    const bool best = k.best[x.controller.index] == e;
    md += fmt::format("| {} | {} | {} | {} | {:.4g} | {} | {:.4g} | {:.4g} | {:.4g} | {:.4g} | {:.3g} | {:.1f} % | {} of {} |\n",
                      design_cell(k, e, best), gains_text(x.scenario), loop_text(x.loop), stable_text(s), s.nominal.cost,
                      interval_text(s.p_spec, 100, " %", 1), s.median_cost, s.p95_cost, s.median_itae_q, s.median_max_abs_e_q,
                      s.median_residual_vibration, 100 * s.diverged, s.met_on_untrackable, untrackable);
    entries.push_back({{"label", x.label},
                       {"available", true},
                       {"controller", to_string(x.controller)},
                       {"design", design_name(x.design, o.Ms_bound)},
                       {"gains", gains_json(x.scenario)},
                       {"loop", report::margins_json(x.loop)},
                       {"hold_stable", report::json_number(s.p_stable)},
                       {"eligible", ineligible_because(k, e).empty()},
                       {"nominal_cost", s.nominal.cost},
                       {"p_spec", {{"estimate", s.p_spec.estimate}, {"lo", s.p_spec.lo}, {"hi", s.p_spec.hi}}},
                       {"median_cost", report::json_number(s.median_cost)},
                       {"p95_cost", report::json_number(s.p95_cost)},
                       {"median_residual_vibration", report::json_number(s.median_residual_vibration)},
                       {"diverged", s.diverged},
                       {"met_on_untrackable", s.met_on_untrackable},
                       {"note", x.note}});
  }
  md += notes_text(k, [&](std::size_t e) { return motor_ranked(k, e); });
  md += fmt::format(
      "\n\nBold: each controller's best design (highest P(spec), then lowest median cost) among those a robot can run: "
      "the linearised loop at the hold on the nominal plant stable with Ms <= {:g} and the hold stable on at least {:g} % "
      "of the draws scored (a law with no linear model, the STA, cannot be checked: its designs are eligible, and judged "
      "by simulation alone). \"Loop at the hold\": that loop on the nominal plant; \"hold stable\": on the trackable "
      "draws, each plant's own linearised loop. Intervals: percentile bootstrap over the draws ({} resamples, seeded).\n\n"
      "Each sliding-mode design against the PI of the same design (the bound design against the robust PI), then each "
      "controller's best against the best PI, on the same trackable draws (paired bootstrap). A difference whose "
      "interval contains 0 (a ratio whose interval contains 1) is not significant at 95 %:\n\n"
      "| duel | P(spec) difference, points | significant | median cost ratio | significant |\n|---|---:|---|---:|---|\n",
      o.Ms_bound, 100 * o.min_stable, o.bootstrap_resamples);
  nlohmann::ordered_json duels = nlohmann::ordered_json::array();
  for (const Duel& d : k.duels) {
    md += duel_row(k, d);
    duels.push_back(duel_json(k, d));
  }
  // The reading, from the duels of each controller's best against the best PI.
  const std::size_t best_pi = k.best[kind_of<CascadePi>().index];
  if (best_pi < k.entries.size())
    md += fmt::format("\n**Conclusion.** The best PI is {} (P(spec) {}, median cost {:.4g}). ", k.entries[best_pi].label,
                      interval_text(k.standings[best_pi].p_spec, 100, " %", 1), k.standings[best_pi].median_cost);
  else
    md += "\n**Conclusion.** No PI design is one a robot can run (the rule below), so no law is compared against a PI. ";
  for (const Duel& d : k.duels) {
    if (d.b != best_pi || k.best[k.entries[d.a].controller.index] != d.a) continue;
    const std::string a = k.entries[d.a].label;
    std::string p_part = d.p_significant()
                             ? fmt::format("meets the spec {} often ({:+.1f} points, 95 % CI [{:+.1f}, {:+.1f}])",
                                           d.p_difference.estimate > 0 ? "more" : "less", 100 * d.p_difference.estimate,
                                           100 * d.p_difference.lo, 100 * d.p_difference.hi)
                             : fmt::format("meets the spec as often, within the noise of {} draws ({:+.1f} points, 95 % CI [{:+.1f}, "
                                           "{:+.1f}]: not significant)",
                                           k.trackable_count, 100 * d.p_difference.estimate, 100 * d.p_difference.lo, 100 * d.p_difference.hi);
    std::string c_part = d.cost_significant()
                             ? fmt::format("its median cost is ×{:.2f} the PI's (95 % CI [{:.2f}, {:.2f}])", d.cost_ratio.estimate,
                                           d.cost_ratio.lo, d.cost_ratio.hi)
                             : fmt::format("its median cost is not significantly different (×{:.2f}, 95 % CI [{:.2f}, {:.2f}])",
                                           d.cost_ratio.estimate, d.cost_ratio.lo, d.cost_ratio.hi);
    md += fmt::format("The best {} design, {}, {}, and {}. ", display_name(k.entries[d.a].controller), a, p_part, c_part);
  }
  // What the design does to each controller: P(spec) tuned on the nominal model against its best.
  std::string nominal_text;
  for (std::size_t e = 0; e < k.entries.size(); ++e) {
    const Entry& x = k.entries[e];
    if (x.design != DesignKind::Nominal || !x.available || !motor_ranked(k, e)) continue;
    const std::size_t b = k.best[x.controller.index];
    if (b == k.entries.size()) continue;
    nominal_text += fmt::format("{}{} {:.1f} % (its best design, {}: {:.1f} %)", nominal_text.empty() ? "" : ", ",
                                display_name(x.controller), 100 * k.standings[e].p_spec.estimate, k.entries[b].label,
                                100 * k.standings[b].p_spec.estimate);
  }
  md += fmt::format("Tuned on the nominal model alone, P(spec) is {}: the design decides more than the controller does, "
                    "and a sliding mode tuned for the nominal cost alone shrinks `Ks` (inside the layer only `Ks/phi` "
                    "matters) until any model error pushes it out of its layer. ",
                    nominal_text);
  // The rule that picked them (ContestOptions): what a robot can run; the designs it set aside.
  std::string set_aside, no_model;
  for (std::size_t e = 0; e < k.entries.size(); ++e) {
    if (!motor_ranked(k, e) || !k.entries[e].available) continue;
    const std::string why = ineligible_because(k, e);
    if (!why.empty()) set_aside += fmt::format("{}{} ({})", set_aside.empty() ? "" : ", ", k.entries[e].label, why);
  }
  for (std::size_t c = 0; c < kControllerCount; ++c)
    if (k.best[c] < k.entries.size() && !k.entries[k.best[c]].loop.available)
      no_model += (no_model.empty() ? "" : ", ") + k.entries[k.best[c]].label;
  md += fmt::format("Only designs a robot can run were eligible: the loop at the hold stable with Ms <= {:g}{}; set aside: {}{}. ",
                    o.Ms_bound,
                    config.robustness.stable ? fmt::format(" and the hold stable on at least {:g} % of the draws scored", 100 * o.min_stable)
                                             : std::string(),
                    set_aside.empty() ? std::string("none") : set_aside,
                    no_model.empty() ? std::string() : " (no linear model, nothing to check: " + no_model + ")");
  if (nobody > 0)
    md += fmt::format("The best designs all sit at or near the ceiling of {:.1f} %: on the other {} trackable draws the "
                      "spec fails for every design ranked on the motor (there the best PI fails {}), so between good designs the median cost "
                      "decides.",
                      k.trackable_count ? 100.0 * static_cast<double>(k.trackable_count - nobody) / static_cast<double>(k.trackable_count) : 0.0,
                      nobody, failed_text);
  md += "\n\n";
  nlohmann::ordered_json best = nlohmann::ordered_json::object();  // each controller's best design (bold in the table)
  for (std::size_t c = 0; c < kControllerCount; ++c)
    if (k.best[c] < k.entries.size()) best[to_string(ControllerKind{c})] = k.entries[k.best[c]].label;
  nlohmann::ordered_json link_json;
  md += link_section(k, config, link_json);
  json = {{"evaluation_seed", k.evaluation_seed},
          {"tuning_seed", config.uncertainty.seed},
          {"draws", n},
          {"disturbance", disturbance_text(k.disturbance)},
          {"untrackable", untrackable},
          {"met_by_no_design", nobody},
          {"entries", entries},
          {"duels", duels},
          {"best", best},
          {"link", link_json}};
  return md;
}

// Part 5's second half: every design on the link (docs/model.md 12.7's cost, the spec without its
// motor rule), the link-side laws and the compensated designs with them.
std::string link_section(const Contest& k, const Config& config, nlohmann::ordered_json& json) {
  const ContestOptions& o = k.options;
  const std::size_t E = k.entries.size();
  std::string rules = spec_rules_text(k.link_spec);
  if (k.link_spec.stable) rules += rules.empty() ? "the hold stable" : " and the hold stable";
  long nobody = 0;
  for (std::size_t i = 0; i < k.trackable.size(); ++i) {
    if (!k.trackable[i]) continue;
    bool any = false;
    for (std::size_t e = 0; e < E && !any; ++e) any = k.entries[e].available && k.link_met[e][i];
    nobody += any ? 0 : 1;
  }
  const double ceiling = k.trackable_count ? static_cast<double>(k.trackable_count - nobody) / static_cast<double>(k.trackable_count) : 0.0;
  const std::string cost = weights_text(k.link_weights);  // from the weights the contest used
  const std::string bound = config.tuning.loop.Ms ? fmt::format("the config's `Ms <= {:g}`", *config.tuning.loop.Ms) : std::string("no Ms bound");
  std::string md = fmt::format(
      "### On the link\n\n"
      "Every design of every law, with the link-side laws of docs/model.md section 12 (`pdg`, `sfb`, `composite`), "
      "scored on the same runs with the cost for link-side control (12.7: `{}`) and the spec "
      "without its motor rule: {}. The link-side laws' tuned designs are tuned on that cost (their `defaults` are "
      "section 12's gains), and so is each motor-side law's `comp` design: `deflection_comp` on (the nominal static "
      "spring deflection added to `theta_ref`), tuned on the nominal model under {}. The motor-side "
      "laws' other designs are part 5's, tuned on the motor. On {} of the {} trackable draws no design meets this spec: "
      "{:.1f} % is its ceiling.\n\n"
      "| design | tuned on | gains | loop at the hold | hold stable | P(link spec), 95 % CI | median link cost | 95 % link cost | "
      "median motor cost | median `abs(final_e_q)` | median `residual_vibration` | diverged |\n"
      "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
      cost, rules, bound, nobody, k.trackable_count, 100 * ceiling);
  nlohmann::ordered_json entries = nlohmann::ordered_json::array();
  for (std::size_t c = 0; c < kControllerCount; ++c)
    for (std::size_t e = 0; e < E; ++e) {
      const Entry& x = k.entries[e];
      if (x.controller.index != c) continue;
      if (!x.available) {
        md += fmt::format("| {} | not available: {} | | | | | | | | | | |\n", x.label, x.why_not);
        continue;
      }
      const Standing& s = k.standings[e];
      const bool best = k.best_link[c] == e;
      const std::string tuned_on = x.design == DesignKind::Paper ? "-" : x.link_cost ? "link" : "motor";
      const std::string why = ineligible_because(k, e);
      md += fmt::format("| {} | {} | {} | {} | {} | {} | {:.4g} | {:.4g} | {:.4g} | {:.3g} | {:.3g} | {:.1f} % |\n",
                        design_cell(k, e, best), tuned_on, gains_text(x.scenario), loop_text(x.loop), stable_text(s),
                        interval_text(s.p_spec_link, 100, " %", 1),
                        s.median_link_cost, s.p95_link_cost, s.median_cost, s.median_abs_final_e_q, s.median_residual_vibration,
                        100 * s.diverged);
      entries.push_back({{"label", x.label},
                         {"controller", to_string(x.controller)},
                         {"design", design_name(x.design, o.Ms_bound, x.link_cost || !ranked_on_motor(x.controller))},
                         {"tuned_on", tuned_on == "-" ? nlohmann::ordered_json() : nlohmann::ordered_json(tuned_on)},
                         {"available", true},
                         {"gains", gains_json(x.scenario)},
                         {"loop", report::margins_json(x.loop)},
                         {"hold_stable", report::json_number(s.p_stable)},
                         {"eligible", why.empty()},
                         {"p_spec", {{"estimate", s.p_spec_link.estimate}, {"lo", s.p_spec_link.lo}, {"hi", s.p_spec_link.hi}}},
                         {"median_cost", report::json_number(s.median_link_cost)},
                         {"p95_cost", report::json_number(s.p95_link_cost)},
                         {"median_motor_cost", report::json_number(s.median_cost)},
                         {"median_abs_final_e_q", report::json_number(s.median_abs_final_e_q)},
                         {"median_residual_vibration", report::json_number(s.median_residual_vibration)},
                         {"diverged", s.diverged}});
    }
  const std::string link_notes = notes_text(k, [&](std::size_t e) { return !motor_ranked(k, e); });
  if (!link_notes.empty()) md += link_notes + "\n";
  md += fmt::format(
      "\nBold: each law's best design on the link (highest P(link spec), then lowest median link cost) among those a "
      "robot can run (the rule of the table above); \"(not eligible)\": a design that breaks it. Costs: the link cost over "
      "the trackable draws, and for comparison the motor cost of part 5.\n\n"
      "Each law's best design on the link against the best PI on the link, on the same trackable draws (paired "
      "bootstrap, {} resamples):\n\n"
      "| duel | P(link spec) difference, points | significant | median link cost ratio | significant |\n|---|---:|---|---:|---|\n",
      o.bootstrap_resamples);
  nlohmann::ordered_json duels = nlohmann::ordered_json::array();
  for (const Duel& d : k.link_duels) {
    md += duel_row(k, d);
    duels.push_back(duel_json(k, d));
  }
  // The reading: the best design on the link overall, and each law's best against the best PI's.
  nlohmann::ordered_json best = nlohmann::ordered_json::object();
  std::size_t top = E;
  for (std::size_t c = 0; c < kControllerCount; ++c) {
    const std::size_t e = k.best_link[c];
    if (e == E) continue;
    best[to_string(ControllerKind{c})] = k.entries[e].label;
    const Standing &s = k.standings[e];
    if (top == E || s.p_spec_link.estimate > k.standings[top].p_spec_link.estimate ||
        (s.p_spec_link.estimate == k.standings[top].p_spec_link.estimate && s.median_link_cost < k.standings[top].median_link_cost))
      top = e;
  }
  const std::size_t pi = k.best_link[kind_of<CascadePi>().index];
  if (top < E && pi < E) {
    const Standing& sp = k.standings[pi];
    md += fmt::format("\n**On the link.** The highest P(link spec) is {}'s (P(link spec) {}, median link cost {:.4g}, median "
                      "`abs(final_e_q)` {:.3g} rad; the point estimate: see the duels for what is significant). The best PI on "
                      "the link is {} (P {}, median link cost {:.4g}, `abs(final_e_q)` {:.3g} rad); against it, each law's best: ",
                      k.entries[top].label, interval_text(k.standings[top].p_spec_link, 100, " %", 1),
                      k.standings[top].median_link_cost, k.standings[top].median_abs_final_e_q, k.entries[pi].label,
                      interval_text(sp.p_spec_link, 100, " %", 1), sp.median_link_cost, sp.median_abs_final_e_q);
    std::string t;
    for (const Duel& d : k.link_duels)
      t += fmt::format("{}{} {:+.1f} points [{:+.1f}, {:+.1f}]{} and ×{:.3g} [{:.3g}, {:.3g}] the median link cost{}", t.empty() ? "" : "; ",
                       k.entries[d.a].label, 100 * d.p_difference.estimate, 100 * d.p_difference.lo, 100 * d.p_difference.hi,
                       d.p_significant() ? "" : " (not significant)", d.cost_ratio.estimate, d.cost_ratio.lo, d.cost_ratio.hi,
                       d.cost_significant() ? "" : " (not significant)");
    md += t + ". ";
    // What compensation of the deflection buys, law by law: the comp design against the law's best uncompensated one.
    std::string comp;
    for (std::size_t e = 0; e < E; ++e) {
      const Entry& x = k.entries[e];
      if (x.design != DesignKind::Compensated || !x.available) continue;
      const std::size_t b = best_of(k, x.controller, [&](std::size_t f) { return k.entries[f].design != DesignKind::Compensated; }, true);
      if (b == E) continue;
      comp += fmt::format("{}{} {:.1f} % against {} {:.1f} % (median `abs(final_e_q)` {:.3g} against {:.3g} rad)", comp.empty() ? "" : ", ",
                          x.label, 100 * k.standings[e].p_spec_link.estimate, k.entries[b].label,
                          100 * k.standings[b].p_spec_link.estimate, k.standings[e].median_abs_final_e_q,
                          k.standings[b].median_abs_final_e_q);
    }
    if (!comp.empty()) md += fmt::format("Compensating the deflection, each motor-side law's P(link spec) against its best uncompensated design: {}. ", comp);
    md += fmt::format("The ceiling of this spec is {:.1f} %.", 100 * ceiling);
  }
  md += "\n\n";
  json = {{"cost", cost + " (docs/model.md 12.7)"},
          {"spec", rules},
          {"met_by_no_design", nobody},
          {"entries", entries},
          {"duels", duels},
          {"best", best},
          {"top", top < E ? nlohmann::ordered_json(k.entries[top].label) : nlohmann::ordered_json()}};
  return md;
}

// The figure of the contest, `stem`.svg (with its .csv and .gp), from study.json's entries (each with
// label, controller, gains, p_spec and median_cost): P(spec) with its 95 % CI against the median cost.
std::string contest_figure(const report::OutputFolder& folder, const nlohmann::ordered_json& entries, const std::string& stem,
                           const std::string& what, const std::string& spec_name, const std::string& cost_name) {
  const auto num = [](const nlohmann::ordered_json& j) { return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN(); };
  // The figure of the contest: one block of rows per law (gnuplot's index), its colour throughout; designs
  // with the same gains (nominal and Ms<=2 when the bound held anyway) are one point, "SMC nominal = Ms<=2".
  // Left every design, right a zoom on the leading group (within 8 points of the best P(spec)), labelled there.
  double best_p = 0.0;
  for (const auto& e : entries)
    if (e["available"].get<bool>()) best_p = std::max(best_p, num(e["p_spec"]["estimate"]));
  std::string csv = "# label,controller,median_cost,p_spec,lo,hi (percent),leading; one block per law present, in registry order\n";
  const std::vector<std::pair<std::string, std::string>> laws{{"pi", "#4477aa"},  {"smc", "#ee6677"}, {"ismc", "#228833"},
                                                              {"sta", "#aa3377"}, {"pdg", "#ccbb44"}, {"sfb", "#66ccee"},
                                                              {"composite", "#555555"}};
  std::vector<std::pair<int, std::string>> blocks;  // index, law's colour and title
  std::string full, zoom;
  double zoom_lo = std::numeric_limits<double>::infinity(), zoom_hi = 0.0, zoom_p = 100.0;
  int block = 0;
  for (const auto& [law, colour] : laws) {
    std::string rows;
    std::vector<const nlohmann::ordered_json*> shown;
    for (const auto& e : entries) {
      if (!e.value("available", false) || e.value("controller", "") != law) continue;
      bool same = false;
      for (const auto* o : shown) same = same || (*o)["gains"] == e["gains"];
      if (!same) shown.push_back(&e);
    }
    for (const auto* e : shown) {
      std::string label = (*e)["label"].get<std::string>();
      for (const auto& o : entries)
        if (&o != e && o.value("available", false) && o.value("controller", "") == law && o["gains"] == (*e)["gains"])
          label += " = " + o["label"].get<std::string>().substr(o["label"].get<std::string>().find(' ') + 1);
      const double cost = num((*e)["median_cost"]), p = num((*e)["p_spec"]["estimate"]);
      const bool leading = p >= best_p - 0.08;
      if (leading) {
        zoom_lo = std::min(zoom_lo, cost), zoom_hi = std::max(zoom_hi, cost);
        zoom_p = std::min(zoom_p, 100 * num((*e)["p_spec"]["lo"]));
      }
      // Column 7: 1 leading (labelled in the zoom), 0 far below the lead (labelled on the left), 2 in
      // between (unlabelled: near the zoom's crowd, where labels would pile up).
      rows += fmt::format("\"{}\",{},{},{},{},{},{}\n", label, law, cost, 100 * p, 100 * num((*e)["p_spec"]["lo"]),
                          100 * num((*e)["p_spec"]["hi"]), leading ? 1 : p < best_p - 0.15 ? 0 : 2);
    }
    if (rows.empty()) continue;
    csv += (block ? "\n\n" : "") + rows;
    const std::string title = display_name(controller_kind(law, "contest figure"));
    const std::string points = fmt::format("'{}.csv' index {} using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '{}'", stem, block, colour);
    full += fmt::format("{}{} title '{}', '' index {} using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 "
                        "left font ',9' tc rgb '{}' notitle",
                        full.empty() ? "" : ", ", points, title, block, colour);
    zoom += fmt::format("{}{} notitle, '' index {} using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset "
                        "char 0,0.6 left font ',9' tc rgb '{}' notitle",
                        zoom.empty() ? "" : ", ", points, block, colour);
    ++block;
  }
  folder.write(stem + ".csv", csv);
  const double x0 = zoom_lo / 1.4, x1 = zoom_hi * 1.4, y0 = std::floor(zoom_p) - 1.0;
  std::string zoom_tics;  // 1, 2, 5 x 10^n inside the zoom's range (a log axis over less than a decade has one tic)
  for (double decade = std::pow(10.0, std::floor(std::log10(x0))); decade < x1; decade *= 10)
    for (double m : {1.0, 2.0, 5.0})
      if (m * decade >= x0 && m * decade <= x1) zoom_tics += fmt::format("{}{:g}", zoom_tics.empty() ? "" : ", ", m * decade);
  const std::string script =
      report::gnuplot_terminal(1200, 560) + "set datafile separator ','\nset output '" + stem + ".svg'\n" +
      "set multiplot layout 1,2 title 'The contest" + what + ": every design on the held-out plants, P(spec) with its 95 % CI against the median cost'\n"
      "set logscale x\nset format x '10^{%L}'\nset xlabel 'median " + cost_name + " over the trackable draws (log scale)'\n"
      "set ylabel 'P(" + spec_name + " met) [%]'\nset grid\nset key inside left center vertical box opaque\nset yrange [-5:105]\n" +
      fmt::format("set object 1 rect from {},{} to {},{} fs empty border lc rgb '#888888' dt 2\n", x0, y0, x1, 100.0) +
      "set title 'every design (dashed: the zoom on the right)'\nplot " + full + "\nunset object 1\n" +
      fmt::format("set title 'the leading designs (within 8 points of the best P(spec))'\nset xrange [{}:{}]\nset yrange [{}:{}]\n"
                  "set format x '%.0e'\n{}\nunset key\nplot ",
                  x0, x1, y0, 100.0, zoom_tics.empty() ? std::string("set xtics autofreq") : "set xtics (" + zoom_tics + ")") +
      zoom + "\nunset multiplot\n";
  const bool drawn = block > 0 && report::run_gnuplot(folder.staging(), stem + ".gp", script);
  if (drawn) return fmt::format("\n![The contest{}: P(spec) against the median cost, every design]({}.svg)\n\n", what, stem);
  return fmt::format("\n(the contest's figure{} was not drawn: run `gnuplot {}.gp` to draw it.)\n\n", what, stem);
}

// The report's opening: version and date, contents, and the findings of the parts, each number read
// from study.json's object `s` (so that every claim is traceable to it), with the contest's figure
// (contest.svg: P(spec) with its 95 % CI against the median cost, every design).
std::string summary_section(const report::OutputFolder& folder, const nlohmann::ordered_json& s) {
  const auto num = [](const nlohmann::ordered_json& j) { return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN(); };
  std::string md = fmt::format("fjtune {} ({}), {}.\n\n", kVersion, kGitDescribe, report::utc_date());
  md += "**Contents**: [Summary](#summary) · [1. Defaults](#1-both-controllers-at-the-models-defaults-docsmodelmd-true-plant--nominal-model) · "
        "[2. Tuned](#2-both-controllers-tuned-on-the-nominal-model) · "
        "[3. Identification](#3-identification-on-a-plant-that-differs-from-the-datasheet) · "
        "[4. Robustness](#4-robustness-to-parameter-error) · "
        "[5. Contest](#5-the-contest-every-law-under-every-design-on-the-motor-and-on-the-link) · "
        "[6. Arm](#6-the-two-link-arm) · [7. Three-phase drive](#7-the-designs-on-a-three-phase-drive)\n\n";
  md += "## Summary\n\n";
  // 1. The paper's claim at its gains.
  const auto& d = s["defaults"];
  const double it_pi = num(d["pi"]["metrics"]["itae_theta"]), it_smc = num(d["smc"]["metrics"]["itae_theta"]);
  const bool holds = s["claim"].value("holds_at_defaults", false);
  md += fmt::format("- **The paper's claim {} on the motor.** At the paper's gains on the nominal plant the SMC's motor-side "
                    "tracking error (`itae_theta`) is {:.3g} against the PI's {:.3g} ({}); on the link the final errors are "
                    "{:.4f} rad (SMC) and {:.4f} rad (PI), the static spring deflection `m1 g l1 / K` that neither "
                    "compensates. (Part 1)\n",
                    holds ? "holds" : "does not hold", it_smc, it_pi,
                    it_smc < it_pi ? fmt::format("{:.1f}× lower", it_pi / it_smc) : fmt::format("{:.1f}× higher", it_smc / it_pi),
                    num(d["smc"]["metrics"]["final_e_q"]), num(d["pi"]["metrics"]["final_e_q"]));
  // 2. The contest.
  const auto& k = s["contest"];
  // The entry of `entries` (a contest's or its link's) labelled `label`, or null.
  const auto by_label = [](const nlohmann::ordered_json& entries, const std::string& label) -> const nlohmann::ordered_json* {
    for (const auto& e : entries)
      if (e["label"] == label) return &e;
    return nullptr;
  };
  const auto entry = [&](const std::string& label) { return by_label(k["entries"], label); };
  const auto pct = [&](const nlohmann::ordered_json& p) {
    return fmt::format("{:.1f} % [{:.1f}, {:.1f}]", 100 * num(p["estimate"]), 100 * num(p["lo"]), 100 * num(p["hi"]));
  };
  const std::string best_pi = k["best"].value("pi", "");
  if (const auto* pi = entry(best_pi)) {
    md += fmt::format("- **The contest: every law under every design, on {:.0f} held-out plants with a load step.** The best "
                      "PI, {}, meets the spec on {} of the trackable draws (95 % CI) at a median cost of {:.4g}; against it, "
                      "each law's best design:",
                      num(k["draws"]), best_pi, pct((*pi)["p_spec"]), num((*pi)["median_cost"]));
    std::string duels;
    for (const auto& duel : k["duels"]) {
      const std::string a = duel["a"], b = duel["b"];
      if (b != best_pi) continue;
      const auto* x = entry(a);
      if (!x || k["best"].value(x->value("controller", std::string()), "") != a) continue;
      const auto& pd = duel["p_difference"];
      const auto& cr = duel["cost_ratio"];
      duels += fmt::format("{} {}: P(spec) {:+.1f} points [{:+.1f}, {:+.1f}]{}, ×{:.2f} [{:.2f}, {:.2f}] the median cost",
                           duels.empty() ? "" : ";", a, 100 * num(pd["estimate"]), 100 * num(pd["lo"]), 100 * num(pd["hi"]),
                           duel["p_significant"].get<bool>() ? "" : " (not significant)", num(cr["estimate"]), num(cr["lo"]),
                           num(cr["hi"]));
    }
    md += duels + fmt::format(". On {:.0f} of the trackable draws no design ranked on the motor meets the spec. (Part 5)\n", num(k["met_by_no_design"]));
  }
  // 3. The design decides.
  std::string nominal_text;
  for (const auto& e : k["entries"])
    if (e.value("available", false) && e.value("design", "") == "nominal" && e.value("controller", "") != "pi")
    {
      const auto* b = entry(k["best"].value(e.value("controller", std::string()), ""));
      nominal_text += fmt::format("{}{} {:.1f} % against {} {:.1f} %", nominal_text.empty() ? "" : ", ", e["label"].get<std::string>(),
                                  100 * num(e["p_spec"]["estimate"]), b ? (*b)["label"].get<std::string>() : "-",
                                  b ? 100 * num((*b)["p_spec"]["estimate"]) : 0.0);
    }
  if (!nominal_text.empty())
    md += fmt::format("- **The design matters as much as the law.** Tuned for the nominal cost alone, each sliding mode's "
                      "P(spec) against its best design's: {}. (Part 5)\n",
                      nominal_text);
  // 3b. On the link.
  if (k.contains("link") && k["link"]["top"].is_string()) {
    const auto& L = k["link"];
    const auto link_entry = [&](const std::string& label) { return by_label(L["entries"], label); };
    const auto* top = link_entry(L["top"].get<std::string>());
    const auto* pi = link_entry(L["best"].value("pi", ""));
    if (top && pi) {
      std::string laws;
      for (const char* law : {"pdg", "sfb", "composite"})
        if (const auto* e = link_entry(L["best"].value(law, "")))
          laws += fmt::format("{}{} {} (median `abs(final_e_q)` {:.2g} rad)", laws.empty() ? "" : ", ", (*e)["label"].get<std::string>(),
                              pct((*e)["p_spec"]), num((*e)["median_abs_final_e_q"]));
      // The top's duel against the best PI on the link, when the top is not the PI itself.
      std::string against;
      for (const auto& duel : L["duels"])
        if (duel["a"] == L["top"] && duel["b"] == L["best"].value("pi", "")) {
          const auto& pd = duel["p_difference"];
          against = fmt::format(" ({:+.1f} points [{:+.1f}, {:+.1f}], {}; ×{:.3g} the median link cost)", 100 * num(pd["estimate"]),
                                100 * num(pd["lo"]), 100 * num(pd["hi"]),
                                duel["p_significant"].get<bool>() ? "significant" : "not significant", num(duel["cost_ratio"]["estimate"]));
        }
      md += fmt::format("- **On the link, {} has the highest P(link spec).** Scored on the link (docs/model.md 12.7's cost, the spec "
                        "without its motor rule): P(link spec) {} at a median link cost of {:.4g}, against the best PI's on the link, "
                        "{}, {} at {:.4g} with a median `abs(final_e_q)` of {:.2g} rad{}. The link-side laws' best designs: {}. (Part 5)\n",
                        (*top)["label"].get<std::string>(), pct((*top)["p_spec"]), num((*top)["median_cost"]),
                        (*pi)["label"].get<std::string>(), pct((*pi)["p_spec"]), num((*pi)["median_cost"]),
                        num((*pi)["median_abs_final_e_q"]), against, laws.empty() ? std::string("none") : laws);
    }
  }
  // 3c. The arm on the link (part 6).
  if (s.contains("arm") && s["arm"].contains("link")) {
    const auto& A = s["arm"]["link"];
    const auto& nominal = A["nominal"];
    const auto& mc = A["monte_carlo"];
    if (nominal.contains("SFB tuned") && nominal.contains("PI tuned") && mc.contains("SFB tuned") && mc.contains("PI tuned") &&
        mc["SFB tuned"].contains("breaks") && mc["SFB tuned"]["breaks"].contains("peak_current")) {
      const auto final_errors = [&](const char* d) {
        const auto& joints = nominal[d]["metrics"]["joints"];
        std::string text;
        for (const auto& j : joints) text += fmt::format("{}{:.2g}", text.empty() ? "" : " and ", num(j["final_e_q"]));
        return text;
      };
      const auto vibration = [&](const char* d) { return num(nominal[d]["metrics"]["metrics"]["residual_vibration"]); };
      nlohmann::ordered_json sfb_duel;
      for (const auto& d : A["duels"])
        if (d["a"] == "SFB tuned") sfb_duel = d;
      const auto& pd = sfb_duel["p_difference"];
      const auto& cr = sfb_duel["cost_ratio"];
      md += fmt::format("- **On the arm, the link-side SFB brings both links to their targets.** Tuned on the link (docs/model.md "
                        "12.9), it ends the move with link errors of {} rad and a residual vibration of {:.2g} rad (the "
                        "motor-tuned PI: {} rad, and {:.2g} rad); on {:.0f} draws its median link cost is ×{:.3g} [{:.3g}, "
                        "{:.3g}] the PI's, but its P(link spec), {}, against the PI's {}, is {:+.1f} points [{:+.1f}, {:+.1f}]{}: "
                        "{:.0f} and {:.0f} of the draws break the drive's current limit `peak_current <= {:g}`, which designs "
                        "tuned on the nominal plant use in full. The highest P(link spec) on the arm is {}'s, {}. (Part 6)\n",
                        final_errors("SFB tuned"), vibration("SFB tuned"), final_errors("PI tuned"), vibration("PI tuned"),
                        num(A["draws"]), num(cr["estimate"]), num(cr["lo"]), num(cr["hi"]), pct(mc["SFB tuned"]["p_spec"]),
                        pct(mc["PI tuned"]["p_spec"]), 100 * num(pd["estimate"]), 100 * num(pd["lo"]), 100 * num(pd["hi"]),
                        num(pd["lo"]) > 0 || num(pd["hi"]) < 0 ? "" : " (not significant)",
                        num(mc["SFB tuned"]["breaks"]["peak_current"]), num(mc["PI tuned"]["breaks"]["peak_current"]),
                        num(A["peak_current_bound"]), A["top"].get<std::string>(), pct(mc[A["top"].get<std::string>()]["p_spec"]));
    }
  }
  // 4. Identification.
  double worst_id = 0.0, worst_datasheet = 0.0;
  for (const auto& [name, p] : s["identification"]["parameters"].items()) {
    worst_id = std::max(worst_id, std::abs(num(p["identified"]) / num(p["true"]) - 1));
    worst_datasheet = std::max(worst_datasheet, std::abs(num(p["datasheet"]) / num(p["true"]) - 1));
  }
  md += fmt::format("- **Identification recovers the plant.** From one logged experiment on a plant up to {:.0f} % off its "
                    "datasheet, every identified parameter is within {:.2g} % of the truth. (Part 3)\n",
                    100 * worst_datasheet, 100 * worst_id);
  // 5. The three-phase drive.
  const auto& tp = s["three_phase"];
  if (tp.contains("SMC, tuned") && tp.contains("PI, tuned")) {
    const auto itae = [&](const char* design, const char* plant) { return num(tp[design][plant]["metrics"]["itae_theta"]); };
    // "x times better / worse" by the ratio itself.
    const auto against = [](double smc, double pi) {
      return smc <= pi ? fmt::format("{:.3g}× better than the PI's", pi / smc) : fmt::format("{:.3g}× worse than the PI's", smc / pi);
    };
    const double dc = itae("SMC, tuned", "dc_equivalent") / itae("PI, tuned", "dc_equivalent");
    const double averaged = itae("SMC, tuned", "averaged") / itae("PI, tuned", "averaged");
    md += fmt::format("- **On a three-phase drive{}.** Run unchanged on the BLDC drive (Hall commutation), the tuned SMC's "
                      "`itae_theta` is {} on the DC-equivalent winding, {:.3g}× its DC-equivalent value and {} under the "
                      "averaged current PI, and {} under hysteresis current control. (Part 7)\n",
                      (dc < 1) != (averaged < 1) ? " the ranking flips" : "", against(itae("SMC, tuned", "dc_equivalent"), itae("PI, tuned", "dc_equivalent")),
                      itae("SMC, tuned", "averaged") / itae("SMC, tuned", "dc_equivalent"),
                      against(itae("SMC, tuned", "averaged"), itae("PI, tuned", "averaged")),
                      against(itae("SMC, tuned", "hysteresis"), itae("PI, tuned", "hysteresis")));
  }
  md += contest_figure(folder, k["entries"], "contest", "", "spec", "cost");
  if (k.contains("link") && k["link"].contains("entries"))
    md += contest_figure(folder, k["link"]["entries"], "contest_link", " on the link", "link spec", "link cost");
  md += "Each finding's numbers are in `study.json` (`defaults`, `contest`, `arm`, `identification`, `three_phase`); the parts "
        "below give the tables, the figures and the reasoning.\n\n";
  return md;
}

// Part 6's link-side control (docs/model.md 12.9): the arm's config with the link cost of 12.7, the
// spec's current bound as a tuning constraint (a link-tuned design drives the current to its limit,
// and the current loop's overshoot past it would fail the spec on the nominal plant), and the spec
// without its motor rule itae_theta (the link spec of part 5).
Config arm_link_config(const Config& arm) {
  Config c = arm;
  c.tuning.weights = *TuningSpec::named_weights("link");
  c.tuning.constraints[metric_index("peak_current")] = arm.robustness.spec[metric_index("peak_current")];  // unset: none
  c.robustness.spec[metric_index("itae_theta")].reset();
  return c;
}

struct ArmLinkPart {
  std::string md;
  nlohmann::ordered_json json;
  bool ok = true;           // every nominal run finished
  bool interrupted = false;
};

// SFB, PDG and Composite tuned on the arm on the link (`link`: arm_link_config), beside part 6's PI and SMC
// (tuned on the motor, `motor_designs`), every design scored on the link: on the nominal plant and
// on the arm's draws, with percentile-bootstrap intervals for P(link spec) and SFB's duel with the PI.
ArmLinkPart arm_link_section(const report::OutputFolder& folder, const Config& link,
                             const std::vector<std::pair<std::string, Scenario>>& motor_designs, const nlohmann::ordered_json& prov,
                             const std::vector<std::string>& header, const std::atomic<bool>* stop) {
  ArmLinkPart out;
  struct Design {
    std::string label, tuned_on;
    Scenario scenario;
    SimResult run;
  };
  std::vector<Design> designs;
  for (const auto& [label, sc] : motor_designs) designs.push_back({label, "motor (part 6)", sc, {}});
  for (const ControllerKind c : {kind_of<StateFeedback>(), kind_of<PdGravity>(), kind_of<Composite>()}) {
    const tuning::Problem problem(link, c, false);
    const tuning::TuneResult r = tuning::tune(problem, stop);
    if (stop && stop->load()) return out.interrupted = true, out;
    const std::string name = to_string(c);
    report::write_tune_outputs(folder, "arm/tuning/" + name, problem, r, link, prov, header);
    designs.push_back({display_name(c) + " tuned", "link", problem.scenario_with(r.gains), {}});
    out.json["tuning"][name] = {{"cost", r.best.cost}, {"evaluations", r.evaluations()}, {"status", tuning::to_string(r.status)}};
  }
  const auto link_cost = [&](const SimResult& r) {
    return weighted_cost(r.metrics, r.status == RunStatus::Ok, r.t_stop, link.scenario.simulation.t_end, link.tuning.weights);
  };
  std::string table =
      "| design | tuned on | link cost | `itae_q` [rad s²] | `final_e_q` joint 1, 2 [rad] | `residual_vibration` joint 1, 2 "
      "[rad] | `tv_voltage` [V] | `peak_current` [A] |\n|---|---|---:|---:|---:|---:|---:|---:|\n";
  std::vector<robustness::Candidate> candidates;
  for (Design& d : designs) {
    d.run = simulate(d.scenario, {1});
    out.ok = out.ok && d.run.status == RunStatus::Ok;
    if (d.tuned_on == "link") report::write_run(folder, "arm/tuned/" + to_string(d.scenario.controller), d.scenario, d.run, prov, header);
    const auto& j = d.run.joint_metrics;
    table += fmt::format("| {} | {} | {:.4g} | {:.4g} | {:.3g}, {:.3g} | {:.3g}, {:.3g} | {:.4g} | {:.4g} |\n", d.label, d.tuned_on,
                         link_cost(d.run), d.run.metrics.itae_q, j[0].final_e_q, j[1].final_e_q, j[0].residual_vibration,
                         j[1].residual_vibration, d.run.metrics.tv_voltage, d.run.metrics.peak_current);
    out.json["nominal"][d.label] = {{"tuned_on", d.tuned_on}, {"link_cost", link_cost(d.run)}, {"metrics", report::metrics_json(d.scenario, d.run)}};
    candidates.push_back({to_string(d.scenario.controller) + "_tuned", d.scenario});
  }
  const robustness::Analysis rob = robustness::analyse(candidates, link, stop);
  if (stop && stop->load()) return out.interrupted = true, out;
  report::write_robustness_report(folder, "arm/robustness_link", candidates, rob, link, prov, header,
                                  "Robustness of the two-link arm on the link");
  // Per design: its draws' verdicts and costs, P(link spec) with its interval, the median final error.
  constexpr int kResamples = 2000;
  constexpr std::uint64_t kSeed = 612;  // part 6's own bootstrap seeds (part 5's are apart)
  std::vector<std::vector<char>> met(designs.size());
  std::vector<std::vector<double>> cost(designs.size());
  // Each rule of the spec apart: how many draws break it (a run that did not finish breaks every one).
  std::vector<std::size_t> rules;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (link.robustness.spec[i]) rules.push_back(i);
  const auto breaks = [&](const robustness::Outcome& o, std::size_t i) {
    double value = o.metrics.*kMetricInfo[i].member;
    if (kMetricInfo[i].name == "final_e_q") value = std::abs(value);  // spec_margin's rule
    return o.status != RunStatus::Ok || !(value <= *link.robustness.spec[i]);
  };
  std::string mc = "| design | P(link spec) [95 % CI] |";
  for (std::size_t i : rules) mc += fmt::format(" breaks `{}` |", kMetricInfo[i].name);
  mc += " median link cost | 95 % link cost | median `abs(final_e_q)` [rad] | diverged |\n|---|---:|";
  for (std::size_t r = 0; r < rules.size(); ++r) mc += "---:|";
  mc += "---:|---:|---:|---:|\n";
  for (std::size_t c = 0; c < designs.size(); ++c) {
    std::vector<double> finals;
    long diverged = 0;
    for (const robustness::Outcome& o : rob.monte_carlo[c]) {
      met[c].push_back(o.meets_spec() ? 1 : 0);
      cost[c].push_back(o.cost);
      finals.push_back(std::abs(o.metrics.final_e_q));
      diverged += o.status != RunStatus::Ok;
    }
    const Interval p = bootstrap_probability(met[c], kResamples, kSeed + c);
    std::sort(finals.begin(), finals.end());
    const double median_final = finals.empty() ? Interval::kNone : finals[finals.size() / 2];
    mc += fmt::format("| {} | {:.1f} % [{:.1f}, {:.1f}] |", designs[c].label, 100 * p.estimate, 100 * p.lo, 100 * p.hi);
    nlohmann::ordered_json broken = nlohmann::ordered_json::object();
    for (std::size_t i : rules) {
      long n = 0;
      for (const robustness::Outcome& o : rob.monte_carlo[c]) n += breaks(o, i);
      mc += fmt::format(" {} |", n);
      broken[std::string(kMetricInfo[i].name)] = n;
    }
    mc += fmt::format(" {:.4g} | {:.4g} | {:.3g} | {} |\n", rob.cost_summary[c].p50, rob.cost_summary[c].p95, median_final, diverged);
    out.json["monte_carlo"][designs[c].label] = {{"p_spec", {{"estimate", p.estimate}, {"lo", p.lo}, {"hi", p.hi}}},
                                                 {"median_cost", rob.cost_summary[c].p50},
                                                 {"p95_cost", rob.cost_summary[c].p95},
                                                 {"median_abs_final_e_q", median_final},
                                                 {"diverged", diverged},
                                                 {"breaks", broken}};
  }
  double peak_of_all = 0.0;  // the largest peak current of any design on any draw that finished
  for (const auto& draws : rob.monte_carlo)
    for (const robustness::Outcome& o : draws)
      if (o.status == RunStatus::Ok) peak_of_all = std::max(peak_of_all, o.metrics.peak_current);
  // Each link-tuned design against the PI (index 0), paired over the same draws; SFB's (index 2)
  // seeds as they were when it was the only duel.
  std::string duels = "| against the PI | P(link spec) difference, points [95 % CI] | median link cost ratio [95 % CI] |\n|---|---:|---:|\n";
  out.json["duels"] = nlohmann::ordered_json::array();
  for (std::size_t c = 2; c < designs.size(); ++c) {
    const std::uint64_t seed = c == 2 ? kSeed + 100 : kSeed + 100 + 2 * c;
    const Interval dp = bootstrap_probability_difference(met[c], met[0], kResamples, seed);
    const Interval ratio = bootstrap_median_ratio(cost[c], cost[0], kResamples, seed + 1);
    const bool significant = dp.lo > 0 || dp.hi < 0;
    duels += fmt::format("| {} | {:+.1f} [{:+.1f}, {:+.1f}]{} | ×{:.3g} [{:.3g}, {:.3g}] |\n", designs[c].label, 100 * dp.estimate,
                         100 * dp.lo, 100 * dp.hi, significant ? "" : " (not significant)", ratio.estimate, ratio.lo, ratio.hi);
    out.json["duels"].push_back({{"a", designs[c].label}, {"b", designs[0].label},
                                 {"p_difference", {{"estimate", dp.estimate}, {"lo", dp.lo}, {"hi", dp.hi}}},
                                 {"p_significant", significant},
                                 {"cost_ratio", {{"estimate", ratio.estimate}, {"lo", ratio.lo}, {"hi", ratio.hi}}}});
  }
  // The design with the highest P(link spec) (the first of equals).
  std::size_t top = 0;
  for (std::size_t c = 1; c < designs.size(); ++c)
    if (out.json["monte_carlo"][designs[c].label]["p_spec"]["estimate"].get<double>() >
        out.json["monte_carlo"][designs[top].label]["p_spec"]["estimate"].get<double>())
      top = c;
  out.json["top"] = designs[top].label;
  out.json["draws"] = rob.samples.size();
  const std::optional<double> current_bound = link.tuning.constraints[metric_index("peak_current")];
  out.json["peak_current_bound"] = report::json_number(current_bound.value_or(Interval::kNone));
  // Whether the current rule is, for every design, the one broken on the most draws.
  bool current_rule_leads = current_bound.has_value();
  for (const auto& [label, entry] : out.json["monte_carlo"].items()) {
    const auto& b = entry["breaks"];
    if (!b.contains("peak_current")) continue;
    for (const auto& [rule, n] : b.items()) current_rule_leads = current_rule_leads && n.get<long>() <= b["peak_current"].get<long>();
  }
  const std::string spec = spec_rules_text(link.robustness);
  out.md = fmt::format(
      "### Link-side control on the arm\n\n"
      "The arm forms of docs/model.md 12.9: **SFB** (the flat inverse of the whole nominal arm, each joint's LQR on the "
      "arm's mass-matrix diagonal and gravity stiffness at the targets), **PDG** (the quasi-static inverse with the "
      "whole arm's gravity) and **Composite** (the rigid arm's computed torque at the measured angles), each tuned on the "
      "arm with the link cost of 12.7 (`{}`){} ({} starts; `arm/tuning/sfb/`, `arm/tuning/pdg/`, `arm/tuning/composite/`), "
      "beside the PI and SMC above, tuned on the motor. True plant = nominal model:\n\n{}\n"
      "![SFB on the arm](arm/tuning/sfb/response.svg)\n\n"
      "On the same {} draws, scored on the link: the link cost, and the spec without its motor rule, {} "
      "([report](arm/robustness_link/report.html), [md](arm/robustness_link/report.md)). The counts are the draws that "
      "break each rule:\n\n{}\n"
      "Each link-side design against the PI over the same draws (95 % paired bootstrap):\n\n{}\n"
      "{} has the highest P(link spec). These designs are tuned on the nominal arm alone, and the draws move the links' "
      "masses and inertias{}.\n\n",
      weights_text(link.tuning.weights),
      current_bound ? fmt::format(" under the spec's `peak_current <= {:g}` as a constraint", *current_bound) : std::string(),
      link.tuning.starts, table, rob.samples.size(), spec, mc, duels, designs[top].label,
      current_bound && current_rule_leads
          ? fmt::format(": the rule every design breaks most often is `peak_current <= {:g}`, the drive's own limit `drive.Imax`, "
                        "which a design that uses the whole current reaches on the heavier draws (the current loop overshoots "
                        "it, up to {:.4g} A here)",
                        *current_bound, peak_of_all)
          : std::string());
  return out;
}

// Part 7: designs made on the DC-equivalent winding of section 1 (the paper's gains and part 2's
// tuned ones), run on the three-phase drive of docs/model.md section 11 (Hall commutation, the
// inverter's diodes) under averaged and under hysteresis current control, true plant = nominal.
// `designs`: the paper's PI and SMC, then the tuned PI and SMC.
std::string three_phase_section(const report::OutputFolder& folder, const Config& config,
                                const std::vector<std::pair<std::string, Scenario>>& designs, nlohmann::ordered_json& out) {
  struct Plant {
    const char* label;
    const char* key;
    bool bldc;
    CurrentControl control;
  };
  const Plant plants[] = {{"DC-equivalent (section 1)", "dc_equivalent", false, CurrentControl::Averaged},
                          {"three-phase, averaged", "averaged", true, CurrentControl::Averaged},
                          {"three-phase, hysteresis", "hysteresis", true, CurrentControl::Hysteresis}};
  const auto& w = config.tuning.weights;
  const std::size_t i_tv = metric_index("tv_voltage");
  std::string table =
      "| design | plant | cost | itae_theta [rad s²] | final_e_q [rad] | tv_voltage [V] | torque_ripple6 [N m] | "
      "speed_ripple6 [rad/s] | switching [kHz] |\n"
      "|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  std::vector<std::array<double, 3>> itae(designs.size()), tv_share(designs.size());
  std::string itae_csv = "# design,dc_equivalent,averaged,hysteresis (itae_theta, rad s^2)\n";
  // The last design's torque near peak speed on each plant (the DC-equivalent's: Kt I).
  const double t0 = 0.5 * config.scenario.trajectory.tf - 0.01, t1 = t0 + 0.02;
  std::vector<std::array<double, 4>> torque;
  out = nlohmann::ordered_json::object();
  for (std::size_t d = 0; d < designs.size(); ++d) {
    const auto& [label, base] = designs[d];
    for (std::size_t p = 0; p < 3; ++p) {
      Scenario s = base;
      s.bldc.enabled = plants[p].bldc;
      s.inverter.current_control = plants[p].control;
      const bool last = d + 1 == designs.size();
      const SimResult r = simulate(s, {last ? 1L : 0L});
      const bool ok = r.status == RunStatus::Ok;
      const double cost = weighted_cost(r.metrics, ok, r.t_stop, s.simulation.t_end, w);
      const Metrics& m = r.metrics;
      const auto drive_cell = [&](double v) { return r.drive ? fmt::format("{:.4g}", v) : std::string("-"); };
      table += fmt::format("| {} | {} | {:.4g} | {:.4g} | {:.4g} | {:.4g} | {} | {} | {} |\n", label, plants[p].label, cost,
                           m.itae_theta, m.final_e_q, m.tv_voltage, drive_cell(r.drive ? r.drive->torque_ripple6 : 0.0),
                           drive_cell(r.drive ? r.drive->speed_ripple6 : 0.0),
                           r.drive && r.drive->switch_count > 0 ? fmt::format("{:.1f}", r.drive->f_sw_mean / 1e3) : std::string("-"));
      itae[d][p] = ok ? m.itae_theta : std::numeric_limits<double>::quiet_NaN();
      tv_share[d][p] = cost > 0 ? w[i_tv] * m.tv_voltage / cost : 0.0;
      if (last) {
        for (std::size_t k = 0, row = 0; k < r.log.size(); ++k) {
          const LogRow& x = r.log[k];
          if (x.t < t0 || x.t > t1) continue;
          if (p == 0) torque.push_back({x.t, s.plant[0].Kt * x.I, 0.0, 0.0});
          else if (row < torque.size()) torque[row][p + 1] = r.phase_log[k].Te;
          ++row;
        }
      }
      nlohmann::ordered_json j = report::metrics_json(s, r);
      j["cost"] = cost;
      out[label][plants[p].key] = j;
    }
    itae_csv += fmt::format("\"{}\",{},{},{}\n", label, itae[d][0], itae[d][1], itae[d][2]);
  }
  folder.write("three_phase/itae.csv", itae_csv);
  std::string torque_csv = "t,dc_equivalent,averaged,hysteresis\n";
  for (const auto& row : torque) torque_csv += fmt::format("{},{},{},{}\n", row[0], row[1], row[2], row[3]);
  folder.write("three_phase/torque.csv", torque_csv);
  const std::string& last_label = designs.back().first;
  const std::string script = report::gnuplot_terminal(900, 380) +
      "set datafile separator ','\nset output 'three_phase/itae.svg'\n"
      "set title 'Motor-side tracking (itae\\_theta) of each design on each plant'\nset style data histograms\n"
      "set style histogram clustered gap 1\nset style fill solid 0.8 border -1\nset boxwidth 0.9\nset logscale y\n"
      "set ylabel 'itae\\_theta [rad s^2] (log)'\nset format y '10^{%L}'\nset key inside top left\nset grid ytics\n"
      "plot 'three_phase/itae.csv' using 2:xtic(1) title 'DC-equivalent (section 1)' lc rgb '#4477aa', "
      "'' using 3 title 'three-phase, averaged current PI' lc rgb '#ee6677', "
      "'' using 4 title 'three-phase, hysteresis' lc rgb '#228833'\n"
      "unset logscale y\nset format y '%g'\nset style data lines\n" + report::gnuplot_terminal(900, 380) +
      fmt::format("set output 'three_phase/torque.svg'\nset title '{}: electromagnetic torque near peak speed'\n"
                  "set xlabel 't [s]'\nset ylabel 'torque [N m]'\n"
                  "plot 'three_phase/torque.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#4477aa' title 'DC-equivalent: K_t I', "
                  "'' skip 1 using 1:3 with lines lw 1.5 lc rgb '#ee6677' title 'three-phase, averaged: T_e', "
                  "'' skip 1 using 1:4 with lines lw 1 lc rgb '#228833' title 'three-phase, hysteresis: T_e'\n",
                  last_label);
  const bool drawn = report::run_gnuplot(folder.staging(), "three_phase/figures.gp", script);
  // What the drive does to each controller's tuned design (designs 2 and 3: PI, SMC), and to their order.
  const auto ratio = [&](std::size_t d, std::size_t p) { return itae[d][p] / itae[d][0]; };
  const auto order = [&](std::size_t p) {
    const double r = itae[3][p] / itae[2][p];  // tuned SMC against tuned PI
    return r < 1 ? fmt::format("the SMC {:.3g} times better than the PI", 1 / r) : fmt::format("the SMC {:.3g} times worse than the PI", r);
  };
  std::string md = fmt::format(
      "## 7. The designs on a three-phase drive\n\n"
      "Every design above was made on section 1's motor, a DC-equivalent winding. Here the paper's gains and part 2's "
      "tuned gains run, unchanged, on the three-phase BLDC drive of docs/model.md section 11 (the same motor split into "
      "phases: {} pole pairs, 120° trapezoidal back-EMF, Hall six-step commutation, a two-level inverter whose outgoing "
      "phase freewheels through a diode), under the averaged current PI and under hysteresis current control (band "
      "{:g} A), true plant = nominal model.\n\n"
      "**What changes**: the tuned SMC's motor-side tracking (`itae_theta`) is {:.3g} times its DC-equivalent value "
      "on the averaged drive and {:.3g} times with hysteresis; the tuned PI's {:.3g} and {:.3g} times. Tuned designs "
      "compared, {} on the DC-equivalent, {} on the averaged drive, and {} with hysteresis.\n\n",
      config.scenario.bldc.p, config.scenario.inverter.band, ratio(3, 1), ratio(3, 2), ratio(2, 1), ratio(2, 2), order(0),
      order(1), order(2));
  if (drawn) md += "![itae_theta per design and plant](three_phase/itae.svg)\n\n![torque](three_phase/torque.svg)\n\n";
  else md += "(gnuplot was not available: run `gnuplot three_phase/figures.gp` to draw the figures.)\n\n";
  md += fmt::format(
      "The same cost as part 2, on each plant:\n\n{}\n"
      "Reading: the drive dips the torque at every commutation (with pair sensing the current loop sees the pair current "
      "drop and answers with a voltage burst); a design that holds the motor angle stiffly through its boundary layer "
      "passes the dips on to it, and hysteresis control, far faster than the 500 Hz current PI, shrinks them. The "
      "cost's `tv_voltage` term counts each commutation's voltage transient and, with hysteresis, the switching "
      "quantisation of the sample-mean voltage: for {} it is {:.0f} % of the cost on the DC-equivalent, {:.0f} % "
      "averaged and {:.0f} % with hysteresis, so on the three-phase plant the cost ranks the designs by their voltage "
      "activity; `itae_theta` is the paper's measure. `fjtune tune` with `plant.bldc.enabled = true` says so, and "
      "`tuning.bldc = \"dc_equivalent\"` searches on the DC-equivalent and scores on the drive.\n\n",
      table, last_label, 100 * tv_share.back()[0], 100 * tv_share.back()[1], 100 * tv_share.back()[2]);
  return md;
}

}  // namespace

Outcome run(const Config& config, const report::OutputFolder& folder, const nlohmann::ordered_json& prov,
            const std::vector<std::string>& header, const Hooks& hooks) {
  const auto stopped = [&] { return hooks.stop && hooks.stop->load(); };
  const auto progress = [&](const std::string& line) {
    if (hooks.progress) hooks.progress(line);
  };
  Outcome outcome;
  folder.write("config.toml", to_toml(config, header));

  // 1. At the defaults.
  Scenario pi = config.scenario, smc = config.scenario;
  pi.controller = kind_of<CascadePi>();
  smc.controller = kind_of<SlidingMode>();
  const Pair defaults = run_pair(pi, smc);
  std::vector<std::string> figures_1, figures_2;
  std::string md = "# fjtune study: PI against sliding-mode control\n\n";
  md += "Generated by `fjtune study` (`make study`). The resolved configuration is `config.toml`; each "
        "run's folder holds its `metrics.json` and `config.toml` (its `trajectory.csv` is not committed).\n\n";
  md += "## 1. Both controllers at the model's defaults (docs/model.md), true plant = nominal model\n\n";
  md += write_comparison(folder, "", defaults, prov, header, report::spec_bounds(config.robustness), figures_1);
  nlohmann::ordered_json summary = {
      {"provenance", prov},
      {"status", "ok"},
      {"defaults", {{"pi", report::metrics_json(defaults.pi, defaults.r_pi)}, {"smc", report::metrics_json(defaults.smc, defaults.r_smc)}}},
      {"claim", {{"statement", "SMC converges more precisely than PI (motor-side ITAE)"},
                 {"holds_at_defaults", defaults.r_smc.metrics.itae_theta < defaults.r_pi.metrics.itae_theta}}},
      {"figures", figures_1}};
  // Ctrl-C: what is complete is written, marked interrupted, and the rest skipped.
  auto write_report = [&] {
    folder.write("report.md", md);
    const report::HtmlPage page = report::markdown_to_html(md, folder.staging(), "fjtune study: PI against sliding-mode control");
    folder.write("report.html", page.html);
    for (const std::string& m : page.missing) fmt::print(stderr, "warning: report.html: figure {} is missing\n", m);
  };
  auto interrupted_after = [&](int part) {
    md += fmt::format("**Interrupted** after part {}: the parts after it were not run.\n", part);
    summary["status"] = "interrupted";
    summary["completed_parts"] = part;
    write_report();
    folder.write("study.json", summary.dump(2) + "\n");
    outcome.completed_parts = part;
    return outcome;
  };
  if (stopped()) return interrupted_after(1);

  // 2. Tuned on the nominal model, the same cost for both.
  progress("study: tuning PI and SMC on the nominal model ...");
  const tuning::Problem problem_pi(config, kind_of<CascadePi>(), false), problem_smc(config, kind_of<SlidingMode>(), false);
  const tuning::TuneResult tuned_pi = tuning::tune(problem_pi, hooks.stop);
  const tuning::TuneResult tuned_smc = tuning::tune(problem_smc, hooks.stop);
  if (stopped()) return interrupted_after(1);  // part 2 is not complete: nothing of it is written
  report::write_tune_outputs(folder, "tuning/pi", problem_pi, tuned_pi, config, prov, header);
  report::write_tune_outputs(folder, "tuning/smc", problem_smc, tuned_smc, config, prov, header);
  const Pair tuned = run_pair(problem_pi.scenario_with(tuned_pi.gains), problem_smc.scenario_with(tuned_smc.gains));
  std::string cost_text;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (config.tuning.weights[i] > 0)
      cost_text += fmt::format("{}{:g} · {}", cost_text.empty() ? "" : " + ", config.tuning.weights[i], kMetricInfo[i].name);
  md += fmt::format("## 2. Both controllers tuned on the nominal model\n\nThe same cost for both, `{}`, minimised by "
                    "`fjtune tune` ({}, {} starts; `tuning/pi/`, `tuning/smc/` hold each search: gains.json, "
                    "history.csv, convergence.svg, response.svg).\n\n{}\n",
                    cost_text, tuned_pi.algorithm, tuned_pi.starts, tuning_table(problem_pi, tuned_pi, problem_smc, tuned_smc));
  md += write_comparison(folder, "tuned", tuned, prov, header, report::spec_bounds(config.robustness), figures_2);
  md += loop_section(folder, {{"PI", defaults.pi}, {"SMC", defaults.smc}, {"PI tuned", tuned.pi}, {"SMC tuned", tuned.smc}}, summary);
  folder.write("metrics.md", report::metrics_table({"PI", "SMC", "PI tuned", "SMC tuned"},
                                                   {defaults.r_pi.metrics, defaults.r_smc.metrics, tuned.r_pi.metrics, tuned.r_smc.metrics}, true));
  summary["tuned"] = {{"pi", report::metrics_json(tuned.pi, tuned.r_pi)}, {"smc", report::metrics_json(tuned.smc, tuned.r_smc)}};
  summary["claim"]["holds_when_tuned"] = tuned.r_smc.metrics.itae_theta < tuned.r_pi.metrics.itae_theta;
  if (stopped()) return interrupted_after(2);
  // 3. Identification on a mismatched plant, and what it buys the tuning.
  progress("study: identification experiment and fit ...");
  folder.write("identification/experiment.toml", kExperimentToml);
  const Config exp_config = load_config_text(kExperimentToml, "identification/experiment.toml");
  const Scenario& exp = exp_config.scenario;
  const SimResult exp_run = simulate(exp, {1, true});
  const std::string exp_csv = report::experiment_csv(exp_run, exp.experiment.log_q);
  folder.write("identification/experiment.csv", exp_csv);
  std::istringstream exp_in(exp_csv);
  const identification::ExperimentLog log = identification::read_log(exp_in, "identification/experiment.csv");
  if (hooks.route_solver_diagnostics) hooks.route_solver_diagnostics(folder.staged("identification/solver.log"));
  identification::IdentifyOptions id_options;
  id_options.should_stop = stopped;
  const identification::IdentifyResult ident = identification::identify(log, exp.nominal[0], id_options);
  const bool id_plotted = report::write_identify_outputs(folder, "identification", log, id_options, ident, exp.plant[0], exp_config,
                                                         prov, header, stopped());
  if (stopped()) return interrupted_after(2);
  progress("study: tuning on the identified model and on the truth ...");
  std::vector<std::pair<ControllerKind, std::vector<Design>>> round_trip;
  for (const auto& [c, tuned_datasheet] : {std::pair{kind_of<CascadePi>(), &tuned_pi}, std::pair{kind_of<SlidingMode>(), &tuned_smc}}) {
    std::vector<Design> designs;
    designs.push_back(design_on("the datasheet (part 2)", config, c, config.scenario.nominal[0], exp.plant[0], hooks.stop, tuned_datasheet));
    designs.push_back(design_on("the identified model", config, c, ident.identified, exp.plant[0], hooks.stop));
    designs.push_back(design_on("the true plant (reference)", config, c, exp.plant[0], exp.plant[0], hooks.stop));
    round_trip.emplace_back(c, std::move(designs));
  }
  std::string mismatch;
  for (int i : ident.free_index) {
    const double nom = exp.nominal[0].*kParamInfo[i].member, tru = exp.plant[0].*kParamInfo[i].member;
    mismatch += fmt::format("{}`{}` {:+.0f} %", mismatch.empty() ? "" : ", ", kParamInfo[i].name, 100 * (tru / nom - 1));
  }
  std::string fit_text;
  for (const identification::ChannelFit& f : ident.fit)
    fit_text += fmt::format("{}`{}` {:.3g} (noise {:.3g})", fit_text.empty() ? "" : ", ", f.name, f.rms, f.noise_std);
  md += fmt::format(
      "## 3. Identification on a plant that differs from the datasheet\n\n"
      "The experiment of `identification/experiment.toml` (= `configs/experiment.toml`): a true plant off the "
      "datasheet by {}; four moves in 3 s under the PI with a ±{:g} A PRBS dither on `I*`, logged at {:g} kHz "
      "through a {:g}-count motor encoder, a {:g}-count link encoder, current noise {:g} A and speed noise {:g} rad/s. "
      "`fjtune identify` started from the datasheet (equation error, then the Ceres output-error fit with "
      "{} shooting segments) and took {:.1f} s ({}, {} iterations):\n\n{}\n"
      "RMS residuals: {}. The last column is the error in standard errors: the standard errors are honest "
      "(the tests check this over several seeds). {}\n\n"
      "![fit](identification/fit.svg)\n\n"
      "What identification buys: each controller tuned (the cost of part 2) on the datasheet, on the identified model "
      "and on the true plant, then run on the true plant with that model as its nominal one:\n\n{}\n",
      mismatch, exp.experiment.prbs_amplitude, 1e-3 / exp.simulation.Ts, exp.sensors.motor_counts, exp.sensors.link_counts,
      exp.sensors.current_noise_std, exp.sensors.speed_noise_std, ident.solver.segments, ident.solver.time_s,
      ident.solver.termination, ident.solver.iterations, report::identification_table(ident, exp.plant[0], true), fit_text,
      ident.warnings.empty() ? std::string("No warnings.")
                             : "Warnings: " + fmt::format("{}", fmt::join(ident.warnings, "; ")) + ".",
      round_trip_table(round_trip));
  if (!id_plotted) md += "(gnuplot was not available: run `gnuplot fit.gp` in `identification/` to draw the fit.)\n\n";
  // 4. Robustness: the paper's and the datasheet-tuned gains around the datasheet; the gains tuned
  // on the identified model around the identified model. The same uncertainty, seed and spec.
  progress("study: robustness analyses ...");
  auto candidate = [&](const std::string& label, const Scenario& base, ControllerKind c, const std::vector<double>* gains) {
    robustness::Candidate k{label, base};
    k.scenario.controller = c;
    if (gains) {
      const std::vector<GainInfo> infos = gains_of(c);
      for (std::size_t i = 0; i < infos.size(); ++i) gain(k.scenario, infos[i]) = (*gains)[i];
    }
    return k;
  };
  const std::vector<robustness::Candidate> datasheet_candidates{
      candidate("pi_paper", config.scenario, kind_of<CascadePi>(), nullptr),
      candidate("smc_paper", config.scenario, kind_of<SlidingMode>(), nullptr),
      candidate("pi_tuned", config.scenario, kind_of<CascadePi>(), &tuned_pi.gains),
      candidate("smc_tuned", config.scenario, kind_of<SlidingMode>(), &tuned_smc.gains)};
  Scenario identified_base = config.scenario;
  identified_base.plant[0] = identified_base.nominal[0] = ident.identified;
  identified_base.plant[0].N = identified_base.nominal[0].N = config.scenario.plant[0].N;
  const std::vector<robustness::Candidate> identified_candidates{
      candidate("pi_identified", identified_base, kind_of<CascadePi>(), &round_trip[0].second[1].tuned.gains),
      candidate("smc_identified", identified_base, kind_of<SlidingMode>(), &round_trip[1].second[1].tuned.gains)};
  const robustness::Analysis rob_datasheet = robustness::analyse(datasheet_candidates, config, hooks.stop);
  const robustness::Analysis rob_identified = robustness::analyse(identified_candidates, config, hooks.stop);
  if (stopped()) return interrupted_after(3);
  const report::RobustnessReport rep_datasheet = report::write_robustness_report(folder, "robustness/datasheet", datasheet_candidates, rob_datasheet,
                                                                 config, prov, header, "Robustness around the datasheet");
  const report::RobustnessReport rep_identified = report::write_robustness_report(folder, "robustness/identified", identified_candidates,
                                                                  rob_identified, config, prov, header,
                                                                  "Robustness around the identified model");
  md += fmt::format(
      "## 4. Robustness to parameter error\n\n"
      "The true plant is `nominal × (1 + delta)` with the default uncertainty ({} draws, seed {}; the box and "
      "distributions are in [`robustness/datasheet/report.md`](robustness/datasheet/report.md)), the spec is {}. "
      "Around the datasheet, with the paper's gains and the gains tuned on it in part 2: "
      "[report](robustness/datasheet/report.html) ([md](robustness/datasheet/report.md)); around the identified "
      "model, with the gains tuned on it in part 3: [report](robustness/identified/report.html) "
      "([md](robustness/identified/report.md)).\n\n",
      rob_datasheet.samples.size(), config.uncertainty.seed, [&] {
        std::string t;
        for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
          if (config.robustness.spec[i]) t += fmt::format("{}`{} <= {:g}`", t.empty() ? "" : ", ", kMetricInfo[i].name, *config.robustness.spec[i]);
        return t.empty() ? std::string("empty") : t;
      }());
  md += robustness_rows({&rob_datasheet, &rob_identified});
  md += "\n![tornado](robustness/datasheet/tornado_cost.svg)\n\n![envelope](robustness/datasheet/envelope.svg)\n\n";

  // 5. Conclusion.
  std::vector<Row> rows = comparison_rows(rob_datasheet, 0, 1, "paper gains");
  for (const Row& r : comparison_rows(rob_datasheet, 2, 3, "tuned on the datasheet")) rows.push_back(r);
  for (const Row& r : comparison_rows(rob_identified, 0, 1, "tuned on the identified model")) rows.push_back(r);
  const Tally wins = tally(rows);
  md += fmt::format(
      "### The four designs of part 4, row by row\n\n"
      "Each row compares the PI and the SMC of one design on the same plants (lower is better, but for P(spec met)); "
      "\"by\" is how many times worse the other one is. Over the {} rows the PI is better in {} and the SMC in {}.\n\n{}\n",
      rows.size(), wins.pi, wins.smc, conclusion_table(rows));
  // The paper's SMC against the paper's PI, one error at a time.
  const std::vector<std::pair<double, std::string>> hurts = errors_that_hurt(rob_datasheet, 0, 1);
  std::string hurt_text;
  for (std::size_t k = 0; k < std::min<std::size_t>(3, hurts.size()); ++k)
    hurt_text += fmt::format("{}`{}` (the SMC's cost ×{:.3g} the PI's)", k ? ", " : "", hurts[k].second, hurts[k].first);
  md += fmt::format("The errors that hurt the paper's SMC most, each alone at the worse end of its range: {}.\n\n", hurt_text);
  md += fmt::format(
      "Reading: on the nominal plant the SMC at the paper's gains tracks the motor reference better than the PI "
      "(the paper's claim, part 1), but its equivalent control feeds the *nominal* friction forward at the measured "
      "speed, `f_nom Omega_m`. When the true friction is lower, the excess `(f_nom - f) Omega_m` drives the motor "
      "ahead; inside the boundary layer the layer's linear gain `Ks/phi` ({:.3g} N·m·s/rad, against `f_nom` = {:.3g}) "
      "holds it, but once the excess exceeds the switching gain `Ks` the sliding variable leaves the layer, where the "
      "net damping is negative, and the motor runs away from the reference. At the paper's gains and the peak "
      "reference speed ({:.0f} rad/s) that is a friction error of `Ks / Omega_peak` = {:.0f} % of `f_nom`. The Monte "
      "Carlo median cost of the paper's SMC is {:.3g} against {:.3g} for the paper's PI, whose integral action "
      "removes whatever the model got wrong. Tuning on the datasheet sharpens both on the nominal plant and makes "
      "the SMC more fragile still (its `Ks` shrinks); tuning on the identified model gives both their best design, "
      "and around it the same comparison holds. (Around the identified plant, whose joint is softer and payload "
      "heavier, the static link deflection alone is about {:.3f} rad, beyond the `max_abs_e_q` bound: that is why "
      "neither controller meets the spec there more than {:.0f} % of the time; neither compensates the deflection "
      "by default.) A fair contest, with a sliding mode designed for the uncertainty, is part 5.\n\n",
      smc_ks_over_phi(config.scenario), config.scenario.nominal[0].f, peak_motor_speed(config.scenario),
      100 * config.scenario.gains_of<SlidingMode>().Ks / (peak_motor_speed(config.scenario) * config.scenario.nominal[0].f),
      rob_datasheet.cost_summary[1].p50, rob_datasheet.cost_summary[0].p50,
      gravity_torque(ident.identified, config.scenario.trajectory.final_angle()) / ident.identified.K,
      100 * std::max(rob_identified.spec_probability[0], rob_identified.spec_probability[1]));
  if (stopped()) return interrupted_after(4);

  // 5. The contest: every controller under every design, on held-out draws.
  progress(fmt::format("study: the contest: {} under up to six designs each, on held-out draws ...", contest_names()));
  const Contest contest = run_contest(config, ContestOptions{},
                                      {{kind_of<CascadePi>(), tuned_pi}, {kind_of<SlidingMode>(), tuned_smc}},
                                      bound_designer(), hooks.stop);
  if (contest.interrupted || stopped()) return interrupted_after(4);
  nlohmann::ordered_json contest_json;
  md += contest_section(contest, config, contest_json);
  if (stopped()) return interrupted_after(5);

  // 6. The two-link arm (docs/model.md section 8): both controllers tuned on it with the same cost,
  // compared joint by joint, and their robustness with every joint's parameters drawn apart.
  progress("study: the two-link arm: tuning PI and SMC, robustness ...");
  const Config arm = arm_config(config);
  folder.write("arm/config.toml", to_toml(arm, header));
  const tuning::Problem arm_problem_pi(arm, kind_of<CascadePi>(), false), arm_problem_smc(arm, kind_of<SlidingMode>(), false);
  const tuning::TuneResult arm_pi = tuning::tune(arm_problem_pi, hooks.stop);
  const tuning::TuneResult arm_smc = tuning::tune(arm_problem_smc, hooks.stop);
  if (stopped()) return interrupted_after(5);
  report::write_tune_outputs(folder, "arm/tuning/pi", arm_problem_pi, arm_pi, arm, prov, header);
  report::write_tune_outputs(folder, "arm/tuning/smc", arm_problem_smc, arm_smc, arm, prov, header);
  const Pair arm_tuned = run_pair(arm_problem_pi.scenario_with(arm_pi.gains), arm_problem_smc.scenario_with(arm_smc.gains));
  report::write_run(folder, "arm/tuned/pi", arm_tuned.pi, arm_tuned.r_pi, prov, header);
  report::write_run(folder, "arm/tuned/smc", arm_tuned.smc, arm_tuned.r_smc, prov, header);
  const std::vector<robustness::Candidate> arm_candidates{{"pi_tuned", arm_tuned.pi}, {"smc_tuned", arm_tuned.smc}};
  const robustness::Analysis rob_arm = robustness::analyse(arm_candidates, arm, hooks.stop);
  if (stopped()) return interrupted_after(5);
  report::write_robustness_report(folder, "arm/robustness", arm_candidates, rob_arm, arm, prov, header,
                                  "Robustness of the tuned two-link arm");
  std::vector<std::string> arm_names;
  std::vector<Metrics> arm_metrics;
  for (const auto& [label, r] : {std::pair{"PI", &arm_tuned.r_pi}, std::pair{"SMC", &arm_tuned.r_smc}}) {
    for (std::size_t j = 0; j < r->joint_metrics.size(); ++j) {
      arm_names.push_back(fmt::format("{} joint {}", label, j + 1));
      arm_metrics.push_back(r->joint_metrics[j]);
    }
    arm_names.push_back(fmt::format("{} arm", label));
    arm_metrics.push_back(r->metrics);
  }
  const std::vector<Row> arm_rows = comparison_rows(rob_arm, 0, 1, "the arm, tuned");
  const Tally arm_wins = tally(arm_rows);
  md += fmt::format(
      "## 6. The two-link arm\n\n"
      "The default arm of docs/model.md section 8 (`configs/arm2.toml`, resolved in [`arm/config.toml`](arm/config.toml)): "
      "shoulder and elbow in a vertical plane, coupled through the mass matrix, Coriolis and gravity, each joint "
      "under its own controller. Both controllers tuned on it with the cost of part 2 summed over the joints, every "
      "joint's gains in one search ({} starts; `arm/tuning/pi/`, `arm/tuning/smc/`); the linearised-loop constraint "
      "is not checked on an arm (the linear analysis is of one joint):\n\n{}\n"
      "Per joint and for the whole arm (sums and maxima over the joints), true plant = nominal model:\n\n{}\n"
      "![PI on the arm](arm/tuning/pi/response.svg)\n\n![SMC on the arm](arm/tuning/smc/response.svg)\n\n"
      "Robustness ([report](arm/robustness/report.html), [md](arm/robustness/report.md)): the uncertainty of part 4 "
      "on every joint, each joint's parameters drawn independently ({} draws), spec {}:\n\n{}\n"
      "Over the {} comparisons of the arm the PI is better in {} and the SMC in {}:\n\n{}\n",
      arm.tuning.starts, tuning_table(arm_problem_pi, arm_pi, arm_problem_smc, arm_smc),
      report::metrics_table(arm_names, arm_metrics, true), rob_arm.samples.size(),
      spec_rules_text(arm.robustness),
      robustness_rows({&rob_arm}), arm_rows.size(), arm_wins.pi, arm_wins.smc, conclusion_table(arm_rows));
  nlohmann::ordered_json arm_json = {{"tuned", {{"pi", report::metrics_json(arm_tuned.pi, arm_tuned.r_pi)},
                                                {"smc", report::metrics_json(arm_tuned.smc, arm_tuned.r_smc)}}},
                                     {"cost", {{"pi", arm_pi.best.cost}, {"smc", arm_smc.best.cost}}},
                                     {"wins", {{"pi", arm_wins.pi}, {"smc", arm_wins.smc}}}};
  // 6, continued: link-side control on the arm (docs/model.md 12.9), scored on the link.
  progress("study: the two-link arm on the link: tuning SFB, PDG and Composite, robustness ...");
  const Config arm_link = arm_link_config(arm);
  const ArmLinkPart arm_link_part =
      arm_link_section(folder, arm_link, {{"PI tuned", arm_tuned.pi}, {"SMC tuned", arm_tuned.smc}}, prov, header, hooks.stop);
  if (arm_link_part.interrupted || stopped()) return interrupted_after(5);
  md += arm_link_part.md;
  arm_json["link"] = arm_link_part.json;
  if (stopped()) return interrupted_after(6);

  // 7. The designs of parts 1-2 on the three-phase drive (docs/model.md section 11).
  progress("study: the designs on the three-phase drive ...");
  nlohmann::ordered_json three_phase_json;
  md += three_phase_section(folder, config,
                            {{"PI, paper", defaults.pi}, {"SMC, paper", defaults.smc}, {"PI, tuned", tuned.pi}, {"SMC, tuned", tuned.smc}},
                            three_phase_json);
  nlohmann::ordered_json id_json = nlohmann::ordered_json::object();
  for (int i : ident.free_index)
    id_json[std::string(kParamInfo[i].name)] = {{"datasheet", exp.nominal[0].*kParamInfo[i].member},
                                                {"true", exp.plant[0].*kParamInfo[i].member},
                                                {"identified", ident.parameters[i].value},
                                                {"std_error", report::json_number(ident.parameters[i].std_error)}};
  summary["identification"] = {{"parameters", id_json}, {"converged", ident.solver.converged}, {"warnings", ident.warnings}};
  nlohmann::ordered_json trip = nlohmann::ordered_json::object();
  for (const auto& [c, designs] : round_trip)
    for (const Design& d : designs) trip[to_string(c)][d.label] = {{"cost_on_truth", d.on_truth.cost}, {"gains", d.tuned.gains}};
  summary["round_trip"] = trip;
  summary["robustness"] = {{"datasheet", rep_datasheet.summary["controllers"]}, {"identified", rep_identified.summary["controllers"]}};
  nlohmann::ordered_json conclusion = nlohmann::ordered_json::array();
  for (const Row& r : rows)
    conclusion.push_back({{"situation", r.situation}, {"measure", r.measure}, {"pi", r.pi}, {"smc", r.smc},
                          {"better", winner_name(winner(r))}});
  summary["conclusion"] = conclusion;
  summary["contest"] = contest_json;
  summary["arm"] = arm_json;
  summary["three_phase"] = three_phase_json;
  if (stopped()) return interrupted_after(6);  // a signal while part 7's runs or the figures were drawn
  // The findings first (issue 25: the report opened with a table), read from study.json's numbers.
  md.insert(md.find("## 1. "), summary_section(folder, summary));
  write_report();
  folder.write("study.json", summary.dump(2) + "\n");
  outcome.metrics = {defaults.r_pi.metrics, defaults.r_smc.metrics, tuned.r_pi.metrics, tuned.r_smc.metrics};
  outcome.runs_ok = defaults.r_pi.status == RunStatus::Ok && defaults.r_smc.status == RunStatus::Ok &&
                    tuned.r_pi.status == RunStatus::Ok && tuned.r_smc.status == RunStatus::Ok &&
                    arm_tuned.r_pi.status == RunStatus::Ok && arm_tuned.r_smc.status == RunStatus::Ok && arm_link_part.ok;
  return outcome;
}

}  // namespace fjtune::study
