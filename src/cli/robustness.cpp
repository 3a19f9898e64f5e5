// fjtune robustness: how each controller degrades with parameter error (see
// robustness/include/fjtune/robustness/robustness.hpp); the candidates, the files (report.md,
// report.html, samples.csv, summary.json, figures) and the terminal table are
// fjtune/report/robustness.hpp's.
#include <fmt/format.h>

#include <optional>

#include "commands.hpp"
#include "inputs.hpp"
#include "fjtune/config.hpp"
#include "fjtune/ranks.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/report/robustness.hpp"
#include "fjtune/robustness/robustness.hpp"

namespace fjtune::cli {
using nlohmann::ordered_json;
namespace rb = robustness;

int run_robustness(const RobustnessArgs& args, const std::vector<std::string>& command_line) {
  std::vector<std::string> sets = args.scenario.sets;
  if (args.samples) sets.push_back(fmt::format("robustness.samples={}", *args.samples));
  if (args.seed) sets.push_back(fmt::format("uncertainty.seed={}", *args.seed));
  const rb::Analyses which = rb::parse_analyses(args.analyses);
  const Config config = with_environment_threads(load_config(args.scenario.config, sets));
  const std::vector<rb::Candidate> candidates = report::robustness_candidates(config, args.controllers, args.gains, args.candidates);
  check_robustness_memory(config, candidates.size());
  // Under mpirun every rank runs its share of the analysis; rank 0 alone writes and prints. Every
  // rank must have resolved the same configuration and read the same files (checked before any work).
  const Ranks* ranks = process_ranks();
  if (ranks) {
    RankInputs inputs(config, args.scenario.config);
    inputs.option("--controllers", args.controllers.value_or("(default)"));
    inputs.option("--analyses", args.analyses);
    for (std::size_t i = 0; i < args.gains.size(); ++i) inputs.file(fmt::format("--gains file {}", i + 1), args.gains[i]);
    for (std::size_t i = 0; i < args.candidates.size(); ++i) {
      const std::string& c = args.candidates[i];
      const std::size_t eq = c.find('=');
      inputs.option(fmt::format("--candidate {} (label)", i + 1), c.substr(0, eq));
      if (eq != std::string::npos) inputs.file(fmt::format("--candidate {} file", i + 1), c.substr(eq + 1));
    }
    agree_across_ranks(ranks, inputs);
  }
  std::optional<report::OutputFolder> folder;
  if (writes_results()) folder.emplace(args.out.value_or("results/robustness"), args.force);
  install_stop_handlers();

  std::atomic<long> progress{0};
  rb::Analysis a;
  double elapsed = 0.0;
  {
    const TerminalProgress shown([&](double t) { return fmt::format("robustness: {} simulations, {:.1f} s", progress.load(), t); });
    a = rb::analyse(candidates, config, &stop_requested(), &progress, which, ranks);
    elapsed = shown.elapsed();
  }
  const long simulations = sum_over_ranks(ranks, progress.load());
  if (!folder) return a.interrupted ? 130 : 0;

  const report::RobustnessReport rep =
      report::write_robustness_report(*folder, "", candidates, a, config, report::provenance(command_line),
                                      config_header(command_line), "fjtune robustness report");
  ordered_json run{{"elapsed_s", elapsed}, {"simulations", simulations}};
  if (ranks) run["ranks"] = ranks->size();
  folder->write("run.json", run.dump(2) + "\n");
  // An interrupted run never replaces an earlier folder (OutputFolder::commit_interrupted).
  if (a.interrupted ? !folder->commit_interrupted() : (folder->commit(), false)) {
    fmt::print("robustness interrupted: nothing written, the earlier folder {} is kept as it was\n", folder->dir().string());
    return 130;
  }
  // A signal while the report was written or drawn: the analysis is complete, the figures may not be.
  const bool stopped_late = !a.interrupted && stop_requested().load();

  fmt::print("robustness of {} over {} draws ({} simulations{}, {:.1f} s){}\n", fmt::join(a.labels, ", "), a.samples.size(),
             simulations, ranks ? fmt::format(" on {} ranks", ranks->size()) : "", elapsed, a.interrupted ? ": INTERRUPTED" : "");
  fmt::print("{}", report::robustness_glance_table(a));
  fmt::print("wrote {}/: report.html, report.md, summary.json, {}config.toml{}\n", folder->dir().string(),
             a.ran.monte_carlo ? "samples.csv, " : "", rep.figures.empty() ? "" : fmt::format(", {} figures", rep.figures.size()));
  if (stopped_late) fmt::print("interrupted while the figures were drawn: the figures may be missing (gnuplot figures.gp)\n");
  return a.interrupted || stopped_late ? 130 : 0;
}

}  // namespace fjtune::cli
