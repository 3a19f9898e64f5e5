// fjtune identify: parameters from a logged experiment (see identification/…/identify.hpp); the
// files and the terminal table are fjtune/report/identify.hpp's.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <optional>

#include <glog/logging.h>

#include <filesystem>
#include <system_error>

#include "commands.hpp"
#include "inputs.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/identify.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"

namespace fjtune::cli {
using nlohmann::ordered_json;
namespace id = identification;

void route_solver_diagnostics(const std::filesystem::path& file) {
  if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("fjtune");
  FLAGS_minloglevel = 0;  // main() silences glog; here everything goes to the file
  FLAGS_logtostderr = false;
  FLAGS_alsologtostderr = false;
  FLAGS_stderrthreshold = google::GLOG_FATAL;
  FLAGS_timestamp_in_logfile_name = false;
  FLAGS_logbuflevel = -1;  // unbuffered: the file is complete when the folder is committed
  // A message goes to the file of its severity and of every lower one: one file, under INFO.
  google::SetLogDestination(google::GLOG_INFO, file.c_str());
  for (const google::LogSeverity s : {google::GLOG_WARNING, google::GLOG_ERROR, google::GLOG_FATAL})
    google::SetLogDestination(s, "");
  for (const google::LogSeverity s : {google::GLOG_INFO, google::GLOG_WARNING, google::GLOG_ERROR, google::GLOG_FATAL})
    google::SetLogSymlink(s, "");  // no fjtune.INFO link beside it
}

namespace {

// The identify options that the config does not hold, for the replay line of config.toml.
std::string replay_arguments(const IdentifyArgs& args) {
  std::string out;
  const auto add = [&](const std::string& flag, const std::string& value) { out += " " + flag + " " + report::shell_quote(value); };
  for (const std::string& l : args.logs) add("--log", l);
  if (args.columns) add("--columns", *args.columns);
  if (args.counts_per_rev) add("--counts-per-rev", fmt::format("{}", *args.counts_per_rev));
  for (const std::string& v : args.validate) add("--validate", v);
  if (args.free) add("--free", *args.free);
  if (args.fix) add("--fix", *args.fix);
  if (args.segment != 500) add("--segment", std::to_string(args.segment));
  if (args.loss != "none") add("--loss", args.loss);
  if (args.loss_scale != 3.0) add("--loss-scale", fmt::format("{}", args.loss_scale));
  if (args.max_iterations != 200) add("--max-iterations", std::to_string(args.max_iterations));
  if (args.max_samples != 200000) add("--max-samples", std::to_string(args.max_samples));
  if (args.windows != 20) add("--windows", std::to_string(args.windows));
  return out;
}

}  // namespace

int run_identify(const IdentifyArgs& args, const std::vector<std::string>& command_line) {
  const Config config = with_environment_threads(load_config(args.scenario.config, args.scenario.sets));
  // An arm (plant.joints > 1, docs/model.md section 8): one nominal set, one free set per joint.
  const int joints = config.scenario.joints;
  const std::vector<PlantParams<double>> nominal(config.scenario.nominal.begin(), config.scenario.nominal.begin() + joints);
  report::Truth truth;
  if (args.truth) {
    const Scenario t = load_config(*args.truth).scenario;
    if (t.joints != joints)
      throw InputError(fmt::format("--truth {}: plant.joints = {}, but the model has {}", *args.truth, t.joints, joints));
    truth.assign(t.plant.begin(), t.plant.begin() + joints);
  }

  id::IdentifyOptions options;
  // The current sensor's terms (docs/model.md section 9) are named in --free beside the parameters.
  options.current.delay = args.current_delay;
  options.current.max_delay = args.max_current_delay;
  options.substeps = args.substeps;
  const std::optional<std::string> free_plant =
      args.free ? std::optional<std::string>(id::take_current_sensor_terms(*args.free, options.current)) : std::nullopt;
  if (joints == 1) {
    if (free_plant) options.free = id::parse_free_list(*free_plant, "--free", {}, true);
    if (args.fix) options.free = id::parse_free_list(*args.fix, "--fix", options.free, false);
  } else {
    options.joint_free.assign(static_cast<std::size_t>(joints), args.free ? id::FreeSet{} : options.free);
    if (free_plant) options.joint_free = id::parse_joint_free_list(*free_plant, "--free", options.joint_free, true);
    if (args.fix) options.joint_free = id::parse_joint_free_list(*args.fix, "--fix", options.joint_free, false);
  }
  options.segment_samples = args.segment;
  options.loss = args.loss == "huber" ? id::Loss::Huber : args.loss == "cauchy" ? id::Loss::Cauchy : id::Loss::None;
  options.loss_scale = args.loss_scale;
  options.max_iterations = args.max_iterations;
  options.max_samples = args.max_samples;
  options.windows = args.windows;
  options.validate(nominal);

  // --columns applies to every log read (the fitted ones and the held-out ones).
  const id::ColumnMap columns = args.columns ? id::parse_columns(*args.columns, args.counts_per_rev.value_or(0.0)) : id::ColumnMap{};
  if (args.counts_per_rev && !args.columns)
    throw InputError("--counts-per-rev: only with --columns (it says what a column's :counts unit means)");
  const auto read = [&](const std::string& path) {
    id::ExperimentLog log = id::read_log(path, columns);
    if (log.joints != joints)
      throw InputError(fmt::format("{}: the log holds {} joint{} ({}), but the config has plant.joints = {}", log.source,
                                   log.joints, log.joints == 1 ? "" : "s",
                                   log.joints == 1 ? "unsuffixed columns" : fmt::format("columns V_1 .. V_{}", log.joints),
                                   joints));
    return log;
  };
  std::vector<id::ExperimentLog> logs;
  for (const std::string& path : args.logs) logs.push_back(read(path));
  std::vector<id::ExperimentLog> held_out;
  for (const std::string& path : args.validate) held_out.push_back(read(path));
  refuse_identical_logs(args.logs, args.validate);  // the same experiment twice: refused, naming both
  std::vector<const id::ExperimentLog*> fitted;
  for (const id::ExperimentLog& l : logs) fitted.push_back(&l);
  const id::ExperimentLog& log = logs.front();
  std::size_t rows = 0;
  for (const id::ExperimentLog& l : logs) rows += l.size();
  check_identify_memory(fitted, options.max_samples);
  report::OutputFolder folder(args.out.value_or("results/identify"), args.force);
  install_stop_handlers();
  options.should_stop = [] { return stop_requested().load(); };
  std::atomic<int> pass{0}, iteration{0};
  std::atomic<double> cost{0.0};
  options.on_iteration = [&](int p, int i, double c) {
    pass = p;
    iteration = i;
    cost = c;
  };

  route_solver_diagnostics(folder.staged("solver.log"));
  long free_count = 0;
  for (int j = 0; j < joints; ++j) free_count += std::count(options.free_of(j).begin(), options.free_of(j).end(), true);
  const std::string source = logs.size() == 1 ? log.source : fmt::format("{} logs ({}, ...)", logs.size(), log.source);
  fmt::print("identify: {} samples at Ts = {:.6g} s from {}{}{}; {} free parameters{}\n", rows, log.Ts, source,
             log.has_q() ? " (with q)" : "", joints > 1 ? fmt::format(", {} joints", joints) : "", free_count,
             joints > 1 ? " (an arm starts from the nominal values)" : "");
  for (const id::ExperimentLog& l : logs)
    if (options.max_samples > 0 && static_cast<long>(l.size()) > options.max_samples)
      fmt::print("identify: {} has {} rows, more than --max-samples {}: fit on {} windows of {} samples spread over it\n",
                 l.source, l.size(), options.max_samples, options.windows, options.max_samples / options.windows);
  id::IdentifyResult r;
  {
    const TerminalProgress shown([&](double t) {
      if (cost.load() == 0.0) return fmt::format("identify: noise floors, equation error, the first evaluation, {:.1f} s", t);
      return fmt::format("identify: pass {}, iteration {}, cost {:.6g}, {:.1f} s", pass.load() + 1, iteration.load(),
                         cost.load(), t);
    });
    r = id::identify(fitted, nominal, options);
    for (const id::ExperimentLog& h : held_out)
      if (!stop_requested().load()) r.validation.push_back(id::validate_model(h, r.identified_joints, options, r.current_sensor, r.substeps));
  }
  const bool interrupted = stop_requested().load();
  google::FlushLogFiles(google::GLOG_INFO);
  std::error_code ec;
  const bool diagnostics = std::filesystem::file_size(folder.staged("solver.log"), ec) > 0 && !ec;

  std::vector<std::string> header = config_header(command_line);
  header.back() = "Replay: fjtune identify --config config.toml" + replay_arguments(args);
  const bool plotted = report::write_identify_outputs(folder, "", log, options, r, truth, config,
                                                      report::provenance(command_line), header, interrupted);
  // Kept out of identified.json, so that it is the same file for any thread count.
  folder.write("run.json", ordered_json{{"elapsed_s", r.solver.time_s}}.dump(2) + "\n");
  // An interrupted run never replaces an earlier folder (OutputFolder::commit_interrupted).
  if (interrupted ? !folder.commit_interrupted() : (folder.commit(), false)) {
    fmt::print("identify interrupted: nothing written, the earlier folder {} is kept as it was\n", folder.dir().string());
    return 130;
  }

  fmt::print("{}{}{}", report::identification_table(r, truth, false), report::identification_summary(r),
             report::validation_summary(r.validation));
  fmt::print("wrote {}/: identified.json, nominal.toml, config.toml, fit.csv{}{}{}\n", folder.dir().string(),
             plotted ? ", fit.svg, residuals.svg" : "",
             r.validation.empty()        ? std::string()
             : r.validation.size() == 1  ? std::string(plotted ? ", validation_1.csv, validation.svg" : ", validation_1.csv")
                                         : fmt::format(", validation_1.csv .. validation_{}.csv{}", r.validation.size(),
                                                       plotted ? ", validation.svg" : ""),
             diagnostics ? ", solver.log (Ceres's diagnostics)" : "");
  if (!interrupted && stop_requested().load())
    fmt::print("interrupted while the figures were drawn: the figures may be missing (gnuplot fit.gp)\n");
  if (interrupted || stop_requested().load()) return 130;
  return r.solver.converged ? 0 : 1;
}


}  // namespace fjtune::cli
