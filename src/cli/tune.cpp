// fjtune tune: gains by optimisation into an output folder (see tuning/…/tuner.hpp); the files
// and the terminal table are fjtune/report/tune.hpp's.
#include <fmt/format.h>

#include <optional>

#include "commands.hpp"
#include "inputs.hpp"
#include "fjtune/error.hpp"
#include "fjtune/config.hpp"
#include "fjtune/parallel.hpp"
#include "fjtune/ranks.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/report/tune.hpp"
#include "fjtune/tuning/design.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune::cli {

using nlohmann::ordered_json;

int run_tune(const TuneArgs& args, const std::vector<std::string>& command_line) {
  std::vector<std::string> sets = controller_sets(args.controller, std::nullopt, cost_sets(args.cost, args.scenario.sets));
  if (args.seed) sets.push_back(fmt::format("tuning.seed={}", *args.seed));
  Config config = with_environment_threads(load_config(args.scenario.config, sets));
  const ControllerKind kind = config.scenario.controller;
  // --design bound: Ks from the uncertainty set, held in the search (before the folder exists).
  std::optional<tuning::UncertaintyBound> design;
  if (args.design) {
    design = tuning::matched_uncertainty_bound(config, kind);
    config = tuning::with_designed_switching_gain(std::move(config), *design);
  }
  const std::string name = to_string(kind);
  const int n = config.scenario.joints;
  if (args.joint && (*args.joint < 1 || *args.joint > n))
    throw InputError(n == 1 ? fmt::format("--joint {}: the config has one joint (plant.joints = 1); --joint is for an arm", *args.joint)
                            : fmt::format("--joint {}: the arm has plant.joints = {} (joints 1 … {})", *args.joint, n, n));
  // Under mpirun each rank runs its share of every robust assessment's plants; rank 0 alone
  // writes and prints.
  const Ranks* ranks = process_ranks();
  if (ranks && !args.robust)
    throw InputError("tune under mpirun splits the plants of a robust assessment across the ranks: add --robust, "
                     "or run tune without mpirun (a nominal tuning has one plant to run)");
  // Every rank must have resolved the same configuration and read the same files (before any work).
  if (ranks) {
    RankInputs inputs(config, args.scenario.config);
    inputs.option("--joint", args.joint ? std::to_string(*args.joint) : "(all)");
    inputs.option("--design", args.design.value_or("(none)"));
    agree_across_ranks(ranks, inputs);
  }
  // Checked before the output folder is touched.
  if (args.robust) check_robust_tuning_memory(config);
  // docs/model.md 11.7: on the three-phase plant tv_voltage counts every commutation's voltage transient.
  if (config.scenario.bldc.enabled && config.tuning.bldc == "three_phase" && config.tuning.weights[metric_index("tv_voltage")] > 0 &&
      (!ranks || ranks->rank() == 0))
    fmt::print(stderr,
               "note: on the three-phase plant tv_voltage counts every commutation's voltage transient (about 1e4 V in the "
               "default move), so its weight {:g} outweighs itae_theta: the search trades tracking for fewer voltage steps. "
               "Set tuning.weights.tv_voltage = 0, or tuning.bldc = \"dc_equivalent\" to search on the DC-equivalent\n",
               config.tuning.weights[metric_index("tv_voltage")]);
  std::optional<report::OutputFolder> folder;
  if (writes_results())
    folder.emplace(args.out.value_or("results/tune/" + name + (args.robust ? "_robust" : "") + (design ? "_bound" : "")), args.force);
  // The three-phase drive: tuning.bldc = "dc_equivalent" makes the Problem search on section 1's
  // winding with R = 2 Rph, L = 2 (Ls - M), KE = 2 ke_ph, Kt = 2 kt_ph (docs/model.md 11.8).
  const bool three_phase = config.scenario.bldc.enabled;
  const tuning::Problem problem(config, kind, args.robust, nullptr,
                                args.joint ? std::optional<int>(static_cast<int>(*args.joint) - 1) : std::nullopt);

  install_stop_handlers();
  tuning::Progress progress;
  tuning::TuneResult r;
  double elapsed = 0.0;
  {
    const TerminalProgress shown([&](double t) {
      return fmt::format("  {:>7} evaluations   best merit {:<12.6g}   {:6.1f} s", progress.evaluations.load(),
                         progress.best_merit.load(), t);
    });
    r = tuning::tune(problem, &stop_requested(), &progress, ranks);
    elapsed = shown.elapsed();
  }
  const int code = r.status == tuning::TuneStatus::Interrupted                                      ? 130
                   : r.status == tuning::TuneStatus::Ok || r.status == tuning::TuneStatus::TimeLimit ? 0
                                                                                                      : 1;
  if (!folder) return code;  // another rank: the exit status rank 0 gives

  const bool plotted = report::write_tune_outputs(*folder, "", problem, r, config, report::provenance(command_line),
                                                  config_header(command_line), design ? &*design : nullptr);
  // The tuned gains on the three-phase plant itself (and, when the search ran on it, on its DC-equivalent).
  std::string three_phase_lines;
  if (three_phase && r.status != tuning::TuneStatus::Interrupted) {
    const report::ThreePhaseScores scores = report::three_phase_scores(config, kind, r.gains);
    folder->write("three_phase.json", scores.json.dump(2) + "\n");
    three_phase_lines = scores.lines;
  }
  ordered_json run{{"elapsed_s", elapsed}, {"threads", resolve_threads(config.tuning.threads)}};
  if (ranks) run["ranks"] = ranks->size();
  folder->write("run.json", run.dump(2) + "\n");
  // An interrupted run never replaces an earlier folder (OutputFolder::commit_interrupted).
  if (r.status == tuning::TuneStatus::Interrupted ? !folder->commit_interrupted() : (folder->commit(), false)) {
    fmt::print("tuning interrupted: nothing written, the earlier folder {} is kept as it was\n", folder->dir().string());
    return 130;
  }
  // A signal while the results were written or drawn: the search is complete, the figures may not be.
  const bool stopped_late = r.status != tuning::TuneStatus::Interrupted && stop_requested().load();

  const std::string which = n == 1 ? "" : args.joint ? fmt::format(", joint {} of {}", *args.joint, n) : fmt::format(", {} joints", n);
  fmt::print("{} tuning{}{}: {} ({} evaluations, {}, {} starts{}, {:.1f} s)\n", display_name(config.scenario.controller),
             args.robust ? " (robust)" : "", which, to_string(r.status), r.evaluations(), r.algorithm, r.starts,
             ranks ? fmt::format(", {} ranks", ranks->size()) : "", elapsed);
  if (!r.message.empty()) fmt::print("  note: {}\n", r.message);
  if (design) fmt::print("{}", tuning::bound_line(*design));
  fmt::print("{}", report::tune_summary(problem, r, config));
  if (!three_phase_lines.empty())
    fmt::print("the tuned gains (searched on the {}; docs/model.md section 11):\n{}",
               config.tuning.bldc == "dc_equivalent" ? "DC-equivalent" : "three-phase plant", three_phase_lines);
  fmt::print("wrote {}/: gains.json, history.csv, config.toml{}{}\n", folder->dir().string(), three_phase_lines.empty() ? "" : ", three_phase.json",
             plotted ? ", convergence.svg, response.svg" : "");
  if (stopped_late) fmt::print("interrupted while the figures were drawn: the figures may be missing (gnuplot tune.gp)\n");
  return stopped_late ? 130 : code;
}

}  // namespace fjtune::cli
