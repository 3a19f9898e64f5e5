// What fjtune tune writes and prints (see fjtune/report/tune.hpp).
#include "fjtune/report/tune.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

#include "fjtune/analysis.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"

namespace fjtune::report {
namespace {

using nlohmann::ordered_json;

// {gain: value}; an arm's {gain: [joint 1, …, joint n]} (docs/model.md section 8).
ordered_json gains_object(const tuning::Problem& p, const std::vector<double>& g) {
  ordered_json o = ordered_json::object();
  for (std::size_t i = 0; i < p.gains().size(); ++i) {
    const std::string name(p.gains()[i].name);
    if (p.joints() == 1) o[name] = g[i];
    else o[name].push_back(g[i]);  // gain by gain, joint by joint
  }
  return o;
}

// The nominal model the gains were tuned on, every parameter by name (an arm's per joint):
// simulate --gains compares it.
ordered_json nominal_json(const Scenario& s) {
  ordered_json o = ordered_json::object();
  for (const ParamInfo& p : kParamInfo)
    for (int j = 0; j < s.joints; ++j) {
      const double v = s.nominal[static_cast<std::size_t>(j)].*p.member;
      if (s.joints == 1) o[std::string(p.name)] = v;
      else o[std::string(p.name)].push_back(v);
    }
  return o;
}

ordered_json assessment_json(const tuning::Problem& p, const tuning::Assessment& a) {
  ordered_json terms = ordered_json::object(), metrics = ordered_json::object();
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    if (p.spec().weights[i] > 0) terms[std::string(kMetricInfo[i].name)] = a.terms[i];
    metrics[std::string(kMetricInfo[i].name)] = a.metrics.*kMetricInfo[i].member;
  }
  ordered_json constraints = ordered_json::object();
  for (std::size_t k = 0; k < p.constrained_metrics().size(); ++k) {
    const std::size_t j = p.constrained_metrics()[k];
    constraints[std::string(kMetricInfo[j].name)] = {{"bound", *p.spec().constraints[j]},
                                                     {"value", a.metrics.*kMetricInfo[j].member},
                                                     {"worst_relative", a.constraint_values[k]},
                                                     {"ok", a.constraint_values[k] <= 0}};
  }
  return {{"cost", a.cost}, {"merit", a.merit}, {"feasible", a.feasible}, {"run_status", to_string(a.status)},
          {"terms", terms}, {"metrics", metrics}, {"constraints", constraints}};
}

std::string history_csv(const tuning::Problem& p, const tuning::TuneResult& r) {
  std::string out = "index,start,stage";
  for (std::size_t i = 0; i < p.gains().size(); ++i) out += fmt::format(",{}", p.gain_label(i));
  out += ",cost,merit,feasible,run_status\n";
  for (std::size_t i = 0; i < r.history.size(); ++i) {
    const tuning::Evaluation& e = r.history[i];
    out += fmt::format("{},{},{}", i, e.start, e.stage);
    for (double g : e.gains) out += fmt::format(",{}", g);
    out += fmt::format(",{},{},{},{}\n", e.assessment.cost, e.assessment.merit, e.assessment.feasible ? 1 : 0,
                       to_string(e.assessment.status));
  }
  return out;
}

// Best merit so far, start by start: n, start_0, start_1, … (NaN past a start's end).
std::string convergence_csv(const tuning::TuneResult& r) {
  std::vector<std::vector<double>> best(static_cast<std::size_t>(r.starts));
  for (const tuning::Evaluation& e : r.history) {
    if (e.stage == "initial") continue;
    auto& b = best[static_cast<std::size_t>(e.start)];
    b.push_back(b.empty() ? e.assessment.merit : std::min(b.back(), e.assessment.merit));
  }
  std::size_t rows = 0;
  for (const auto& b : best) rows = std::max(rows, b.size());
  std::string out = "n";
  for (long k = 0; k < r.starts; ++k) out += fmt::format(",start_{}", k);
  out += "\n";
  for (std::size_t n = 0; n < rows; ++n) {
    out += fmt::format("{}", n + 1);
    for (const auto& b : best) out += n < b.size() ? fmt::format(",{}", b[n]) : std::string(",NaN");
    out += "\n";
  }
  return out;
}

// trajectory.csv's column (1-based) of signal `s` (0-based in its order: q_ref, q, w, theta_ref,
// theta, …) of joint j of n: an arm's signals hold one column per joint (report/results.hpp).
int column(int s, int j, int n) { return 2 + s * n + j; }

std::string figures_script(long starts, const Scenario& sc, const std::string& controller) {
  std::string s = "# Regenerate with: gnuplot tune.gp (in this folder)\n" + gnuplot_terminal(760, 420);
  s += "set output 'convergence.svg'\nset title 'Convergence: best merit so far, per start'\n"
       "set xlabel 'evaluation (within the start) [1]'\nset ylabel 'merit [1]'\nset logscale xy\nset format y '%.0e'\nplot ";
  for (long k = 0; k < starts; ++k)
    s += fmt::format("{}'convergence.csv' skip 1 using 1:{} with lines lw 1.5 title 'start {}'", k ? ", " : "", k + 2, k);
  s += "\nunset logscale xy\nset format y '%g'\n";
  const int n = sc.joints;
  const bool link_side = visit_controller(sc.controller, [](auto tag) { return kUsesLink<typename decltype(tag)::type>; });
  s += gnuplot_terminal(1200, 420 * n);
  s += fmt::format("set output 'response.svg'\nset multiplot layout {},2 title '{} before and after tuning (config plant)'\n"
                   "set xlabel 't [s]'\n",
                   n, controller);
  for (int j = 0; j < n; ++j) {
    const std::string joint = n == 1 ? "" : fmt::format(", joint {}", j + 1);
    const double N = sc.plant[static_cast<std::size_t>(j)].N;
    const int q_ref = column(0, j, n), q = column(1, j, n), theta_ref = column(3, j, n), theta = column(4, j, n);
    s += fmt::format(
        "set title 'Link angle{0}'\nset ylabel 'angle [rad]'\n"
        "plot 'default/trajectory.csv' skip 1 using 1:{1} with lines lw 1.5 title 'q_{{ref}}', "
        "'default/trajectory.csv' skip 1 using 1:{2} with lines lw 1.5 title 'q, default gains', "
        "'tuned/trajectory.csv' skip 1 using 1:{2} with lines lw 1.5 title 'q, tuned gains'\n",
        joint, q_ref, q);
    // The error the law acts on: a link-side law's the link's, q_ref - q; a motor-side law's the
    // motor's, referred to the link (its link error adds the spring's deflection).
    if (link_side)
      s += fmt::format(
          "set title 'Link position error: reference minus link angle{0}'\nset ylabel 'error [mrad]'\n"
          "plot 'default/trajectory.csv' skip 1 using 1:(1000*(${1}-${2})) with lines lw 1.5 title 'default gains', "
          "'tuned/trajectory.csv' skip 1 using 1:(1000*(${1}-${2})) with lines lw 1.5 title 'tuned gains'\n",
          joint, q_ref, q);
    else
      s += fmt::format(
          "set title 'Motor position error, referred to the link{0}'\nset ylabel 'error [mrad]'\n"
          "plot 'default/trajectory.csv' skip 1 using 1:(1000*(${1}-${2})/{3}) with lines lw 1.5 title 'default gains', "
          "'tuned/trajectory.csv' skip 1 using 1:(1000*(${1}-${2})/{3}) with lines lw 1.5 title 'tuned gains'\n",
          joint, theta_ref, theta, N);
  }
  s += "unset multiplot\n";
  return s;
}

// The full linear analysis (docs/model.md section 10) of a gain set on the config's plant.
analysis::Margins margins_with(const tuning::Problem& p, const std::vector<double>& g) {
  return analysis::margins_of(analysis::analyze_loop(p.scenario_with(g)));
}

ordered_json tuned_margins_json(const tuning::Problem& p, const std::vector<double>& g) {
  return margins_json(margins_with(p, g));
}

// The loop constraints asked for, and for each active one whether it held at the returned gains
// and the value it held with (tune --robust: the worst plant's, config's plant included).
ordered_json loop_constraints_json(const TuningSpec::LoopConstraints& c, const tuning::TuneResult& r) {
  const auto opt = [](const std::optional<double>& v) { return v ? ordered_json(*v) : ordered_json(nullptr); };
  ordered_json o = {{"stable", c.stable}, {"phase_margin_deg", opt(c.phase_margin_deg)}, {"gain_margin", opt(c.gain_margin)},
                    {"Ms", opt(c.Ms)}};
  if (!r.loop_unchecked.empty()) o["checked"] = false, o["why_not"] = r.loop_unchecked;  // an arm
  const tuning::Assessment& a = r.best;
  if (a.loop_checked && !a.loop.available && r.loop_unchecked.empty())  // no linearisation (the STA)
    o["checked"] = false, o["why_not"] = a.loop.why_not;
  if (!a.loop_checked || !a.loop.available) return o;
  ordered_json held = ordered_json::object();
  std::size_t j = 0;
  const auto add = [&](const char* name, ordered_json bound, auto value_of) {
    const bool robust = j < a.loop_worst.size();
    const analysis::Margins& m = robust ? a.loop_worst[j] : a.loop;
    ordered_json e = {{"bound", bound}, {"value", value_of(m)}, {"held", a.loop_constraint_values[j] <= 0}};
    if (robust) e["worst_scenario"] = a.loop_worst_scenario[j];  // -1: the config's plant
    held[name] = e;
    ++j;
  };
  if (c.stable) {
    add("stable", "spectral radius < 1", [](const analysis::Margins& m) { return ordered_json(m.spectral_radius); });
    if (!a.loop_worst.empty()) held["stable"]["unstable_plants"] = a.unstable_plants;
  }
  if (c.phase_margin_deg)
    add("phase_margin_deg", *c.phase_margin_deg, [&](const analysis::Margins& m) { return opt(m.phase_margin_deg); });
  if (c.gain_margin) add("gain_margin", *c.gain_margin, [&](const analysis::Margins& m) { return opt(m.gain_margin); });
  if (c.Ms) add("Ms", *c.Ms, [](const analysis::Margins& m) { return ordered_json(m.Ms); });
  o["held"] = held;
  return o;
}

// "loop constraints (tuning.constraints): stable held, Ms 1.9998 <= 2 held" (robust: the worst
// plant's values, "on every plant of the set").
std::string loop_constraints_line(const TuningSpec::LoopConstraints& c, const tuning::TuneResult& r, const tuning::Problem& p) {
  const tuning::Assessment& a = r.best;
  if (!c.any() || !a.loop_checked || !a.loop.available) return "";
  std::vector<std::string> parts;
  std::size_t j = 0;
  const auto verdict = [&] { return a.loop_constraint_values[j++] <= 0 ? "held" : "NOT HELD"; };
  const auto worst = [&]() -> const analysis::Margins& { return j < a.loop_worst.size() ? a.loop_worst[j] : a.loop; };
  if (c.stable) {
    const std::string what = a.unstable_plants > 0 ? fmt::format("stable ({} plants unstable)", a.unstable_plants) : "stable";
    parts.push_back(fmt::format("{} {}", what, verdict()));
  }
  if (c.phase_margin_deg) {
    const analysis::Margins& m = worst();
    parts.push_back(fmt::format("phase margin {} >= {:g} deg {}", m.phase_margin_deg ? fmt::format("{:.2f}", *m.phase_margin_deg) : "none",
                                *c.phase_margin_deg, verdict()));
  }
  if (c.gain_margin) {
    const analysis::Margins& m = worst();
    parts.push_back(fmt::format("gain margin {} >= {:g} {}", m.gain_margin ? fmt::format("{:.4g}", *m.gain_margin) : "none",
                                *c.gain_margin, verdict()));
  }
  if (c.Ms) {
    const analysis::Margins& m = worst();
    parts.push_back(fmt::format("Ms {:.5g} <= {:g} {}", m.Ms, *c.Ms, verdict()));
  }
  return fmt::format("loop constraints{}: {}\n",
                     p.robust() ? fmt::format(" (worst of the config's plant and the {} of the set)", p.scenarios().size()) : "",
                     fmt::join(parts, ", "));
}

}  // namespace

ordered_json tune_json(const tuning::Problem& problem, const tuning::TuneResult& r, const Config& config,
                       const tuning::UncertaintyBound* design, const ordered_json* prov) {
  const std::string name = to_string(problem.controller());
  const ordered_json best = assessment_json(problem, r.best);
  ordered_json gains = {{"controller", name},
                        {"gains", gains_object(problem, r.gains)},
                        {"cost", r.best.cost},
                        {"terms", best["terms"]},
                        {"metrics", best["metrics"]},
                        {"feasible", r.best.feasible},
                        {"constraints", best["constraints"]},
                        {"evaluations", r.evaluations()},
                        {"algorithm", r.algorithm},
                        {"starts", r.starts},
                        {"best_start", r.best_start},
                        {"seed", config.tuning.seed},
                        {"robust", problem.robust()},
                        {"status", to_string(r.status)},
                        {"message", r.message},
                        {"margins", tuned_margins_json(problem, r.gains)},
                        {"loop_constraints", loop_constraints_json(problem.spec().loop, r)},
                        {"rejected_unstable", r.rejected_unstable},
                        {"initial", {{"gains", gains_object(problem, problem.initial_gains())},
                                     {"assessment", assessment_json(problem, r.initial)}}},
                        {"nominal", nominal_json(config.scenario)}};
  if (prov) {
    gains["provenance"] = *prov;
    gains["config"] = "config.toml";
  }
  if (problem.joints() > 1) {  // an arm: the joints, and the one tuned (--joint)
    gains["joints"] = problem.joints();
    gains["joint"] = problem.tuned_joint() ? ordered_json(*problem.tuned_joint() + 1) : ordered_json("all");
  }
  if (problem.robust()) {
    ordered_json worst = ordered_json::object();
    if (r.best.worst_scenario >= 0) {
      const Deltas& d = problem.scenarios()[static_cast<std::size_t>(r.best.worst_scenario)];
      for (int j = 0; j < problem.joints(); ++j)
        for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
          const double v = d.joint[static_cast<std::size_t>(j)][i];
          if (v != 0) worst[problem.joints() == 1 ? std::string(kParamInfo[i].name) : fmt::format("{}_{}", kParamInfo[i].name, j + 1)] = v;
        }
    }
    gains["uncertainty"] = {{"set", to_string(config.uncertainty.set)},
                            {"scenarios", problem.scenarios().size()},
                            {"aggregate", to_string(config.uncertainty.aggregate)},
                            {"worst_scenario", r.best.worst_scenario},
                            {"worst_deltas", worst}};
  }
  if (design) gains["design"] = design_json(*design);
  return gains;
}

bool write_tune_outputs(const OutputFolder& folder, const std::string& subdir, const tuning::Problem& problem,
                        const tuning::TuneResult& r, const Config& config, const nlohmann::ordered_json& prov,
                        const std::vector<std::string>& header, const tuning::UncertaintyBound* design) {
  const std::string prefix = subdir.empty() ? "" : subdir + "/";
  folder.write(prefix + "gains.json", tune_json(problem, r, config, design, &prov).dump(2) + "\n");
  folder.write(prefix + "history.csv", history_csv(problem, r));
  folder.write(prefix + "convergence.csv", convergence_csv(r));
  // config.toml replays the tuned run: the config with the tuned gains (and the tuned controller).
  Config tuned = config;
  tuned.scenario = problem.scenario_with(r.gains);
  std::vector<std::string> tuned_header = header;
  tuned_header.push_back("Gains: the tuned ones (the config's are gains.json's \"initial\")");
  folder.write(prefix + "config.toml", to_toml(tuned, tuned_header));
  const SimResult before = simulate(problem.scenario_with(problem.initial_gains()), {10});
  const SimResult after = simulate(problem.scenario_with(r.gains), {10});
  folder.write(prefix + "default/trajectory.csv", trajectory_csv(before));
  folder.write(prefix + "tuned/trajectory.csv", trajectory_csv(after));
  return run_gnuplot(folder.staged(prefix + "tune.gp").parent_path(), "tune.gp",
                             figures_script(r.starts, tuned.scenario, display_name(problem.controller())));
}

ThreePhaseScores three_phase_scores(const Config& config, ControllerKind kind, const std::vector<double>& gains) {
  ThreePhaseScores out;
  out.json = ordered_json::object();
  const auto score = [&](const char* name, Scenario s) {
    const std::vector<GainInfo> infos = gains_of(kind);
    for (std::size_t i = 0; i < infos.size(); ++i) gain(s, infos[i]) = gains[i];
    const SimResult run = simulate(s);
    const double cost = weighted_cost(run.metrics, run.status == RunStatus::Ok, run.t_stop, s.simulation.t_end, config.tuning.weights);
    ordered_json j = metrics_json(s, run);
    j["cost"] = cost;
    out.json[name] = j;
    out.lines += fmt::format("  on the {}: cost {:.6g}, itae_theta {:.6g}, tv_voltage {:.6g}{}\n",
                             std::string(name) == "three_phase" ? "three-phase plant" : "DC-equivalent", cost,
                             run.metrics.itae_theta, run.metrics.tv_voltage,
                             run.drive ? fmt::format(", torque_ripple6 {:.4g}", run.drive->torque_ripple6) : "");
  };
  score("three_phase", config.scenario);
  score("dc_equivalent", dc_equivalent(config.scenario));
  out.json["searched_on"] = config.tuning.bldc;
  return out;
}

ordered_json design_json(const tuning::UncertaintyBound& b) {
  ordered_json deltas = ordered_json::object();
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    if (b.deltas[i] != 0) deltas[std::string(kParamInfo[i].name)] = b.deltas[i];
  return {{"kind", "bound"},
          {"bound", b.bound},
          {"unit", "N m"},
          {"at_time", b.at_time},
          {"scenario", b.scenario},
          {"scenarios", b.scenarios},
          {"set", b.set},
          {"deltas", deltas},
          {"terms", {{"inertia", b.terms.inertia}, {"friction", b.terms.friction}, {"load", b.terms.load}}},
          {"margin", b.margin},
          {"Ks", b.Ks},
          {"peak_torque", b.peak_torque},
          {"torque_limit", b.torque_limit},
          {"along", "the ideal sliding motion (motor on its reference, link on each scenario's true parameters)"}};
}

std::string tune_summary(const tuning::Problem& problem, const tuning::TuneResult& r, const Config& config) {
  std::string out = fmt::format("{:<10} {:>14} {:>14}\n", "gain", "before", "after");
  const std::vector<double> g0 = problem.initial_gains();
  for (std::size_t i = 0; i < problem.gains().size(); ++i)
    out += fmt::format("{:<10} {:>14.6g} {:>14.6g}   [{}]\n", problem.gain_label(i), g0[i], r.gains[i], problem.gains()[i].unit);
  // Higher than the initial gains' when those break a constraint the tuned ones must hold (Ms <= 2).
  const bool lower = r.best.cost <= r.initial.cost;
  out += fmt::format("{:<10} {:>14.6g} {:>14.6g}   ({:.1f} % {})\n", problem.robust() ? "cost*" : "cost", r.initial.cost,
                     r.best.cost, 100.0 * std::abs(1.0 - r.best.cost / r.initial.cost), lower ? "lower" : "higher");
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (config.tuning.weights[i] > 0)
      out += fmt::format("  {:<14} {:>12.6g} {:>14.6g}\n", kMetricInfo[i].name, r.initial.terms[i], r.best.terms[i]);
  if (problem.robust())
    out += fmt::format("  (* {} over {} plants)\n", to_string(config.uncertainty.aggregate), problem.scenarios().size());
  if (!r.loop_unchecked.empty())  // an arm: once, the analysis's own reason
    out += fmt::format("loop constraints (tuning.constraints.stable, …) not checked: {}\n", r.loop_unchecked);
  else
    out += fmt::format("before: {}\nafter:  {}\n", margins_line(margins_with(problem, g0)), margins_line(margins_with(problem, r.gains)));
  if (config.tuning.loop.stable && r.loop_unchecked.empty())
    out += fmt::format("  {} of {} candidates refused: their linearised loop is unstable (tuning.constraints.stable)\n",
                       r.rejected_unstable, r.evaluations());
  out += loop_constraints_line(problem.spec().loop, r, problem);
  return out;
}

}  // namespace fjtune::report
