// fjtune simulate: one closed-loop run into an output folder.
#include <fmt/format.h>

#include <csignal>
#include <unistd.h>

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
  for (const std::string& a : command_line) command += (command.empty() ? "" : " ") + a;
  return {fmt::format("Resolved configuration written by fjtune {} ({})", kVersion, kGitDescribe),
          "command: " + command,
          "Replay: fjtune simulate --config config.toml (this file holds every key)"};
}

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }
}  // namespace

void install_stop_handlers() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
}
const std::atomic<bool>& stop_requested() { return g_stop; }

TerminalProgress::TerminalProgress(std::function<std::string(double)> line)
    : line_(std::move(line)), start_(std::chrono::steady_clock::now()) {
  if (!::isatty(STDERR_FILENO)) return;
  thread_ = std::thread([this] {
    while (!done_.load()) {
      fmt::print(stderr, "\r{}", line_(elapsed()));
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    fmt::print(stderr, "\r{:78}\r", "");
  });
}

TerminalProgress::~TerminalProgress() {
  done_ = true;
  if (thread_.joinable()) thread_.join();
}

double TerminalProgress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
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
  }
  if (controller) sets.push_back("controller.type=" + *controller);
  sets.insert(sets.end(), user_sets.begin(), user_sets.end());
  return sets;
}

int run_simulate(const SimulateArgs& args, const std::vector<std::string>& command_line) {
  if (args.experiment && args.log_every != 1)
    throw InputError("--log-every " + std::to_string(args.log_every) +
                     " with --experiment: an identification log needs every sample (MODEL.md section 7)");
  const Scenario sc = load_scenario(args.scenario.config, controller_sets(args.controller, args.gains, args.scenario.sets));
  const std::string name = to_string(sc.controller);
  report::OutputFolder folder(args.out.value_or("results/simulate/" + name), args.force);

  const SimResult result = simulate(sc, {args.log_every, args.experiment});
  report::write_run(folder, "", sc, result, report::provenance(command_line), config_header(command_line));
  if (args.experiment) folder.write("experiment.csv", report::experiment_csv(result, sc.experiment.log_q));
  const std::vector<std::string> figures =
      report::plot_figures(folder.staging(), {{name == "pi" ? "PI" : "SMC", "trajectory.csv", sc.plant.Kt, result.log.size()}}, sc.plant.N);
  folder.commit();

  fmt::print("{} on {} s, {} samples: {}{}\n", name == "pi" ? "PI" : "SMC", sc.simulation.t_end,
             result.samples, to_string(result.status), result.message.empty() ? "" : " (" + result.message + ")");
  fmt::print("{}", report::metrics_table({name}, {result.metrics}, false));
  fmt::print("{}\n", report::margins_line(analysis::margins_of(analysis::analyze_loop(sc))));
  fmt::print("wrote {}/: metrics.json, trajectory.csv, {}config.toml{}\n", folder.dir().string(),
             args.experiment ? "experiment.csv, " : "",
             figures.empty() ? "" : fmt::format(", {} figures", figures.size()));
  return result.status == RunStatus::Ok ? 0 : 1;
}

}  // namespace fjtune::cli
