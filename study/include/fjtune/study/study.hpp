#pragma once
// fjtune study: the paper's comparison end to end, into one folder.
//   1. PI and SMC at the resolved scenario (docs/model.md's defaults with no arguments): figures 5-9
//      side by side, the metrics table, the paper's claim checked with numbers;
//   2. both controllers tuned on the nominal model with the same cost, and compared again;
//   3. an identification experiment on a plant 20-40 % off the datasheet (configs/experiment.toml),
//      identified from its log, true against identified; then both controllers tuned on the
//      datasheet, on the identified model and on the truth, each assessed on the true plant.
//   4. robustness of both controllers (sweeps, Monte Carlo, worst case, margins), with the paper's
//      gains and the gains tuned on the datasheet, then with the gains tuned on the identified model;
//      and the row-by-row comparison of those designs;
//   5. the contest (fjtune/study/contest.hpp): PI, SMC, ISMC and STA, each at the paper's gains,
//      tuned on the nominal model, tuned under Ms <= 2, robust-tuned and (the sliding-mode family)
//      sized by the matched-uncertainty bound, scored on held-out draws with the untrackable
//      plants apart, bootstrap intervals on P(spec) and on the median-cost ratio;
//   6. the two-link arm (docs/model.md section 8): both controllers tuned on it, and their robustness.
// report.html ties it together and links the robustness sub-reports. The analysis of parts 3-4
// is fjtune/study/comparison.hpp's, part 5's fjtune/study/contest.hpp's.
#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/config.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune::report {
class OutputFolder;
}

namespace fjtune::study {

struct Hooks {
  const std::atomic<bool>* stop = nullptr;  // set: the parts complete so far are written, the rest skipped
  std::function<void(const std::string&)> progress;  // a line as each part starts ("study: ... ...")
  // Where the identification's solver diagnostics go (the caller routes glog), before the fit.
  std::function<void(const std::filesystem::path&)> route_solver_diagnostics;
};

struct Outcome {
  int completed_parts = 6;  // fewer: interrupted after that part
  bool interrupted() const { return completed_parts < 6; }
  // The runs of parts 1 and 2, in the order PI, SMC, PI tuned, SMC tuned (those run).
  std::vector<Metrics> metrics;
  bool runs_ok = false;  // every one of those four runs Ok
};

// Runs the study of `config` and writes it into the (uncommitted) folder: report.md, report.html,
// study.json, metrics.md, config.toml and the parts' folders; the caller commits.
Outcome run(const Config& config, const report::OutputFolder& folder, const nlohmann::ordered_json& provenance,
            const std::vector<std::string>& config_header, const Hooks& hooks);

}  // namespace fjtune::study
