// fjtune simulate: one closed-loop run into an output folder.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <csignal>
#include <cstdlib>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <limits>

#include "commands.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/analysis.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/gains_file.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/version.hpp"

namespace fjtune::cli {

std::vector<std::string> config_header(const std::vector<std::string>& command_line) {
  std::string command;
  for (const std::string& a : command_line) {
    std::string word = report::shell_quote(a);
    std::replace(word.begin(), word.end(), '\n', ' ');  // a comment line stays one line
    command += (command.empty() ? "" : " ") + word;
  }
  return {fmt::format("Resolved configuration written by fjtune {} ({})", kVersion, kGitDescribe),
          "command: " + command,
          "Replay: fjtune simulate --config config.toml (this file holds every key)"};
}

Config with_environment_threads(Config config) {
  const char* env = std::getenv("FJTUNE_THREADS");
  if (!env || !*env) return config;
  const std::string text(env);
  const bool digits = text.size() <= 4 && text.find_first_not_of("0123456789") == std::string::npos;
  const long n = digits ? std::stol(text) : -1;
  if (n < 0 || n > 1024)
    throw InputError("FJTUNE_THREADS=" + text.substr(0, 40) + ": expected an integer from 1 to 1024 (0 or unset: every core)");
  if (config.tuning.threads == 0) config.tuning.threads = n;
  if (config.robustness.threads == 0) config.robustness.threads = n;
  return config;
}

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }
}  // namespace

void install_stop_handlers() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGHUP, on_stop_signal);  // the terminal closed: keep what is complete, as for Ctrl-C
  report::stop_figures_on(&g_stop);  // gnuplot is ended by the flag, not by a race with the signal
}
const std::atomic<bool>& stop_requested() { return g_stop; }

double memory_available() {
  if (const char* env = std::getenv("FJTUNE_MEMORY_LIMIT")) {
    const std::string text(env);
    std::size_t used = 0;
    double value = -1.0;
    try {
      value = std::stod(text, &used);
    } catch (const std::exception&) {
    }
    const std::string unit = text.substr(used);
    const double scale = unit.empty() ? 1.0 : unit == "K" ? 1024.0 : unit == "M" ? 1048576.0 : unit == "G" ? 1073741824.0 : -1.0;
    if (!(value > 0) || scale < 0 || !std::isfinite(value))
      throw InputError(fmt::format("FJTUNE_MEMORY_LIMIT={}: expected a positive number of bytes, optionally with K, M or G",
                                   text));
    return value * scale;
  }
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  double kib = 0.0;
  std::string unit;
  while (meminfo >> key >> kib >> unit)
    if (key == "MemAvailable:") return kib * 1024.0;
  return std::numeric_limits<double>::infinity();  // unknown: the run will tell
}

void check_memory(double bytes, const std::string& what, const std::string& instead) {
  const double available = memory_available();
  if (bytes <= 0.9 * available) return;
  throw InputError(fmt::format("{}: that needs about {:.3g} GB of memory, more than the {:.3g} GB available{}; use {}",
                               what, bytes / 1e9, available / 1e9,
                               std::getenv("FJTUNE_MEMORY_LIMIT") ? " (FJTUNE_MEMORY_LIMIT)" : "", instead));
}

void check_simulation_memory(const Scenario& sc, long log_every) {
  const double rows = static_cast<double>(sc.sample_count()) / static_cast<double>(log_every) + 1.0;
  check_memory(rows * sizeof(LogRow), fmt::format("simulation.t_end = {:g} s at simulation.Ts = {:g} s keeps {:.3g} "
                                                  "samples (--log-every {})", sc.simulation.t_end, sc.simulation.Ts,
                                                  rows, log_every),
               "a larger --log-every or a shorter simulation.t_end");
}

void check_robustness_memory(const Config& config, std::size_t candidates) {
  // Every draw's outcome is kept for the quantiles and samples.csv: about 2 kB a draw and a
  // candidate (measured: 43 GB for 1e7 draws of two).
  check_memory(static_cast<double>(config.robustness.samples) * (256.0 + 2048.0 * static_cast<double>(candidates)),
               fmt::format("robustness.samples = {} draws of {} candidates", config.robustness.samples, candidates),
               "fewer --samples");
}

void check_robust_tuning_memory(const Config& config) {
  // A robust search's rounds hold every chain's plants at once (the chains in lockstep): about
  // 7 kB a plant and 8 kB more a plant and chain (measured for 20,000 plants of one joint: 291 MB
  // with one chain, 762 MB with the default four). Every rank of an mpirun builds the whole set.
  if (config.uncertainty.set != ScenarioSet::Samples) return;
  const double chains = config.tuning.global_algorithm == "GN_DIRECT_L" ? 1.0 : static_cast<double>(std::max<long>(config.tuning.starts, 1));
  check_memory(static_cast<double>(config.uncertainty.samples) * (7e3 + 8e3 * chains),
               fmt::format("uncertainty.samples = {} plants in every robust assessment of {} chains (tuning.starts)",
                           config.uncertainty.samples, chains),
               "fewer uncertainty.samples (a few hundred settle the robust cost's mean or CVaR) or fewer tuning.starts");
}

void check_identify_memory(const std::vector<const identification::ExperimentLog*>& logs, long max_samples) {
  // The residuals and Jacobians of every fitted sample are held: about 4.5 kB a sample (measured:
  // 8.4 GB for 2 million rows); an arm's grow with the square of its joints. A log longer than
  // --max-samples is fit on windows of it (docs/commands.md, "Long logs").
  if (logs.empty()) return;
  double fitted_samples = 0.0, bytes = 0.0;
  for (const identification::ExperimentLog* l : logs) {
    const double n = static_cast<double>(max_samples > 0 ? std::min<long>(static_cast<long>(l->size()), max_samples)
                                                         : static_cast<long>(l->size()));
    fitted_samples += n;
    bytes += n * 4608.0 * l->joints * l->joints;
  }
  check_memory(bytes, fmt::format("{}: {} samples to fit", logs.front()->source, static_cast<long>(fitted_samples)),
               "a shorter log (fewer rows) or a smaller --max-samples");
}

TerminalProgress::TerminalProgress(std::function<std::string(double)> line)
    : line_(std::move(line)), start_(std::chrono::steady_clock::now()) {
  if (!::isatty(STDERR_FILENO) || !writes_results()) return;
  // Each line clears what is left of the one before (ESC [K: erase to the end of the line), so a
  // shorter line never shows the tail of a longer one; a terminal only (isatty above).
  thread_ = std::thread([this] {
    while (!done_.load()) {
      fmt::print(stderr, "\r{}\x1b[K", line_(elapsed()));
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    fmt::print(stderr, "\r\x1b[K");
  });
}

TerminalProgress::~TerminalProgress() {
  done_ = true;
  if (thread_.joinable()) thread_.join();
}

double TerminalProgress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::vector<std::string> cost_sets(const std::optional<std::string>& cost, const std::vector<std::string>& user_sets) {
  std::vector<std::string> sets;
  if (cost) {
    const auto weights = TuningSpec::named_weights(*cost);
    if (!weights) throw InputError(fmt::format("--cost {}: expected one of {}", *cost, fmt::join(TuningSpec::kNamedCosts, ", ")));
    for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
      sets.push_back(fmt::format("tuning.cost.{}={}", kMetricInfo[i].name, (*weights)[i]));
  }
  sets.insert(sets.end(), user_sets.begin(), user_sets.end());
  return sets;
}

std::vector<std::string> controller_sets(const std::optional<std::string>& controller,
                                         const std::optional<std::string>& gains_file,
                                         const std::vector<std::string>& user_sets) {
  std::vector<std::string> sets;
  if (gains_file) {
    const report::GainsFile g = report::read_gains_file(*gains_file);
    if (controller && *controller != to_string(g.controller))
      throw InputError(fmt::format("--controller {} contradicts {}, which holds {} gains", *controller,
                                   *gains_file, to_string(g.controller)));
    sets = report::gains_as_sets(g);
    // A later controller.type would run another controller with its own gains: the file's unused.
    for (const std::string& s : user_sets) {
      const std::string key = "controller.type=";
      if (s.rfind(key, 0) != 0) continue;
      std::string value = s.substr(key.size());
      value.erase(std::remove(value.begin(), value.end(), '"'), value.end());
      if (value != to_string(g.controller))
        throw InputError(fmt::format("--set {} contradicts {}, which holds {} gains", s, *gains_file, to_string(g.controller)));
    }
  }
  if (controller) sets.push_back("controller.type=" + *controller);
  sets.insert(sets.end(), user_sets.begin(), user_sets.end());
  return sets;
}

// One panel for a joint; an arm's joints one panel row each.
std::vector<report::Panel> figure_panels(const Scenario& sc, const SimResult& result) {
  const std::size_t rows = result.log.size() / static_cast<std::size_t>(result.joints);
  if (sc.joints == 1) return {{display_name(sc.controller), "trajectory.csv", sc.plant[0].Kt, rows}};
  std::vector<report::Panel> panels;
  for (int j = 0; j < sc.joints; ++j) {
    const PlantParams<double>& p = sc.plant[static_cast<std::size_t>(j)];
    panels.push_back({fmt::format("{}, joint {}", display_name(sc.controller), j + 1), "trajectory.csv", p.Kt, rows, j, sc.joints, p.N});
  }
  return panels;
}

int run_simulate(const SimulateArgs& args, const std::vector<std::string>& command_line) {
  if (args.experiment && args.log_every != 1)
    throw InputError("--log-every " + std::to_string(args.log_every) +
                     " with --experiment: an identification log needs every sample (docs/model.md section 7)");
  const Config config = with_environment_threads(load_config(args.scenario.config, controller_sets(args.controller, args.gains, args.scenario.sets)));
  const Scenario& sc = config.scenario;
  const std::string name = to_string(sc.controller);
  check_simulation_memory(sc, args.log_every);
  std::optional<report::GainsFile> gains_file;
  if (args.gains) {
    gains_file = report::read_gains_file(*args.gains);
    // A single joint's gains on an arm would run every joint with joint 1's gains: refused.
    report::check_joints(*gains_file, sc.joints, *args.gains);
  }
  report::OutputFolder folder(args.out.value_or("results/simulate/" + name), args.force);
  std::vector<std::string> warnings;
  if (gains_file) {
    const std::vector<std::string> differ = report::nominal_differences(*gains_file, sc);
    if (!differ.empty()) {
      std::string list;
      for (const std::string& d : differ) list += (list.empty() ? "" : ", ") + d;
      warnings.push_back(fmt::format("{} was tuned on another nominal model: {}", *args.gains, list));
    }
  }
  // The smoothed Coulomb term is a stiff viscous friction inside its band |Omega| < omega_c
  // (slope (Tc + Tst) / omega_c against Jm): RK4 at a step of that order is stable but inaccurate.
  if (sc.simulation.integrator == IntegratorKind::Rk4)
    for (int j = 0; j < sc.joints; ++j) {
      const PlantParams<double>& p = sc.plant[static_cast<std::size_t>(j)];
      const double rate = (p.Tc + p.Tst) / (p.omega_c * p.Jm), h = sc.simulation.Ts / sc.simulation.n_sub;
      if (rate * h > 0.5)
        warnings.push_back(fmt::format(
            "plant{}: the Coulomb term's smoothing band is stiff for RK4: (Tc + Tst) / (omega_c Jm) = {:.3g} 1/s times "
            "h = Ts / n_sub is {:.3g}, above 0.5, so the run is inaccurate near zero speed; raise simulation.n_sub to "
            "{} or use simulation.integrator = \"cvode\"",
            sc.joints > 1 ? fmt::format(" joint {}", j + 1) : "", rate, rate * h,
            static_cast<long>(std::ceil(rate * sc.simulation.Ts / 0.5))));
    }
  for (const std::string& w : warnings) fmt::print(stderr, "warning: {}\n", w);

  // The run goes on a worker so that a signal ends the command at once: nothing is written.
  install_stop_handlers();
  const auto interrupted = [&] {
    folder.abandon();
    std::fprintf(stderr, "simulate interrupted: nothing written to %s\n", folder.dir().c_str());
    std::_Exit(130);  // the worker may still be simulating: no destructors, no join
  };
  SimResult result;
  std::exception_ptr error;
  std::atomic<bool> done{false};
  const auto start = std::chrono::steady_clock::now();
  std::thread worker([&] {
    try {
      result = simulate(sc, {args.log_every, args.experiment});
    } catch (...) {
      error = std::current_exception();
    }
    done = true;
  });
  while (!done.load()) {
    if (stop_requested().load()) interrupted();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  worker.join();
  if (error) std::rethrow_exception(error);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report::write_run(folder, "", sc, result, report::provenance(command_line), config_header(command_line));
  if (args.experiment)
    folder.write("experiment.csv", [&](std::ostream& out) { report::experiment_csv(out, result, sc.experiment.log_q); });
  const std::vector<std::string> figures =
      report::plot_figures(folder.staging(), figure_panels(sc, result), sc.plant[0].N,
                           report::spec_bounds(config.robustness));
  if (stop_requested().load()) interrupted();
  folder.write("run.json", nlohmann::ordered_json{{"elapsed_s", elapsed}, {"warnings", warnings}}.dump(2) + "\n");
  folder.commit();

  fmt::print("{} on {} s, {} samples: {}{}\n", display_name(sc.controller), sc.simulation.t_end,
             result.samples, to_string(result.status), result.message.empty() ? "" : " (" + result.message + ")");
  if (result.joints == 1) {
    fmt::print("{}", report::metrics_table({name}, {result.metrics}, false));
  } else {  // an arm: each joint, then the aggregate of docs/model.md section 8
    std::vector<std::string> columns;
    for (int j = 1; j <= result.joints; ++j) columns.push_back(fmt::format("joint {}", j));
    columns.push_back("arm");
    std::vector<Metrics> runs = result.joint_metrics;
    runs.push_back(result.metrics);
    fmt::print("{}", report::metrics_table(columns, runs, false));
  }
  if (result.drive) {  // docs/model.md 11.7
    fmt::print("three-phase drive ({}, {} sensing, {} commutation):\n",
               sc.inverter.current_control == CurrentControl::Averaged ? "averaged" : fmt::format("hysteresis, band {:g} A", sc.inverter.band),
               sc.inverter.current_sensing == CurrentSensing::Pair ? "pair" : "rectified",
               sc.inverter.commutation == Commutation::Diode ? "diode" : "ideal");
    for (std::size_t i = 0; i < kDriveMetricInfo.size(); ++i)
      if (kDriveMetricInfo[i].count)
        fmt::print("{:<18}  {:<8}  {:>12}\n", kDriveMetricInfo[i].name, kDriveMetricInfo[i].unit, std::lround(drive_metric(*result.drive, i)));
      else
        fmt::print("{:<18}  {:<8}  {:>12.4g}\n", kDriveMetricInfo[i].name, kDriveMetricInfo[i].unit, drive_metric(*result.drive, i));
    fmt::print("margins below: the DC-equivalent of the three-phase plant (docs/model.md 11.8)\n");
  }
  fmt::print("{}\n", report::margins_line(analysis::margins_of(analysis::analyze_loop(sc))));
  fmt::print("wrote {}/: metrics.json, trajectory.csv, {}config.toml{}\n", folder.dir().string(),
             args.experiment ? "experiment.csv, " : "",
             figures.empty() ? "" : fmt::format(", {} figures", figures.size()));
  return result.status == RunStatus::Ok ? 0 : 1;
}

}  // namespace fjtune::cli
