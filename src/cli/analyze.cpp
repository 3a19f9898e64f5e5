// fjtune analyze: the sampled loop linearised at the hold (docs/model.md section 10) into an output
// folder: margins.json, bode.csv, figures, report.md, run.json, config.toml.
#include <fmt/format.h>

#include <charconv>

#include "commands.hpp"
#include "fjtune/analysis.hpp"
#include "fjtune/error.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"

namespace fjtune::cli {
namespace {

// --at q=VALUE (rad).
double parse_operating_point(const std::string& at) {
  const std::string prefix = "q=";
  if (at.rfind(prefix, 0) != 0)
    throw InputError("--at " + at + ": expected q=VALUE, the link angle of the hold in rad (e.g. --at q=0.5)");
  const std::string v = at.substr(prefix.size());
  double q = 0.0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), q);
  if (ec != std::errc() || end != v.data() + v.size() || !std::isfinite(q))
    throw InputError("--at " + at + ": expected q=VALUE with a finite number in rad, got '" + v + "'");
  analysis::check_hold_angle(q, "--at " + at);
  return q;
}

}  // namespace

int run_analyze(const AnalyzeArgs& args, const std::vector<std::string>& command_line) {
  const Scenario sc = with_environment_threads(load_config(args.scenario.config, controller_sets(args.controller, args.gains, args.scenario.sets))).scenario;
  analysis::AnalysisOptions options;
  if (args.at) options.q_hold = parse_operating_point(*args.at);
  const std::string name = to_string(sc.controller);
  const analysis::LoopAnalysis a = analysis::analyze_loop(sc, options);
  if (!a.available) throw InputError("controller " + name + ": " + a.why_not);

  report::OutputFolder folder(args.out.value_or("results/analyze/" + name), args.force);
  const nlohmann::ordered_json prov = report::provenance(command_line);
  nlohmann::ordered_json margins = report::margins_json(a);
  margins["controller"] = name;
  margins["provenance"] = prov;
  folder.write("margins.json", margins.dump(2) + "\n");
  folder.write("bode.csv", report::bode_csv(a));
  std::vector<std::string> header = config_header(command_line);
  header.back() = "Replay: fjtune analyze --config config.toml" + (args.at ? " --at " + *args.at : std::string());
  folder.write("config.toml", to_toml(sc, header));
  const std::string label = display_name(sc.controller);
  std::vector<std::string> figures;
  if (report::run_gnuplot(folder.staging(), "analysis.gp", report::analysis_figures_script({{label, "bode.csv"}})))
    figures = report::analysis_figure_names();
  folder.write("report.md", report::analysis_report_md(label, a, figures));
  nlohmann::ordered_json run = {{"command", "analyze"}, {"controller", name}, {"status", "ok"},
                                {"q_hold", a.q_hold}, {"stable", a.stable}, {"provenance", prov}};
  folder.write("run.json", run.dump(2) + "\n");
  folder.commit();

  fmt::print("{} at the hold q = {:.6g} rad: {}\n", label, a.q_hold, analysis::summary_line(a));
  fmt::print("{}", report::margins_table({name}, {a}, false));
  fmt::print("wrote {}/: margins.json, bode.csv, report.md, run.json, config.toml{}\n", folder.dir().string(),
             figures.empty() ? "" : fmt::format(", {} figures", figures.size()));
  return 0;
}

}  // namespace fjtune::cli
