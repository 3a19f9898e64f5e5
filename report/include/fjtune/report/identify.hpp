#pragma once
// What `fjtune identify` writes (identified.json, nominal.toml, config.toml, fit.csv, fit.svg,
// residuals.svg; with result.validation, validation_K.csv and validation.svg) and prints (the
// table of the estimates).
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/config.hpp"
#include "fjtune/identification/identify.hpp"

namespace fjtune::report {

class OutputFolder;

// The true values joint by joint (--truth; an arm's n sets), or none: empty.
using Truth = std::vector<PlantParams<double>>;

// identified.json's object (write_identify_outputs writes it, with "interrupted" when so); `truth`
// may be empty, `provenance` goes in as it is.
nlohmann::ordered_json identified_json(const identification::ExperimentLog& log, const identification::IdentifyOptions& options,
                                       const identification::IdentifyResult& result, const Truth& truth,
                                       const nlohmann::ordered_json& provenance);

// Writes an identification into `subdir` of the folder ("" for the top): identified.json,
// nominal.toml (the identified set as [nominal] and [plant]), config.toml, fit.csv and the
// figures; true if drawn. `interrupted`: marked in identified.json, and the figures not drawn.
bool write_identify_outputs(const OutputFolder& folder, const std::string& subdir,
                            const identification::ExperimentLog& log, const identification::IdentifyOptions& options,
                            const identification::IdentifyResult& result, const std::optional<PlantParams<double>>& truth,
                            const Config& config, const nlohmann::ordered_json& provenance,
                            const std::vector<std::string>& config_header, bool interrupted);
bool write_identify_outputs(const OutputFolder& folder, const std::string& subdir,
                            const identification::ExperimentLog& log, const identification::IdentifyOptions& options,
                            const identification::IdentifyResult& result, const Truth& truth, const Config& config,
                            const nlohmann::ordered_json& provenance, const std::vector<std::string>& config_header,
                            bool interrupted);

// The table of initial, equation-error, identified (± standard error) and, with `truth`, true
// values: Markdown, or fixed-width for the terminal.
std::string identification_table(const identification::IdentifyResult& result,
                                  const std::optional<PlantParams<double>>& truth, bool markdown);
std::string identification_table(const identification::IdentifyResult& result, const Truth& truth, bool markdown);

// The terminal's lines of --validate: each held-out log's fit % and NRMSE per channel.
std::string validation_summary(const std::vector<identification::Validation>& validations);

// The terminal's lines after the table: each channel's fit, the solver, the warnings.
std::string identification_summary(const identification::IdentifyResult& result);

}  // namespace fjtune::report
