// Simulation outputs: CSV, JSON, tables and gnuplot figures (paper figs. 5-9).
#include "fjtune/report/results.hpp"

#include "fjtune/report/analysis.hpp"

#include <fmt/format.h>
#include <sys/wait.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <optional>
#include <thread>
#include <cctype>
#include <cmath>
#include <ctime>
#include <fstream>
#include <cstdio>
#include <iterator>
#include <sstream>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/version.hpp"

namespace fs = std::filesystem;

namespace fjtune::report {

namespace {

// "theta" for one joint; "theta_1,theta_2" for an arm (docs/model.md section 8's log columns).
std::string columns(const std::vector<std::string>& names, int joints) {
  std::string out;
  for (const std::string& name : names)
    for (int j = 0; j < joints; ++j)
      out += (out.empty() ? "" : ",") + (joints == 1 ? name : fmt::format("{}_{}", name, j + 1));
  return out;
}

// One CSV line per logged sample: `fields(row, values)` of each joint, signal by signal (all
// joints' first field, then all joints' second, …), as the header of columns() says. Streamed
// to `os` in chunks of about 1 MB, so that a long run is never held twice in memory.
template <class Fields>
void table(std::ostream& os, const SimResult& r, const std::vector<std::string>& names, Fields fields) {
  const int n = r.joints;
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  fmt::format_to(it, "t,{}\n", columns(names, n));
  const std::size_t samples = r.log.size() / static_cast<std::size_t>(n);
  std::array<std::array<double, 32>, kMaxJoints> values;
  std::size_t count = 0;
  for (std::size_t k = 0; k < samples; ++k) {
    fmt::format_to(it, "{}", r.log[k * static_cast<std::size_t>(n)].t);
    for (int j = 0; j < n; ++j)
      count = fields(r.log[k * static_cast<std::size_t>(n) + static_cast<std::size_t>(j)], values[static_cast<std::size_t>(j)].data());
    for (std::size_t f = 0; f < count; ++f)
      for (int j = 0; j < n; ++j) fmt::format_to(it, ",{}", values[static_cast<std::size_t>(j)][f]);
    out.push_back('\n');
    if (out.size() > (1u << 20)) {
      os.write(out.data(), static_cast<std::streamsize>(out.size()));
      out.clear();
    }
  }
  os.write(out.data(), static_cast<std::streamsize>(out.size()));
}

// The three-phase drive's columns (docs/model.md 11.7), after the others; identification ignores them.
bool with_phases(const SimResult& r, std::vector<std::string>& names) {
  if (r.phase_log.empty() || r.phase_log.size() != r.log.size()) return false;
  names.insert(names.end(), {"ia", "ib", "ic", "Te", "sector"});
  return true;
}
std::size_t phase_columns(const PhaseSample& p, double* v, std::size_t n) {
  v[n++] = p.ia + 0.0, v[n++] = p.ib + 0.0, v[n++] = p.ic + 0.0, v[n++] = p.Te + 0.0, v[n++] = p.sector;  // + 0.0: no "-0"
  return n;
}

}  // namespace

void trajectory_csv(std::ostream& os, const SimResult& r) {
  std::vector<std::string> names{"q_ref", "q", "w", "theta_ref", "theta", "Omega_ref", "Omega", "I_ref", "I", "V", "T_ref"};
  // The link-side laws' inputs (docs/model.md 12.10): the link encoder and the link-speed estimate.
  const bool link = r.link_measurements;
  if (link) names.insert(names.end(), {"q_m", "w_m"});
  for (const ChannelSpec& c : r.channels) names.emplace_back(c.name);
  const std::size_t channels = r.channels.size();
  const bool phases = with_phases(r, names);
  std::size_t k = 0;
  table(os, r, names, [&, channels, link](const LogRow& x, double* v) {
    const double row[] = {x.q_ref, x.q, x.w, x.theta_ref, x.theta, x.Omega_ref, x.Omega, x.I_ref, x.I, x.V, x.T_ref};
    std::size_t n = 0;
    for (double value : row) v[n++] = value;
    if (link) v[n++] = x.q_m, v[n++] = x.w_m;
    for (std::size_t c = 0; c < channels; ++c) v[n++] = x.channels[c];
    if (phases) n = phase_columns(r.phase_log[k++], v, n);
    return n;
  });
}

std::string trajectory_csv(const SimResult& r) {
  std::ostringstream out;
  trajectory_csv(out, r);
  return out.str();
}

void experiment_csv(std::ostream& os, const SimResult& r, bool with_q) {
  std::vector<std::string> names{"V", "I", "theta", "Omega"};
  if (with_q) names.emplace_back("q");
  const bool phases = with_phases(r, names);
  std::size_t k = 0;
  table(os, r, names, [&, with_q](const LogRow& x, double* v) {
    v[0] = x.V, v[1] = x.I_m, v[2] = x.theta_m, v[3] = x.Omega_m;
    if (with_q) v[4] = x.q_m;
    const std::size_t n = with_q ? std::size_t{5} : std::size_t{4};
    return phases ? phase_columns(r.phase_log[k++], v, n) : n;
  });
}

std::string experiment_csv(const SimResult& r, bool with_q) {
  std::ostringstream out;
  experiment_csv(out, r, with_q);
  return out.str();
}

nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

namespace {
nlohmann::ordered_json metric_values(const Metrics& m) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  for (const MetricInfo& info : kMetricInfo) out[std::string(info.name)] = json_number(m.*info.member);
  return out;
}
}  // namespace

nlohmann::ordered_json metrics_json(const Scenario& sc, const SimResult& r) {
  nlohmann::ordered_json out = {{"controller", to_string(sc.controller)},
                                {"status", to_string(r.status)},
                                {"message", r.message},
                                {"t_stop", r.t_stop},
                                {"samples", r.samples},
                                {"integrator", to_string(sc.simulation.integrator)},
                                {"metrics", metric_values(r.metrics)}};
  // An arm (docs/model.md section 8): `metrics` aggregates the joints, `joints` holds each one's.
  if (r.drive) {  // the three-phase drive (docs/model.md 11.7)
    nlohmann::ordered_json d = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < kDriveMetricInfo.size(); ++i) {
      const double v = drive_metric(*r.drive, i);
      d[kDriveMetricInfo[i].name] = kDriveMetricInfo[i].count ? nlohmann::ordered_json(std::lround(v)) : json_number(v);
    }
    out["drive"] = d;
    out["plant"] = "three-phase BLDC drive (docs/model.md section 11); margins: its DC-equivalent";
  }
  if (r.joints > 1) {
    out["joints"] = nlohmann::ordered_json::array();
    for (const Metrics& m : r.joint_metrics) out["joints"].push_back(metric_values(m));
  }
  return out;
}

std::string utc_date() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &utc);
  return buf;
}

nlohmann::ordered_json provenance(const std::vector<std::string>& command_line) {
  return {{"fjtune_version", kVersion}, {"git", kGitDescribe}, {"command", command_line}};
}

std::string shell_quote(const std::string& word) {
  const bool plain = !word.empty() && word.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                                             "0123456789_./=:,+-%@") == std::string::npos;
  if (plain) return word;
  std::string out = "'";
  for (const char ch : word) out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return out + "'";
}

std::string metrics_table(const std::vector<std::string>& names, const std::vector<Metrics>& runs,
                          bool markdown) {
  std::string out;
  auto it = std::back_inserter(out);
  const char* sep = markdown ? " | " : "  ";
  if (markdown) out += "| ";
  fmt::format_to(it, "{:<18}{}{:<8}", "metric", sep, "unit");
  for (const std::string& n : names) fmt::format_to(it, "{}{:>12}", sep, n);
  out += markdown ? " |\n" : "\n";
  if (markdown) {
    out += "|---|---|";
    for (std::size_t i = 0; i < names.size(); ++i) out += "---:|";
    out += "\n";
  }
  for (const MetricInfo& m : kMetricInfo) {
    if (markdown) out += "| ";
    fmt::format_to(it, "{:<18}{}{:<8}", m.name, sep, m.unit);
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
  folder.write(prefix + "trajectory.csv", [&](std::ostream& out) { trajectory_csv(out, result); });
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
// The dotted spec lines of one figure for a panel (an empty list when no bound applies): the
// value of the bound and the legend title of the line.
std::vector<std::pair<double, std::string>> spec_lines(const std::string& figure, const Panel& p, const FigureBounds& b) {
  if (figure == "position_error" && b.max_abs_e_q)
    return {{*b.max_abs_e_q, fmt::format("spec: |q_{{ref}} - q| ≤ {:g} rad", *b.max_abs_e_q)}};
  if (figure == "torque" && b.peak_current)
    return {{p.Kt_true * *b.peak_current, fmt::format("spec: |I| ≤ {:g} A", *b.peak_current)}};
  return {};
}

// A curve's `using` clause for panel p: %N% and %KT% replaced, and for a joint of an arm every
// column number k >= 2 of the single-joint layout (1:k, $k) moved to that joint's column.
std::string using_clause(const std::string& curve, const Panel& p, double N) {
  std::string use = replace_all(curve, "%N%", fmt::format("{}", p.N > 0 ? p.N : N));
  use = replace_all(use, "%KT%", fmt::format("{}", p.Kt_true));
  if (p.joints == 1) return use;
  std::string out;
  for (std::size_t i = 0; i < use.size();) {
    const bool column = (use[i] == '$' || (use[i] == ':' && i > 0 && use[i - 1] == '1')) && i + 1 < use.size() &&
                        std::isdigit(static_cast<unsigned char>(use[i + 1]));
    if (!column) {
      out += use[i++];
      continue;
    }
    out += use[i++];
    std::size_t end = i;
    while (end < use.size() && std::isdigit(static_cast<unsigned char>(use[end]))) ++end;
    const int k = std::stoi(use.substr(i, end - i));
    out += std::to_string(k >= 2 ? 2 + (k - 2) * p.joints + p.joint : k);
    i = end;
  }
  return out;
}

std::string gnuplot_script(const std::vector<Panel>& panels, double N, const FigureBounds& bounds) {
  std::vector<std::size_t> every;
  for (const Panel& p : panels) every.push_back(std::max<std::size_t>(1, (p.rows + 4999) / 5000));
  std::string out;
  auto it = std::back_inserter(out);
  const bool rows = !panels.empty() && panels.front().joints > 1;  // an arm: one panel row per joint
  const int width = panels.size() > 1 && !rows ? 1200 : 760;
  const int height = rows ? 300 * static_cast<int>(panels.size()) : 420;
  out += "# Regenerate the figures with: gnuplot plots.gp (in this folder)\n" + gnuplot_terminal(width, height) +
         "set xlabel 't [s]'\n";
  for (const Figure& fig : figures()) {
    fmt::format_to(it, "\nset output '{}.svg'\nset multiplot layout {},{} title '{}'\nset ylabel '{}'\n",
                   fig.name, rows ? panels.size() : 1, rows ? 1 : panels.size(), fig.title, fig.ylabel);
    if (panels.size() > 1 && !rows) {
      // One y range for all panels, so that side by side means comparable at a glance.
      out += "lo = 1e300; hi = -1e300\n";
      for (const Panel& p : panels) {
        for (const auto& curve : fig.curves) {
          const std::string use = using_clause(curve.first, p, N);
          const std::string y = use.substr(use.find(':') + 1);
          fmt::format_to(it, "stats '{}' skip 1 using {} nooutput\n"
                             "lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi\n",
                         p.csv, y);
        }
      }
      for (const Panel& p : panels)
        for (const auto& [v, title] : spec_lines(fig.name, p, bounds))
          fmt::format_to(it, "lo = {0} < lo ? {0} : lo; hi = {1} > hi ? {1} : hi\n", -v, v);
      out += "pad = 0.05 * (hi - lo) + 1e-12\nset yrange [lo - pad : hi + pad]\n";
    }
    for (std::size_t k = 0; k < panels.size(); ++k) {
      const Panel& p = panels[k];
      fmt::format_to(it, "set title '{}'\nplot ", p.title);
      for (std::size_t i = 0; i < fig.curves.size(); ++i) {
        const std::string use = using_clause(fig.curves[i].first, p, N);
        fmt::format_to(it, "{}'{}' skip 1 every {} using {} with lines lw 1.5 title '{}'", i ? ", " : "",
                       p.csv, every[k], use, fig.curves[i].second);
      }
      for (const auto& [v, title] : spec_lines(fig.name, p, bounds))
        fmt::format_to(it, ", {0} with lines dt 3 lw 1.5 lc rgb '#000000' title '{1}', {2} with lines dt 3 lw 1.5 "
                           "lc rgb '#000000' notitle", v, title, -v);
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

namespace {

enum class GnuplotExit { Ok, Failed, Signalled };

std::atomic<const std::atomic<bool>*> g_figure_stop{nullptr};

// Runs `gnuplot <script>` in `folder`, its errors to gnuplot.log there.
GnuplotExit run_gnuplot_in(const fs::path& folder, const std::string& script) {
  std::fflush(stdout);  // else the child flushes a copy of the buffer when it reopens stdout
  std::fflush(stderr);
  const std::atomic<bool>* stop = g_figure_stop.load();
  const pid_t pid = ::fork();
  if (pid < 0) return GnuplotExit::Failed;
  if (pid == 0) {
    if (stop) ::setpgid(0, 0);  // its own group: fjtune ends it when asked (see stop_figures_on)
    if (::chdir(folder.c_str()) != 0) ::_exit(127);
    if (!std::freopen("gnuplot.log", "w", stderr) || !std::freopen("/dev/null", "w", stdout)) ::_exit(127);
    ::execlp("gnuplot", "gnuplot", script.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  if (!stop) {
    while (::waitpid(pid, &status, 0) < 0) {
      if (errno != EINTR) return GnuplotExit::Failed;  // a signal to fjtune: wait for the child still
    }
  } else {
    ::setpgid(pid, pid);  // also here, so the group exists before any kill below (one of the two wins)
    using clock = std::chrono::steady_clock;
    std::optional<clock::time_point> terminated;
    bool killed = false;
    for (;;) {
      const pid_t done = ::waitpid(pid, &status, WNOHANG);
      if (done == pid) break;
      if (done < 0 && errno != EINTR) return GnuplotExit::Failed;
      if (stop->load() && !terminated) {
        ::kill(-pid, SIGTERM);
        terminated = clock::now();
      } else if (terminated && !killed && clock::now() - *terminated > std::chrono::seconds(2)) {
        ::kill(-pid, SIGKILL);
        killed = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (terminated) {
      ::kill(-pid, SIGKILL);  // what the group started and left behind
      return GnuplotExit::Signalled;
    }
  }
  if (WIFSIGNALED(status)) return GnuplotExit::Signalled;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? GnuplotExit::Ok : GnuplotExit::Failed;
}

// The files a script's `set output '<name>'` lines name, in order.
std::vector<std::string> script_outputs(const std::string& script) {
  std::vector<std::string> out;
  const std::string key = "set output '";
  for (std::size_t at = 0; (at = script.find(key, at)) != std::string::npos;) {
    at += key.size();
    const std::size_t end = script.find('\'', at);
    if (end == std::string::npos) break;
    out.push_back(script.substr(at, end - at));
  }
  return out;
}

// A complete SVG: not empty, and its end closes the document (a full disk truncates it).
bool complete_svg(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size <= 0) return false;
  const std::streamoff tail = std::min<std::streamoff>(size, 64);
  in.seekg(size - tail);
  std::string end(static_cast<std::size_t>(tail), '\0');
  in.read(end.data(), tail);
  return in && end.find("</svg>") != std::string::npos;
}

}  // namespace

void stop_figures_on(const std::atomic<bool>* flag) { g_figure_stop.store(flag); }

std::vector<std::string> render_gnuplot(const fs::path& folder, const std::string& script_name,
                                        const std::string& script) {
  write_file_atomically(folder / script_name, script);
  if (!gnuplot_available()) {
    fmt::print(stderr, "warning: gnuplot not found; figures skipped ({} is written, run it later)\n", script_name);
    return {};
  }
  const GnuplotExit exit = run_gnuplot_in(folder, script_name);
  std::vector<std::string> drawn, broken;
  std::error_code ec;
  for (const std::string& name : script_outputs(script)) {
    if (exit != GnuplotExit::Signalled && complete_svg(folder / name)) {
      drawn.push_back(name);
    } else {
      broken.push_back(name);
      fs::remove(folder / name, ec);  // never commit an empty or truncated figure
    }
  }
  if (exit == GnuplotExit::Signalled) {
    fmt::print(stderr, "warning: gnuplot was interrupted on {}; figures skipped\n", script_name);
    return {};
  }
  if (exit == GnuplotExit::Ok && !broken.empty())  // gnuplot does not check its writes: the disk is full
    throw IoError(fmt::format("{}: gnuplot could not write {} whole (disk full?)", (folder / broken.front()).string(),
                              broken.front()));
  if (!broken.empty())
    fmt::print(stderr, "warning: gnuplot failed on {}: {} not drawn (see gnuplot.log)\n", script_name,
               fmt::join(broken, ", "));
  if (fs::file_size(folder / "gnuplot.log", ec) == 0) fs::remove(folder / "gnuplot.log", ec);
  return drawn;
}

bool run_gnuplot(const fs::path& folder, const std::string& script_name, const std::string& script) {
  const std::vector<std::string> drawn = render_gnuplot(folder, script_name, script);
  return !drawn.empty() && drawn.size() == script_outputs(script).size();
}

FigureBounds spec_bounds(const RobustnessSpec& spec) {
  return {spec.spec[metric_index("max_abs_e_q")], spec.spec[metric_index("peak_current")]};
}

std::vector<std::string> plot_figures(const fs::path& folder, const std::vector<Panel>& panels, double N,
                                      const FigureBounds& bounds) {
  return render_gnuplot(folder, "plots.gp", gnuplot_script(panels, N, bounds));
}

}  // namespace fjtune::report
