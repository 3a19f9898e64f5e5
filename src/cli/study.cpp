// fjtune study: the paper's comparison end to end, into one folder.
//   1. PI and SMC at the resolved scenario (MODEL.md's defaults with no arguments): figures 5-9
//      side by side, the metrics table, the paper's claim checked with numbers;
//   2. both controllers tuned on the nominal model with the same cost, and compared again;
//   3. an identification experiment on a plant 20-40 % off the datasheet (configs/experiment.toml),
//      identified from its log, true against identified; then both controllers tuned on the
//      datasheet, on the identified model and on the truth, each assessed on the true plant.
//   4. robustness of both controllers (sweeps, Monte Carlo, worst case, margins), with the paper's
//      gains and the gains tuned on the datasheet, then with the gains tuned on the identified model;
//   5. a conclusion table: which controller is better on which measure, under which error, by how much.
// report.html ties it together and links the robustness sub-reports.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>

#include "commands.hpp"
#include "fjtune/analysis.hpp"
#include "fjtune/config.hpp"
#include "fjtune/experiment_toml.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/html.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune::cli {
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
      md += fmt::format("| {} | `{}` | {:.4g} | {:.4g} | {} |\n", to_string(p->controller()), p->gains()[i].name, g0[i],
                        r->gains[i], p->gains()[i].unit);
    md += fmt::format("| {} | **cost** | {:.4g} | {:.4g} | ({:.0f} % lower; {} evaluations, {}) |\n", to_string(p->controller()),
                      r->initial.cost, r->best.cost, 100.0 * (1.0 - r->best.cost / r->initial.cost), r->evaluations(),
                      to_string(r->status));
  }
  return md;
}

// Gains tuned with plant = nominal = `design` (what an engineer who believes `design` does),
// and how they do on the true plant `truth` (the controller keeps `design` as its model).
struct Design {
  std::string label;
  tuning::TuneResult tuned;
  tuning::Assessment on_truth;
};
Design design_on(const std::string& label, const Config& config, ControllerKind c, const PlantParams<double>& design,
                 const PlantParams<double>& truth, const tuning::TuneResult* already_tuned = nullptr) {
  Config d = config;
  d.scenario.plant[0] = d.scenario.nominal[0] = design;
  d.scenario.plant[0].N = d.scenario.nominal[0].N = config.scenario.plant[0].N;
  Design out{label, already_tuned ? *already_tuned : tuning::tune(tuning::Problem(d, c, false), &stop_requested()), {}};
  Config check = d;
  check.scenario.plant[0] = truth;
  out.on_truth = tuning::Problem(check, c, false).assess(out.tuned.gains);
  return out;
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

// The cost of candidate c at the worse end of a sweep's box.
double worse_end_cost(const robustness::Sweep& sw, std::size_t c) {
  return std::max(sw.outcomes[c].front().cost, sw.outcomes[c].back().cost);
}

// "×3.2" (how many times worse the other is), for quantities where lower is better.
std::string ratio_text(double better, double worse) {
  if (!(better > 0) || !std::isfinite(worse / better)) return "-";
  const double r = worse / better;
  return r >= 100 ? fmt::format("×{:.0f}", r) : fmt::format("×{:.2f}", r);
}

struct Row {
  std::string situation, measure;
  double pi, smc;
  bool higher_is_better = false;
};

// One comparison of a PI and an SMC candidate of an analysis, over the situations that matter.
std::vector<Row> comparison_rows(const robustness::Analysis& a, std::size_t pi, std::size_t smc, const std::string& pair) {
  std::vector<Row> rows;
  rows.push_back({pair + ", nominal plant", "cost", a.nominal[pi].cost, a.nominal[smc].cost});
  rows.push_back({pair + ", Monte Carlo", "median cost", a.cost_summary[pi].p50, a.cost_summary[smc].p50});
  rows.push_back({pair + ", Monte Carlo", "95 % cost", a.cost_summary[pi].p95, a.cost_summary[smc].p95});
  rows.push_back({pair + ", Monte Carlo", "P(spec met)", a.spec_probability[pi], a.spec_probability[smc], true});
  rows.push_back({pair + ", worst case in the box", "cost", a.worst_cost[pi].outcome.cost, a.worst_cost[smc].outcome.cost});
  // The linearised loop at the hold (MODEL.md section 10): an unstable loop counts as infinitely
  // sensitive, so a controller whose gains are unstable at the hold never wins these rows.
  const auto Ms_of = [](const analysis::Margins& m) {
    return m.available && m.stable ? m.Ms : std::numeric_limits<double>::infinity();
  };
  if (a.nominal[pi].loop.available && a.nominal[smc].loop.available) {
    rows.push_back({pair + ", linearised loop at the hold, nominal plant", "Ms (unstable: inf)", Ms_of(a.nominal[pi].loop),
                    Ms_of(a.nominal[smc].loop)});
    rows.push_back({pair + ", linearised loop at the hold, Monte Carlo", "fraction of draws unstable", a.unstable_rate[pi],
                    a.unstable_rate[smc]});
    rows.push_back({pair + ", linearised loop at the hold, Monte Carlo", "95 % Ms of the stable draws", a.Ms_summary[pi].p95,
                    a.Ms_summary[smc].p95});
  }
  for (const char* m : {"itae_theta", "max_abs_e_q", "tv_voltage", "peak_current"}) {
    const std::size_t k = metric_index(m);
    rows.push_back({pair + ", Monte Carlo", fmt::format("median `{}`", m), a.metric_summary[pi][k].p50, a.metric_summary[smc][k].p50});
  }
  for (const robustness::Sweep& sw : a.sweeps) {
    rows.push_back({fmt::format("{}, `{}` error alone (worse end of ±{:.0f} %)", pair, sw.param.name,
                                100 * std::max(std::abs(sw.deltas.front()), std::abs(sw.deltas.back()))),
                    "cost", worse_end_cost(sw, pi), worse_end_cost(sw, smc)});
  }
  return rows;
}

std::string conclusion_table(const std::vector<Row>& rows) {
  std::string md = "| situation | measure | PI | SMC | better | by |\n|---|---|---:|---:|---|---:|\n";
  for (const Row& r : rows) {
    const bool tie = r.pi == r.smc;
    const bool pi_better = r.higher_is_better ? r.pi > r.smc : r.pi < r.smc;
    const std::string by = tie ? "-"
                           : r.higher_is_better ? fmt::format("{:+.1f} points", 100 * std::abs(r.pi - r.smc))
                                                : ratio_text(std::min(r.pi, r.smc), std::max(r.pi, r.smc));
    const auto value = [&](double v) {
      if (!std::isfinite(v)) return std::string("-");  // no draw counted
      return r.higher_is_better ? fmt::format("{:.1f} %", 100 * v) : fmt::format("{:.4g}", v);
    };
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", r.situation, r.measure, value(r.pi), value(r.smc),
                      tie ? "tie" : pi_better ? "**PI**" : "**SMC**", by);
  }
  return md;
}

// The linearised loops at the hold (MODEL.md section 10) of the paper's and the tuned gains: the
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
  std::string md = "### The linearised loops at the hold\n\nMODEL.md section 10: the sampled loop linearised at rest at `qf`, "
                   "broken at `T*`. A 2 s metric cannot see an unstable hold; these can.\n\n";
  md += report::margins_table(names, analyses, true) + "\n";
  if (report::run_gnuplot(folder.staging(), "loops.gp", report::analysis_figures_script(curves, "loops_"))) {
    for (const std::string& f : report::analysis_figure_names("loops_")) md += fmt::format("![{}]({})\n\n", f, f);
  } else {
    md += "(gnuplot was not available: run `gnuplot loops.gp` to draw the Bode figures.)\n\n";
  }
  return md;
}

}  // namespace

int run_study(const StudyArgs& args, const std::vector<std::string>& command_line) {
  const Config config = with_environment_threads(load_config(args.scenario.config, args.scenario.sets));
  report::OutputFolder folder(args.out, args.force, "study.json");
  install_stop_handlers();
  const nlohmann::ordered_json prov = report::provenance(command_line);
  const std::vector<std::string> header = config_header(command_line);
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
    folder.commit();
    fmt::print("study interrupted after part {}; wrote {}/report.md\n", part, folder.dir().string());
    return 130;
  };
  if (stop_requested()) return interrupted_after(1);

  // 2. Tuned on the nominal model, the same cost for both.
  fmt::print(stderr, "study: tuning PI and SMC on the nominal model ...\n");
  const tuning::Problem problem_pi(config, kind_of<CascadePi>(), false), problem_smc(config, kind_of<SlidingMode>(), false);
  const tuning::TuneResult tuned_pi = tuning::tune(problem_pi, &stop_requested());
  const tuning::TuneResult tuned_smc = tuning::tune(problem_smc, &stop_requested());
  if (stop_requested()) return interrupted_after(1);  // part 2 is not complete: nothing of it is written
  write_tune_outputs(folder, "tuning/pi", problem_pi, tuned_pi, config, prov, header);
  write_tune_outputs(folder, "tuning/smc", problem_smc, tuned_smc, config, prov, header);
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
  if (stop_requested()) return interrupted_after(2);
  // 3. Identification on a mismatched plant, and what it buys the tuning.
  fmt::print(stderr, "study: identification experiment and fit ...\n");
  folder.write("identification/experiment.toml", kExperimentToml);
  const Config exp_config = load_config_text(kExperimentToml, "identification/experiment.toml");
  const Scenario& exp = exp_config.scenario;
  const SimResult exp_run = simulate(exp, {1, true});
  const std::string exp_csv = report::experiment_csv(exp_run, exp.experiment.log_q);
  folder.write("identification/experiment.csv", exp_csv);
  std::istringstream exp_in(exp_csv);
  const identification::ExperimentLog log = identification::read_log(exp_in, "identification/experiment.csv");
  route_solver_diagnostics(folder.staged("identification/solver.log"));
  identification::IdentifyOptions id_options;
  id_options.should_stop = [] { return stop_requested().load(); };
  const identification::IdentifyResult ident = identification::identify(log, exp.nominal[0], id_options);
  const bool id_plotted = write_identify_outputs(folder, "identification", log, id_options, ident, exp.plant[0], exp_config,
                                                 prov, header, stop_requested().load());
  if (stop_requested()) return interrupted_after(2);
  fmt::print(stderr, "study: tuning on the identified model and on the truth ...\n");
  std::vector<std::pair<ControllerKind, std::vector<Design>>> round_trip;
  for (const auto& [c, tuned_datasheet] : {std::pair{kind_of<CascadePi>(), &tuned_pi}, std::pair{kind_of<SlidingMode>(), &tuned_smc}}) {
    std::vector<Design> designs;
    designs.push_back(design_on("the datasheet (part 2)", config, c, config.scenario.nominal[0], exp.plant[0], tuned_datasheet));
    designs.push_back(design_on("the identified model", config, c, ident.identified, exp.plant[0]));
    designs.push_back(design_on("the true plant (reference)", config, c, exp.plant[0], exp.plant[0]));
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
      ident.solver.termination, ident.solver.iterations, identification_table(ident, exp.plant[0], true), fit_text,
      ident.warnings.empty() ? std::string("No warnings.")
                             : "Warnings: " + fmt::format("{}", fmt::join(ident.warnings, "; ")) + ".",
      round_trip_table(round_trip));
  if (!id_plotted) md += "(gnuplot was not available: run `gnuplot fit.gp` in `identification/` to draw the fit.)\n\n";
  // 4. Robustness: the paper's and the datasheet-tuned gains around the datasheet; the gains tuned
  // on the identified model around the identified model. The same uncertainty, seed and spec.
  fmt::print(stderr, "study: robustness analyses ...\n");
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
  const robustness::Analysis rob_datasheet = robustness::analyse(datasheet_candidates, config, &stop_requested());
  const robustness::Analysis rob_identified = robustness::analyse(identified_candidates, config, &stop_requested());
  if (stop_requested()) return interrupted_after(3);
  const RobustnessReport rep_datasheet = write_robustness_report(folder, "robustness/datasheet", datasheet_candidates, rob_datasheet,
                                                                 config, prov, header, "Robustness around the datasheet");
  const RobustnessReport rep_identified = write_robustness_report(folder, "robustness/identified", identified_candidates,
                                                                  rob_identified, config, prov, header,
                                                                  "Robustness around the identified model");
  auto pct = [](double p) { return std::isfinite(p) ? fmt::format("{:.1f} %", 100 * p) : std::string("-"); };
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
  md += "| candidate | nominal cost | median cost | 95 % cost | worst case | P(spec met) | diverged |\n|---|---:|---:|---:|---:|---:|---:|\n";
  for (const robustness::Analysis* an : {&rob_datasheet, &rob_identified})
    for (std::size_t c = 0; c < an->labels.size(); ++c)
      md += fmt::format("| {} | {:.4g} | {:.4g} | {:.4g} | {:.4g} | {} | {} |\n", an->labels[c], an->nominal[c].cost,
                        an->cost_summary[c].p50, an->cost_summary[c].p95, an->worst_cost[c].outcome.cost,
                        pct(an->spec_probability[c]), pct(an->divergence_rate[c]));
  md += "\n![tornado](robustness/datasheet/tornado_cost.svg)\n\n![envelope](robustness/datasheet/envelope.svg)\n\n";

  // 5. Conclusion.
  std::vector<Row> rows = comparison_rows(rob_datasheet, 0, 1, "paper gains");
  for (const Row& r : comparison_rows(rob_datasheet, 2, 3, "tuned on the datasheet")) rows.push_back(r);
  for (const Row& r : comparison_rows(rob_identified, 0, 1, "tuned on the identified model")) rows.push_back(r);
  long pi_wins = 0, smc_wins = 0;
  for (const Row& r : rows) {
    if (r.pi == r.smc) continue;
    ((r.higher_is_better ? r.pi > r.smc : r.pi < r.smc) ? pi_wins : smc_wins) += 1;
  }
  md += fmt::format(
      "## 5. Conclusion: which controller, under which error, by how much\n\n"
      "Each row compares the PI and the SMC of one design on the same plants (lower is better, but for P(spec met)); "
      "\"by\" is how many times worse the other one is. Over the {} rows the PI is better in {} and the SMC in {}.\n\n{}\n",
      rows.size(), pi_wins, smc_wins, conclusion_table(rows));
  std::vector<std::pair<double, std::string>> hurts;  // the paper's SMC against the paper's PI, one error at a time
  for (const robustness::Sweep& sw : rob_datasheet.sweeps) {
    hurts.emplace_back(worse_end_cost(sw, 1) / worse_end_cost(sw, 0), sw.param.name);
  }
  std::sort(hurts.rbegin(), hurts.rend());
  std::string hurt_text;
  for (std::size_t k = 0; k < std::min<std::size_t>(3, hurts.size()); ++k)
    hurt_text += fmt::format("{}`{}` (the SMC's cost ×{:.3g} the PI's)", k ? ", " : "", hurts[k].second, hurts[k].first);
  md += fmt::format("The errors that hurt the paper's SMC most, each alone at the worse end of its range: {}.\n\n", hurt_text);
  md += fmt::format(
      "Reading: on the nominal plant the SMC at the paper's gains tracks the motor reference better than the PI "
      "(the paper's claim, part 1), but its equivalent control trusts the model: its feedforward of the nominal "
      "friction and load turns into a disturbance its switching gain `Ks` cannot overcome when the friction, the "
      "payload or the torque constant are off, and the Monte Carlo median cost of the paper's SMC is {:.3g} against "
      "{:.3g} for the paper's PI. The PI's integral action removes whatever the model got wrong. Tuning on the "
      "datasheet sharpens both on the nominal plant and makes the SMC more fragile still (its `Ks` shrinks); tuning "
      "on the identified model gives both their best design, and around it the same comparison holds. (Around the "
      "identified plant, whose joint is softer and payload heavier, the static link deflection alone is about "
      "{:.3f} rad, beyond the `max_abs_e_q` bound: that is why neither controller meets the spec there more than "
      "{:.0f} % of the time; neither compensates the deflection by default.)\n\n",
      rob_datasheet.cost_summary[1].p50, rob_datasheet.cost_summary[0].p50,
      gravity_torque(ident.identified, config.scenario.trajectory.final_angle()) / ident.identified.K,
      100 * std::max(rob_identified.spec_probability[0], rob_identified.spec_probability[1]));
  write_report();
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
                          {"better", r.pi == r.smc ? "tie" : (r.higher_is_better ? r.pi > r.smc : r.pi < r.smc) ? "pi" : "smc"}});
  summary["conclusion"] = conclusion;
  if (stop_requested()) return interrupted_after(4);  // a signal while part 4's figures were drawn
  folder.write("study.json", summary.dump(2) + "\n");
  folder.commit();

  fmt::print("{}\nwrote {}/report.md\n", report::metrics_table({"PI", "SMC", "PI tuned", "SMC tuned"},
             {defaults.r_pi.metrics, defaults.r_smc.metrics, tuned.r_pi.metrics, tuned.r_smc.metrics}, false),
             folder.dir().string());
  const bool ok = defaults.r_pi.status == RunStatus::Ok && defaults.r_smc.status == RunStatus::Ok &&
                  tuned.r_pi.status == RunStatus::Ok && tuned.r_smc.status == RunStatus::Ok;
  return ok ? 0 : 1;
}

}  // namespace fjtune::cli
