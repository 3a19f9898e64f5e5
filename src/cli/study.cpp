// fjtune study: the paper's comparison end to end, into one folder (fjtune/study/study.hpp).
#include <fmt/format.h>

#include "commands.hpp"
#include "fjtune/config.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/study/study.hpp"

namespace fjtune::cli {

int run_study(const StudyArgs& args, const std::vector<std::string>& command_line) {
  const Config config = with_environment_threads(load_config(args.scenario.config, args.scenario.sets));
  report::OutputFolder folder(args.out, args.force, "study.json");
  install_stop_handlers();
  study::Hooks hooks;
  hooks.stop = &stop_requested();
  hooks.progress = [](const std::string& line) { fmt::print(stderr, "{}\n", line); };
  hooks.route_solver_diagnostics = route_solver_diagnostics;
  const study::Outcome outcome =
      study::run(config, folder, report::provenance(command_line), config_header(command_line), hooks);
  if (outcome.interrupted()) {
    if (folder.commit_interrupted())
      fmt::print("study interrupted after part {}; wrote {}/report.md\n", outcome.completed_parts, folder.dir().string());
    else
      fmt::print("study interrupted after part {}; nothing written: the earlier study in {} is kept as it was\n",
                 outcome.completed_parts, folder.dir().string());
    return 130;
  }
  folder.commit();
  fmt::print("{}\nwrote {}/report.md\n", report::metrics_table({"PI", "SMC", "PI tuned", "SMC tuned"}, outcome.metrics, false),
             folder.dir().string());
  return outcome.runs_ok ? 0 : 1;
}

}  // namespace fjtune::cli
