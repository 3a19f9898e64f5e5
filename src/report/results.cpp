// Simulation outputs: CSV, JSON, tables and gnuplot figures (paper figs. 5-9).
#include "fjtune/report/results.hpp"

#include "fjtune/report/analysis.hpp"

#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iterator>

#include "fjtune/config.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/version.hpp"

namespace fs = std::filesystem;

namespace fjtune::report {

std::string trajectory_csv(const SimResult& r) {
  std::string out = "t,q_ref,q,w,theta_ref,theta,Omega_ref,Omega,I_ref,I,V,T_ref";
  out += r.has_surface ? ",S\n" : "\n";
  auto it = std::back_inserter(out);
  for (const LogRow& x : r.log) {
    fmt::format_to(it, "{},{},{},{},{},{},{},{},{},{},{},{}", x.t, x.q_ref, x.q, x.w, x.theta_ref,
                   x.theta, x.Omega_ref, x.Omega, x.I_ref, x.I, x.V, x.T_ref);
    if (r.has_surface) fmt::format_to(it, ",{}", x.S);
    out += '\n';
  }
  return out;
}

std::string experiment_csv(const SimResult& r, bool with_q) {
  std::string out = with_q ? "t,V,I,theta,Omega,q\n" : "t,V,I,theta,Omega\n";
  auto it = std::back_inserter(out);
  for (const LogRow& x : r.log) {
    fmt::format_to(it, "{},{},{},{},{}", x.t, x.V, x.I_m, x.theta_m, x.Omega_m);
    if (with_q) fmt::format_to(it, ",{}", x.q_m);
    out += '\n';
  }
  return out;
}

nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json metrics_json(const Scenario& sc, const SimResult& r) {
  nlohmann::ordered_json metrics = nlohmann::ordered_json::object();
  for (const MetricInfo& m : kMetricInfo) {
    const double v = r.metrics.*m.member;
    metrics[std::string(m.name)] = json_number(v);
  }
  return {{"controller", to_string(sc.controller)},
          {"status", to_string(r.status)},
          {"message", r.message},
          {"t_stop", r.t_stop},
          {"samples", r.samples},
          {"integrator", to_string(sc.simulation.integrator)},
          {"metrics", metrics}};
}

nlohmann::ordered_json provenance(const std::vector<std::string>& command_line) {
  return {{"fjtune_version", kVersion}, {"git", kGitDescribe}, {"command", command_line}};
}

std::string metrics_table(const std::vector<std::string>& names, const std::vector<Metrics>& runs,
                          bool markdown) {
  std::string out;
  auto it = std::back_inserter(out);
  const char* sep = markdown ? " | " : "  ";
  if (markdown) out += "| ";
  fmt::format_to(it, "{:<14}{}{:<8}", "metric", sep, "unit");
  for (const std::string& n : names) fmt::format_to(it, "{}{:>12}", sep, n);
  out += markdown ? " |\n" : "\n";
  if (markdown) {
    out += "|---|---|";
    for (std::size_t i = 0; i < names.size(); ++i) out += "---:|";
    out += "\n";
  }
  for (const MetricInfo& m : kMetricInfo) {
    if (markdown) out += "| ";
    fmt::format_to(it, "{:<14}{}{:<8}", m.name, sep, m.unit);
    for (const Metrics& run : runs) fmt::format_to(it, "{}{:>12.4g}", sep, run.*m.member);
    out += markdown ? " |\n" : "\n";
  }
  return out;
}

void write_run(const OutputFolder& folder, const std::string& subdir, const Scenario& sc,
               const SimResult& result, const nlohmann::ordered_json& prov,
               const std::vector<std::string>& config_header) {
  const std::string prefix = subdir.empty() ? "" : subdir + "/";
  nlohmann::ordered_json metrics = metrics_json(sc, result);
  metrics["margins"] = margins_json(analysis::margins_of(analysis::analyze_loop(sc)));
  metrics["provenance"] = prov;
  metrics["config"] = "config.toml";
  folder.write(prefix + "trajectory.csv", trajectory_csv(result));
  folder.write(prefix + "metrics.json", metrics.dump(2) + "\n");
  folder.write(prefix + "config.toml", to_toml(sc, config_header));
}

namespace {

struct Figure {
  const char* name;   // file stem
  const char* title;  // with the paper's figure number
  const char* ylabel;
  // gnuplot `using` clauses with titles; %N% and %KT% are replaced per panel.
  std::vector<std::pair<std::string, std::string>> curves;
};

const std::vector<Figure>& figures() {
  static const std::vector<Figure> f = {
      {"speed", "Motor speed (paper fig. 5)", "speed [rpm]",
       {{"1:($7*30/pi)", "Ω_{ref}"}, {"1:($8*30/pi)", "Ω"}}},
      {"position", "Position (paper fig. 6)", "angle [rad]",
       {{"1:2", "q_{ref}"}, {"1:3", "q (link)"}, {"1:($6/%N%)", "θ/N (motor)"}}},
      {"position_error", "Position error (paper fig. 7)", "error [rad]",
       {{"1:($2-$3)", "q_{ref} - q (link)"}, {"1:(($5-$6)/%N%)", "(θ_{ref} - θ)/N (motor)"}}},
      {"motor_error", "Motor position error, referred to the link (fig. 7 magnified)", "error [mrad]",
       {{"1:(1000*($5-$6)/%N%)", "(θ_{ref} - θ)/N"}}},
      {"speed_error", "Speed error (paper fig. 8)", "error [rpm]",
       {{"1:(($7-$8)*30/pi)", "Ω_{ref} - Ω"}}},
      {"torque", "Electromagnetic torque (paper fig. 9)", "torque [N m]",
       {{"1:12", "T* (command)"}, {"1:(%KT%*$10)", "K_t I (electromagnetic)"}}},
  };
  return f;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size()) s.replace(p, from.size(), to);
  return s;
}

}  // namespace

std::string gnuplot_terminal(int width, int height) {
  return fmt::format("set terminal svg size {},{} dynamic enhanced font 'Sans,11' background rgb 'white'\n"
                     "set datafile separator ','\nset grid\nset key below\n", width, height);
}

namespace {

// At most about 5,000 points a curve: the SVGs stay small enough to commit and to inline.
std::string gnuplot_script(const std::vector<Panel>& panels, double N) {
  std::vector<std::size_t> every;
  for (const Panel& p : panels) every.push_back(std::max<std::size_t>(1, (p.rows + 4999) / 5000));
  std::string out;
  auto it = std::back_inserter(out);
  const int width = panels.size() > 1 ? 1200 : 760;
  out += "# Regenerate the figures with: gnuplot plots.gp (in this folder)\n" + gnuplot_terminal(width, 420) +
         "set xlabel 't [s]'\n";
  for (const Figure& fig : figures()) {
    fmt::format_to(it, "\nset output '{}.svg'\nset multiplot layout 1,{} title '{}'\nset ylabel '{}'\n",
                   fig.name, panels.size(), fig.title, fig.ylabel);
    if (panels.size() > 1) {
      // One y range for all panels, so that side by side means comparable at a glance.
      out += "lo = 1e300; hi = -1e300\n";
      for (const Panel& p : panels) {
        for (const auto& curve : fig.curves) {
          std::string y = curve.first.substr(curve.first.find(':') + 1);
          y = replace_all(replace_all(y, "%N%", fmt::format("{}", N)), "%KT%", fmt::format("{}", p.Kt_true));
          fmt::format_to(it, "stats '{}' skip 1 using {} nooutput\n"
                             "lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi\n",
                         p.csv, y);
        }
      }
      out += "pad = 0.05 * (hi - lo) + 1e-12\nset yrange [lo - pad : hi + pad]\n";
    }
    for (std::size_t k = 0; k < panels.size(); ++k) {
      const Panel& p = panels[k];
      fmt::format_to(it, "set title '{}'\nplot ", p.title);
      for (std::size_t i = 0; i < fig.curves.size(); ++i) {
        std::string use = replace_all(fig.curves[i].first, "%N%", fmt::format("{}", N));
        use = replace_all(use, "%KT%", fmt::format("{}", p.Kt_true));
        fmt::format_to(it, "{}'{}' skip 1 every {} using {} with lines lw 1.5 title '{}'", i ? ", " : "",
                       p.csv, every[k], use, fig.curves[i].second);
      }
      out += "\n";
    }
    out += "unset multiplot\nset autoscale y\n";
  }
  return out;
}

}  // namespace

bool gnuplot_available() {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::string dirs(path);
  for (std::size_t start = 0;;) {
    const std::size_t colon = dirs.find(':', start);
    const fs::path candidate = fs::path(dirs.substr(start, colon - start)) / "gnuplot";
    if (::access(candidate.c_str(), X_OK) == 0) return true;
    if (colon == std::string::npos) return false;
    start = colon + 1;
  }
}

// Runs `gnuplot <script>` in `folder`, its errors to gnuplot.log there; true on exit 0.
bool run_gnuplot_in(const fs::path& folder, const std::string& script) {
  std::fflush(stdout);  // else the child flushes a copy of the buffer when it reopens stdout
  std::fflush(stderr);
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    if (::chdir(folder.c_str()) != 0) ::_exit(127);
    if (!std::freopen("gnuplot.log", "w", stderr) || !std::freopen("/dev/null", "w", stdout)) ::_exit(127);
    ::execlp("gnuplot", "gnuplot", script.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) < 0) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

bool run_gnuplot(const fs::path& folder, const std::string& script_name, const std::string& script) {
  write_file_atomically(folder / script_name, script);
  if (!gnuplot_available()) {
    fmt::print(stderr, "warning: gnuplot not found; figures skipped ({} is written, run it later)\n", script_name);
    return false;
  }
  if (!run_gnuplot_in(folder, script_name)) {
    fmt::print(stderr, "warning: gnuplot failed on {}; figures skipped (see gnuplot.log)\n", script_name);
    return false;
  }
  std::error_code ec;
  if (fs::file_size(folder / "gnuplot.log", ec) == 0) fs::remove(folder / "gnuplot.log", ec);
  return true;
}

std::vector<std::string> plot_figures(const fs::path& folder, const std::vector<Panel>& panels, double N) {
  if (!run_gnuplot(folder, "plots.gp", gnuplot_script(panels, N))) return {};
  std::vector<std::string> names;
  for (const Figure& fig : figures()) names.push_back(std::string(fig.name) + ".svg");
  return names;
}

}  // namespace fjtune::report
