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

// gains.json's "design" record of a Ks sized by the bound: {"kind": "bound", "bound", "at_time",
// "scenario", "deltas", "terms", "margin", "Ks", ...}.
nlohmann::ordered_json design_json(const tuning::UncertaintyBound& b);

// The terminal's table of a search: each gain before and after, the cost (`cost*` when robust)
// and its terms, the margins of the loop before and after, and the candidates refused as unstable.
std::string tune_summary(const tuning::Problem& problem, const tuning::TuneResult& result, const Config& config);

}  // namespace fjtune::report
