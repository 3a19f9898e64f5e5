// fjtune study: the paper's comparison end to end, into one folder.
//   1. PI and SMC at the resolved scenario (MODEL.md's defaults with no arguments): figures 5-9
//      side by side, the metrics table, the paper's claim checked with numbers;
//   2. both controllers tuned on the nominal model with the same cost, and compared again.
// Later issues add identification, robustness and the conclusion table.
#include <fmt/format.h>

#include <cmath>

#include "commands.hpp"
#include "fjtune/config.hpp"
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
                             std::vector<std::string>& figures) {
  const std::string prefix = subdir.empty() ? "" : subdir + "/";
  report::write_run(folder, prefix + "pi", p.pi, p.r_pi, prov, header);
  report::write_run(folder, prefix + "smc", p.smc, p.r_smc, prov, header);
  const std::filesystem::path where = subdir.empty() ? folder.staging() : folder.staged(prefix + "plots.gp").parent_path();
  figures = report::plot_figures(where, {{"PI", "pi/trajectory.csv", p.pi.plant.Kt}, {"SMC", "smc/trajectory.csv", p.smc.plant.Kt}},
                                 p.pi.plant.N);
  const double deflection = gravity_torque(p.pi.plant, p.pi.trajectory.final_angle()) / p.pi.plant.K;
  std::string md = fmt::format("Status: PI {}, SMC {}.\n\n{}\n{}\n\n", to_string(p.r_pi.status), to_string(p.r_smc.status),
                               report::metrics_table({"PI", "SMC"}, {p.r_pi.metrics, p.r_smc.metrics}, true),
                               claim_text(p.r_pi, p.r_smc, p.pi.plant.N, deflection));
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

}  // namespace

int run_study(const StudyArgs& args, const std::vector<std::string>& command_line) {
  const Config config = load_config(args.scenario.config, args.scenario.sets);
  report::OutputFolder folder(args.out, args.force, "study.json");
  install_stop_handlers();
  const nlohmann::ordered_json prov = report::provenance(command_line);
  const std::vector<std::string> header = config_header(command_line);
  folder.write("config.toml", to_toml(config, header));

  // 1. At the defaults.
  Scenario pi = config.scenario, smc = config.scenario;
  pi.controller = ControllerKind::Pi;
  smc.controller = ControllerKind::Smc;
  const Pair defaults = run_pair(pi, smc);
  std::vector<std::string> figures_1, figures_2;
  std::string md = "# fjtune study: PI against sliding-mode control\n\n";
  md += "Generated by `fjtune study` (`make study`). The resolved configuration is `config.toml`; each "
        "run's folder holds its `metrics.json` and `config.toml` (its `trajectory.csv` is not committed).\n\n";
  md += "## 1. Both controllers at MODEL.md's defaults, true plant = nominal model\n\n";
  md += write_comparison(folder, "", defaults, prov, header, figures_1);

  // 2. Tuned on the nominal model, the same cost for both.
  fmt::print(stderr, "study: tuning PI and SMC on the nominal model ...\n");
  const tuning::Problem problem_pi(config, ControllerKind::Pi, false), problem_smc(config, ControllerKind::Smc, false);
  const tuning::TuneResult tuned_pi = tuning::tune(problem_pi, &stop_requested());
  const tuning::TuneResult tuned_smc = tuning::tune(problem_smc, &stop_requested());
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
  md += write_comparison(folder, "tuned", tuned, prov, header, figures_2);
  folder.write("report.md", md);
  folder.write("metrics.md", report::metrics_table({"PI", "SMC", "PI tuned", "SMC tuned"},
                                                   {defaults.r_pi.metrics, defaults.r_smc.metrics, tuned.r_pi.metrics, tuned.r_smc.metrics}, true));

  const bool interrupted = tuned_pi.status == tuning::TuneStatus::Interrupted || tuned_smc.status == tuning::TuneStatus::Interrupted;
  nlohmann::ordered_json summary = {
      {"provenance", prov},
      {"status", interrupted ? "interrupted" : "ok"},
      {"defaults", {{"pi", report::metrics_json(defaults.pi, defaults.r_pi)}, {"smc", report::metrics_json(defaults.smc, defaults.r_smc)}}},
      {"tuned", {{"pi", report::metrics_json(tuned.pi, tuned.r_pi)}, {"smc", report::metrics_json(tuned.smc, tuned.r_smc)}}},
      {"claim", {{"statement", "SMC converges more precisely than PI (motor-side ITAE)"},
                 {"holds_at_defaults", defaults.r_smc.metrics.itae_theta < defaults.r_pi.metrics.itae_theta},
                 {"holds_when_tuned", tuned.r_smc.metrics.itae_theta < tuned.r_pi.metrics.itae_theta}}},
      {"figures", figures_1}};
  folder.write("study.json", summary.dump(2) + "\n");
  folder.commit();

  fmt::print("{}\nwrote {}/report.md\n", report::metrics_table({"PI", "SMC", "PI tuned", "SMC tuned"},
             {defaults.r_pi.metrics, defaults.r_smc.metrics, tuned.r_pi.metrics, tuned.r_smc.metrics}, false),
             folder.dir().string());
  if (interrupted) return 130;
  const bool ok = defaults.r_pi.status == RunStatus::Ok && defaults.r_smc.status == RunStatus::Ok &&
                  tuned.r_pi.status == RunStatus::Ok && tuned.r_smc.status == RunStatus::Ok;
  return ok ? 0 : 1;
}

}  // namespace fjtune::cli
