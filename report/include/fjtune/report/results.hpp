#pragma once
// What a simulation writes: the per-sample CSV, the metrics as JSON and as a table, and the
// paper's figures 5-9 through gnuplot.
#include <atomic>
#include <filesystem>
#include <ostream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/scenario.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune {
struct RobustnessSpec;
}

namespace fjtune::report {

// trajectory.csv: t, q_ref, q, w, theta_ref, theta, Omega_ref, Omega, I_ref, I, V, T_ref (and S).
std::string trajectory_csv(const SimResult& result);
void trajectory_csv(std::ostream& out, const SimResult& result);  // the same, streamed

// experiment.csv (docs/model.md section 7): t, V, I, theta, Omega (and q) as the sensors measured them, V
// the voltage applied from this sample to the next.
std::string experiment_csv(const SimResult& result, bool with_q = true);
void experiment_csv(std::ostream& out, const SimResult& result, bool with_q);  // the same, streamed

// A number for JSON: the value if finite, else null (JSON has no NaN or infinity).
nlohmann::ordered_json json_number(double v);

// {"controller", "status", "message", "t_stop", "samples", "metrics": {name: value}}.
nlohmann::ordered_json metrics_json(const Scenario& scenario, const SimResult& result);

// Provenance shared by every output: fjtune version, git description, command line.
nlohmann::ordered_json provenance(const std::vector<std::string>& command_line);

// `word` as one shell word: unchanged when it holds no character the shell interprets, else in
// single quotes (a quote inside as '\'').
std::string shell_quote(const std::string& word);

// A fixed-width table of the metrics, one column per run.
std::string metrics_table(const std::vector<std::string>& names, const std::vector<Metrics>& runs,
                          bool markdown);

class OutputFolder;

// Writes one run into `subdir` of the folder ("" for the top): trajectory.csv, metrics.json
// (with provenance) and the resolved config.toml (with `config_header` as its comment lines).
void write_run(const OutputFolder& folder, const std::string& subdir, const Scenario& scenario,
               const SimResult& result, const nlohmann::ordered_json& provenance,
               const std::vector<std::string>& config_header);

// One panel of a figure: a run's trajectory.csv (relative to the folder gnuplot runs in).
struct Panel {
  std::string title;
  std::string csv;
  double Kt_true;    // to turn the current into electromagnetic torque
  std::size_t rows;  // data rows of the CSV (to thin the curves)
  // An arm's trajectory.csv holds every joint (columns suffixed _1 … _n): this panel shows joint
  // `joint` (0-based) of `joints`, with its own gear ratio N (0: the figure's). Arm panels stack
  // in rows, one per joint.
  int joint = 0;
  int joints = 1;
  double N = 0.0;
};

// Writes `script` as `script_name` in `folder`, runs gnuplot there and checks every figure its
// `set output` lines name: the complete SVGs drawn are returned. A figure gnuplot left empty or
// unfinished is removed, with a warning on stderr when gnuplot failed (degenerate data), or an
// IoError when gnuplot reported success (it does not check its writes: a full disk). Without
// gnuplot, or when gnuplot is killed by a signal, no figure is kept.
std::vector<std::string> render_gnuplot(const std::filesystem::path& folder, const std::string& script_name,
                                        const std::string& script);
// The flag a command's stop handlers set (Ctrl-C, SIGTERM, SIGHUP): once given, gnuplot runs in a
// process group of its own and, when the flag is set while it draws, that whole group (gnuplot and
// anything it started) is sent SIGTERM, then SIGKILL after 2 s. Without it gnuplot shares fjtune's
// group and a terminal's Ctrl-C reaches it directly. A signal that reached only the group would
// race with the shell or program between two children: the flag does not.
void stop_figures_on(const std::atomic<bool>* flag);
// render_gnuplot, true when every figure of the script was drawn.
bool run_gnuplot(const std::filesystem::path& folder, const std::string& script_name,
                 const std::string& script);

// Now in UTC ("2026-12-25 04:50 UTC"), a report's timestamp.
std::string utc_date();

// The terminal line every fjtune figure script starts with.
std::string gnuplot_terminal(int width, int height);

// Spec bounds drawn on the figures as dotted lines at ± the bound, when set: the link error on
// position_error, the current (times each panel's Kt) on torque.
struct FigureBounds {
  std::optional<double> max_abs_e_q;   // rad
  std::optional<double> peak_current;  // A
};

// The bounds of a [spec] that the figures can show.
FigureBounds spec_bounds(const RobustnessSpec& spec);

// The figures speed, position, position_error, motor_error, speed_error, torque (paper figs.
// 5-9, with the motor error magnified as a sixth), panels side by side (N: the gear ratio):
// plots.gp in `folder`, drawn by render_gnuplot; the SVG names drawn.
std::vector<std::string> plot_figures(const std::filesystem::path& folder,
                                      const std::vector<Panel>& panels, double N, const FigureBounds& bounds = {});

}  // namespace fjtune::report
