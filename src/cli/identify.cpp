// fjtune identify: parameters from a logged experiment (see identification/…/identify.hpp); the
// files and the terminal table are fjtune/report/identify.hpp's.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include <glog/logging.h>

#include <filesystem>
#include <system_error>

#include "commands.hpp"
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

int run_identify(const IdentifyArgs& args, const std::vector<std::string>& command_line) {
  const Config config = with_environment_threads(load_config(args.scenario.config, args.scenario.sets));
  // An arm (plant.joints > 1, MODEL.md section 8): one nominal set, one free set per joint.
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
  // The current sensor's terms (MODEL.md section 9) are named in --free beside the parameters.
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
  options.validate(nominal);

  const id::ExperimentLog log = id::read_log(args.log);
  if (log.joints != joints)
    throw InputError(fmt::format("{}: the log holds {} joint{} ({}), but the config has plant.joints = {}", log.source,
                                 log.joints, log.joints == 1 ? "" : "s",
                                 log.joints == 1 ? "unsuffixed columns" : fmt::format("columns V_1 .. V_{}", log.joints),
                                 joints));
  // The residuals and Jacobians of every sample are held: about 4.5 kB a sample (measured:
  // 8.4 GB for 2 million rows); an arm's grow with the square of its joints.
  check_memory(static_cast<double>(log.size()) * 4608.0 * joints * joints, fmt::format("{}: {} samples", log.source, log.size()),
               "a shorter log (fewer rows)");
  report::OutputFolder folder(args.out.value_or("results/identify"), args.force);
  install_stop_handlers();
  options.should_stop = [] { return stop_requested().load(); };

  route_solver_diagnostics(folder.staged("solver.log"));
  long free_count = 0;
  for (int j = 0; j < joints; ++j) free_count += std::count(options.free_of(j).begin(), options.free_of(j).end(), true);
  fmt::print("identify: {} samples at Ts = {:.6g} s from {}{}{}; {} free parameters{}\n", log.size(), log.Ts, log.source,
             log.has_q() ? " (with q)" : "", joints > 1 ? fmt::format(", {} joints", joints) : "", free_count,
             joints > 1 ? " (an arm starts from the nominal values)" : "");
  const id::IdentifyResult r = id::identify(log, nominal, options);
  const bool interrupted = stop_requested().load();
  google::FlushLogFiles(google::GLOG_INFO);
  std::error_code ec;
  const bool diagnostics = std::filesystem::file_size(folder.staged("solver.log"), ec) > 0 && !ec;

  const std::vector<std::string> header = config_header(command_line);
  const bool plotted = report::write_identify_outputs(folder, "", log, options, r, truth, config,
                                                      report::provenance(command_line), header, interrupted);
  // Kept out of identified.json, so that it is the same file for any thread count.
  folder.write("run.json", ordered_json{{"elapsed_s", r.solver.time_s}}.dump(2) + "\n");
  folder.commit();

  fmt::print("{}{}", report::identification_table(r, truth, false), report::identification_summary(r));
  fmt::print("wrote {}/: identified.json, nominal.toml, config.toml, fit.csv{}{}\n", folder.dir().string(),
             plotted ? ", fit.svg, residuals.svg" : "", diagnostics ? ", solver.log (Ceres's diagnostics)" : "");
  if (!interrupted && stop_requested().load())
    fmt::print("interrupted while the figures were drawn: the figures may be missing (gnuplot fit.gp)\n");
  if (interrupted || stop_requested().load()) return 130;
  return r.solver.converged ? 0 : 1;
}


}  // namespace fjtune::cli
