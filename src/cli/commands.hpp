#pragma once
// One function per subcommand; main() only dispatches. Each returns the process exit code:
// 0 success, 1 a run that diverged or failed, 2 bad usage (thrown as InputError).
#include <optional>
#include <string>
#include <vector>

namespace fjtune::cli {

// What every scenario-reading subcommand accepts.
struct ScenarioArgs {
  std::optional<std::string> config;  // --config FILE.toml
  std::vector<std::string> sets;      // --set KEY=VALUE, in order
};

struct SimulateArgs {
  ScenarioArgs scenario;
  std::optional<std::string> controller;  // pi | smc, overrides controller.type
  std::optional<std::string> out;         // default results/simulate/<controller>
  long log_every = 1;
  bool force = false;
};

struct StudyArgs {
  ScenarioArgs scenario;
  std::string out = "results/study";
  bool force = false;
};

struct ConfigArgs {
  ScenarioArgs scenario;
  bool keys = false;
};

int run_simulate(const SimulateArgs& args, const std::vector<std::string>& command_line);
int run_study(const StudyArgs& args, const std::vector<std::string>& command_line);
int run_config(const ConfigArgs& args);

// The header lines of every resolved config.toml: version and the command that wrote it.
std::vector<std::string> config_header(const std::vector<std::string>& command_line);

}  // namespace fjtune::cli
