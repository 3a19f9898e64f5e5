#pragma once
// What `fjtune robustness` writes (report.md, report.html with its figures inlined, summary.json,
// samples.csv, config.toml, candidates/<label>.toml, the figures and their data) and prints, and
// the candidates its command line names.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/config.hpp"
#include "fjtune/robustness/robustness.hpp"

namespace fjtune::report {

class OutputFolder;

struct RobustnessReport {
  std::string markdown;                      // report.md
  nlohmann::ordered_json summary;            // summary.json
  std::vector<std::string> figures;          // SVGs drawn (empty without gnuplot)
  std::vector<std::string> missing_figures;  // referenced by report.html but absent
};

// Writes a robustness analysis into `subdir` of the folder ("" for the top): report.md,
// report.html (figures inlined), summary.json, samples.csv, config.toml, candidates/<label>.toml,
// the figures' data and the figures (not drawn when the analysis was interrupted).
RobustnessReport write_robustness_report(const OutputFolder& folder, const std::string& subdir,
                                         const std::vector<robustness::Candidate>& candidates,
                                         const robustness::Analysis& analysis, const Config& config,
                                         const nlohmann::ordered_json& provenance,
                                         const std::vector<std::string>& config_header, const std::string& title);

// summary.json's object: per candidate the nominal run, the Monte Carlo (cost and metric
// summaries, P(spec), P(stable), Ms, win rates), the worst cases, margins and sweeps of the analyses
// that ran, then the box and the spec. With `shown_dir` (the folder as the terminal shows it) each
// worst case carries its "replay" command; with `provenance`, the "provenance" record. The Python
// module's robustness() returns it without either.
nlohmann::ordered_json robustness_summary_json(const std::vector<robustness::Candidate>& candidates,
                                               const robustness::Analysis& analysis, const Config& config,
                                               const std::string* shown_dir = nullptr,
                                               const nlohmann::ordered_json* provenance = nullptr);

// The terminal's table: report.md's "at a glance" rows with short labels, one column a candidate.
std::string robustness_glance_table(const robustness::Analysis& analysis);

// The candidates of --controllers pi,smc (labels pi, smc; pi_tuned, … when a --gains file
// replaces their gains). InputError on an unknown or repeated controller, two files for one
// controller, or a file for a controller not listed.
std::vector<robustness::Candidate> robustness_candidates(const Config& config, const std::string& controllers,
                                                         const std::vector<std::string>& gains_files);

// The candidates of a command line with --candidate "LABEL=PATH" (repeatable): each a gains.json of
// any controller under its own label (letters, digits, spaces and _ - . +; it names the files of
// the report). Without any, robustness_candidates(controllers or "pi,smc", gains_files); with
// some, the --controllers ones first (only when --controllers is given; --gains needs it), then
// each --candidate in order. InputError, naming the option and the file, on a malformed
// argument, a bad label, a label used twice (by a --candidate or a --controllers candidate), a
// file that cannot be read or a file for another joint count.
std::vector<robustness::Candidate> robustness_candidates(const Config& config, const std::optional<std::string>& controllers,
                                                         const std::vector<std::string>& gains_files,
                                                         const std::vector<std::string>& labelled);

}  // namespace fjtune::report
