#pragma once
// What `fjtune tune` writes (gains.json, history.csv, convergence.csv, config.toml, the default
// and tuned trajectories, convergence.svg, response.svg) and prints.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/config.hpp"
#include "fjtune/tuning/design.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune::report {

class OutputFolder;

// Writes a tuning result into `subdir` of the folder ("" for the top): gains.json, history.csv,
// convergence.csv, config.toml (replays the tuned gains), the default and tuned trajectories and
// the figures; true if they were drawn. `design` (tune --design bound): gains.json's "design" record.
bool write_tune_outputs(const OutputFolder& folder, const std::string& subdir, const tuning::Problem& problem,
                        const tuning::TuneResult& result, const Config& config, const nlohmann::ordered_json& provenance,
                        const std::vector<std::string>& config_header, const tuning::UncertaintyBound* design = nullptr);

// gains.json's object: the tuned gains, cost, terms, metrics, constraints, margins, the initial
// gains' assessment, the nominal model (and, robust, the set; `design`, its record). With
// `provenance`, also its "provenance" and "config" (the file); the Python module's tune() returns
// it without.
nlohmann::ordered_json tune_json(const tuning::Problem& problem, const tuning::TuneResult& result, const Config& config,
                                 const tuning::UncertaintyBound* design = nullptr,
                                 const nlohmann::ordered_json* provenance = nullptr);

// The three-phase drive (plant.bldc.enabled): the tuned gains run on the drive and on its
// DC-equivalent (docs/model.md 11.8). `json` is three_phase.json ({"three_phase", "dc_equivalent":
// metrics.json's object with its "cost"; "searched_on": tuning.bldc}), `lines` the terminal's.
struct ThreePhaseScores {
  nlohmann::ordered_json json;
  std::string lines;
};
ThreePhaseScores three_phase_scores(const Config& config, ControllerKind kind, const std::vector<double>& gains);

// gains.json's "design" record of a Ks sized by the bound: {"kind": "bound", "bound", "at_time",
// "scenario", "deltas", "terms", "margin", "Ks", ...}.
nlohmann::ordered_json design_json(const tuning::UncertaintyBound& b);

// The terminal's table of a search: each gain before and after, the cost (`cost*` when robust)
// and its terms, the margins of the loop before and after, and the candidates refused as unstable.
std::string tune_summary(const tuning::Problem& problem, const tuning::TuneResult& result, const Config& config);

}  // namespace fjtune::report
