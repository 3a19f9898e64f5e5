#pragma once
// One function per subcommand; main() only dispatches. Each returns the process exit code:
// 0 success, 1 a run that diverged or failed, 2 bad usage (thrown as InputError), 3 an I/O
// failure (IoError: a full disk, an unwritable stream), 130 interrupted (SIGINT, SIGTERM, SIGHUP).
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/config.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/robustness/robustness.hpp"

namespace fjtune {
class Ranks;
}

namespace fjtune::report {
class OutputFolder;
}

namespace fjtune::cli {

// What every scenario-reading subcommand accepts.
struct ScenarioArgs {
  std::optional<std::string> config;  // --config FILE.toml
  std::vector<std::string> sets;      // --set KEY=VALUE, in order
};

struct SimulateArgs {
  ScenarioArgs scenario;
  std::optional<std::string> gains;       // --gains gains.json (from fjtune tune)
  std::optional<std::string> controller;  // pi | smc, overrides controller.type
  std::optional<std::string> out;         // default results/simulate/<controller>
  long log_every = 1;
  bool experiment = false;  // PRBS dither on, and experiment.csv in docs/model.md section 7's format
  bool force = false;
};

struct TuneArgs {
  ScenarioArgs scenario;
  std::optional<std::string> controller;  // pi | smc, overrides controller.type
  std::optional<std::string> out;         // default results/tune/<controller>[_robust]
  std::optional<unsigned long long> seed; // overrides tuning.seed
  std::optional<long> joint;              // --joint J (1-based): an arm's joint J only, the others held
  std::optional<std::string> design;      // --design bound: Ks from the uncertainty set (tuning/design.hpp)
  std::optional<std::string> cost;        // --cost motor|link: a named weight vector (TuningSpec::named_weights)
  bool robust = false;
  bool force = false;
};

struct IdentifyArgs {
  ScenarioArgs scenario;                  // the nominal set the search starts from
  std::vector<std::string> logs;          // --log FILE.csv (docs/model.md section 7), repeatable: one fit
  std::optional<std::string> columns;     // --columns t=time_s,I=iq:mA,...: the logs' column names and units
  std::optional<double> counts_per_rev;   // --counts-per-rev N: what a bare ":counts" means
  std::vector<std::string> validate;      // --validate FILE.csv, repeatable: held-out logs
  long max_samples = 200000;              // a longer log is fit on windows spread over it
  int windows = 20;                       // how many
  std::optional<std::string> free;        // --free R,L,KE (replaces the default free set)
  std::optional<std::string> fix;         // --fix K (removed from the free set)
  std::optional<std::string> truth;       // --truth FILE.toml: its plant.* as true values, to compare
  std::optional<std::string> out;         // default results/identify
  long segment = 500;                     // samples per shooting segment
  std::string loss = "none";              // none | huber | cauchy
  double loss_scale = 3.0;                // in noise standard deviations
  int max_iterations = 200;
  int current_delay = 0;                  // --current-delay N: the current sensor's known delay, samples
  int max_current_delay = 5;              // --max-current-delay N: the search's range (--free current_delay)
  int substeps = 0;                       // --substeps N: RK4 steps per sample in the fit (0: automatic)
  bool force = false;
};

struct RobustnessArgs {
  ScenarioArgs scenario;
  std::optional<std::string> controllers;   // --controllers (default pi,smc without --candidate)
  std::vector<std::string> gains;           // --gains gains.json, one per controller
  std::vector<std::string> candidates;      // --candidate "LABEL=PATH", repeatable
  std::optional<long> samples;              // overrides robustness.samples
  std::optional<unsigned long long> seed;   // overrides uncertainty.seed
  std::string analyses = "sweeps,montecarlo,worst,margins";  // --analyses: which run
  std::optional<std::string> out;           // default results/robustness
  bool force = false;
};

struct StudyArgs {
  ScenarioArgs scenario;
  std::string out = "results/study";
  bool force = false;
};

struct AnalyzeArgs {
  ScenarioArgs scenario;
  std::optional<std::string> gains;       // --gains gains.json (from fjtune tune)
  std::optional<std::string> controller;  // pi | smc | sta (sta: no linearisation, exit 2)
  std::optional<std::string> out;         // default results/analyze/<controller>
  std::optional<std::string> at;          // --at q=VALUE: the hold's link angle, rad
  bool force = false;
};

struct ConfigArgs {
  ScenarioArgs scenario;
  bool keys = false;
  std::string format = "table";  // --keys: table (the keys alone) or markdown (docs/config.md)
};

int run_simulate(const SimulateArgs& args, const std::vector<std::string>& command_line);
int run_tune(const TuneArgs& args, const std::vector<std::string>& command_line);
int run_identify(const IdentifyArgs& args, const std::vector<std::string>& command_line);
// Ceres's own diagnostics (glog) go to `file`, not to stderr (created at the first message).
void route_solver_diagnostics(const std::filesystem::path& file);
int run_robustness(const RobustnessArgs& args, const std::vector<std::string>& command_line);
int run_study(const StudyArgs& args, const std::vector<std::string>& command_line);
int run_config(const ConfigArgs& args);
int run_analyze(const AnalyzeArgs& args, const std::vector<std::string>& command_line);

// tune --cost NAME (TuningSpec::named_weights): a --set for every tuning.cost weight, then the
// user's own (which may override one); none without a name; an unknown name is an InputError.
std::vector<std::string> cost_sets(const std::optional<std::string>& cost, const std::vector<std::string>& user_sets);
// --set arguments for a --controller flag and a --gains file, to go before the user's own.
std::vector<std::string> controller_sets(const std::optional<std::string>& controller,
                                         const std::optional<std::string>& gains_file,
                                         const std::vector<std::string>& user_sets);

// While alive, prints line(elapsed seconds) on stderr every 0.25 s when stderr is a terminal;
// the destructor stops it and clears the line.
class TerminalProgress {
 public:
  explicit TerminalProgress(std::function<std::string(double)> line);
  ~TerminalProgress();
  TerminalProgress(const TerminalProgress&) = delete;
  TerminalProgress& operator=(const TerminalProgress&) = delete;
  double elapsed() const;

 private:
  std::function<std::string(double)> line_;
  std::chrono::steady_clock::time_point start_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

// The ranks of an `mpirun -np K fjtune robustness|tune --robust` launch (fjtune/ranks.hpp; main
// sets them from src/cli/mpi.cpp; null: one process). Every rank computes its share; rank 0 alone
// makes the output folder, writes the files and prints (writes_results()).
const Ranks* process_ranks();
void set_process_ranks(const Ranks* ranks);
bool writes_results();

// SIGINT, SIGTERM and SIGHUP set this flag (installed by install_stop_handlers) for long commands.
void install_stop_handlers();
const std::atomic<bool>& stop_requested();

// The configuration with FJTUNE_THREADS (an integer from 0 to 1024; 0 or unset: every core) as
// the thread count of the tuning and robustness runs the configuration leaves at 0: one command
// line can then be run with any thread count and give the same files. Otherwise InputError.
Config with_environment_threads(Config config);
// Bytes of memory a run may use: FJTUNE_MEMORY_LIMIT (bytes, or with K, M, G) if set, else the
// system's MemAvailable. check_memory refuses (InputError) work that needs more than 90 % of it,
// before the work starts: `what` says which input asks for it, `instead` what to do.
double memory_available();
void check_memory(double bytes, const std::string& what, const std::string& instead);
// The checks of the commands that can ask for more memory than there is, shared by the CLI and the
// Python module (each refuses with InputError, naming the key): a simulation's log of
// `log_every`-th samples; a robustness analysis's draws of `candidates`; a robust tuning's plants
// (every rank of an mpirun holds them all).
void check_simulation_memory(const Scenario& sc, long log_every);
void check_robustness_memory(const Config& config, std::size_t candidates);
void check_robust_tuning_memory(const Config& config);
// An identification's fitted samples (each log's rows, at most `max_samples` of each when > 0; an
// arm's cost grows with the square of its joints).
void check_identify_memory(const std::vector<const identification::ExperimentLog*>& logs, long max_samples);

// The header lines of every resolved config.toml: version and the command that wrote it.
std::vector<std::string> config_header(const std::vector<std::string>& command_line);

}  // namespace fjtune::cli
