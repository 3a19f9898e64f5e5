// Outputs of a linear analysis: see include/fjtune/report/analysis.hpp.
#include "fjtune/report/analysis.hpp"

#include <fmt/format.h>

#include <cmath>

#include "fjtune/report/results.hpp"

namespace fjtune::report {

using nlohmann::ordered_json;

namespace {

ordered_json optional_number(const std::optional<double>& v) {
  return v ? json_number(*v) : ordered_json(nullptr);
}

double db(double magnitude) { return 20.0 * std::log10(magnitude); }

}  // namespace

ordered_json margins_json(const analysis::LoopAnalysis& a) {
  if (!a.available) return {{"available", false}, {"why_not", a.why_not}};
  ordered_json gain_crossovers = ordered_json::array(), phase_crossovers = ordered_json::array();
  for (const analysis::GainCrossover& c : a.gain_crossovers)
    gain_crossovers.push_back({{"frequency_hz", c.frequency_hz}, {"phase_deg", c.phase_deg},
                               {"phase_margin_deg", c.phase_margin_deg}});
  for (const analysis::PhaseCrossover& c : a.phase_crossovers)
    phase_crossovers.push_back({{"frequency_hz", c.frequency_hz}, {"magnitude", json_number(c.magnitude)},
                                {"margin", json_number(c.margin)}, {"margin_db", json_number(db(c.margin))}});
  return {{"available", true},
          {"q_hold", a.q_hold},
          {"stable", a.stable},
          {"spectral_radius", a.spectral_radius},
          {"slowest_time_constant", json_number(a.slowest_time_constant)},
          {"phase_margin_deg", optional_number(a.phase_margin_deg)},
          {"crossover_hz", optional_number(a.crossover_hz)},
          {"gain_margin", optional_number(a.gain_margin)},
          {"gain_margin_db", a.gain_margin ? json_number(db(*a.gain_margin)) : ordered_json(nullptr)},
          {"phase_crossover_hz", optional_number(a.phase_crossover_hz)},
          {"gain_margin_low", optional_number(a.gain_margin_low)},
          {"gain_margin_low_hz", optional_number(a.gain_margin_low_hz)},
          {"Ms", json_number(a.Ms)},
          {"Ms_hz", json_number(a.Ms_hz)},
          {"resonance_hz", a.resonance_hz},
          {"antiresonance_hz", a.antiresonance_hz},
          {"gain_crossovers", gain_crossovers},
          {"phase_crossovers", phase_crossovers}};
}

ordered_json margins_json(const analysis::Margins& m) {
  if (!m.available) return {{"available", false}};
  ordered_json o = {{"available", true}, {"stable", m.stable}, {"spectral_radius", m.spectral_radius},
                    {"slowest_time_constant", json_number(m.slowest_time_constant)}};
  if (m.has_frequency_response) {
    o["phase_margin_deg"] = optional_number(m.phase_margin_deg);
    o["crossover_hz"] = optional_number(m.crossover_hz);
    o["gain_margin"] = optional_number(m.gain_margin);
    o["gain_margin_db"] = m.gain_margin ? json_number(db(*m.gain_margin)) : ordered_json(nullptr);
    o["phase_crossover_hz"] = optional_number(m.phase_crossover_hz);
    o["gain_margin_low"] = optional_number(m.gain_margin_low);
    o["Ms"] = json_number(m.Ms);
  }
  return o;
}

std::string margins_line(const analysis::Margins& m) {
  if (!m.available) return "linearised loop: no linearisation (" + m.why_not + ")";
  std::string s = fmt::format("linearised loop at the hold: {} (slowest mode {:.3g} s)", m.stable ? "stable" : "UNSTABLE",
                              m.slowest_time_constant);
  if (!m.has_frequency_response) return s;
  s += m.phase_margin_deg ? fmt::format(", phase margin {:.2f} deg at {:.2f} Hz", *m.phase_margin_deg, *m.crossover_hz)
                          : std::string(", no gain crossover");
  s += m.gain_margin ? fmt::format(", gain margin {:.4g} at {:.1f} Hz", *m.gain_margin, *m.phase_crossover_hz)
                     : std::string(", no gain margin above 1");
  return s + fmt::format(", Ms {:.3g}", m.Ms) + (m.stable ? "" : analysis::kUnstableCrossings);
}

std::string bode_csv(const analysis::LoopAnalysis& a, int points) {
  std::string out = "f_hz,L_mag,L_db,L_phase_deg,L_re,L_im,S_db,T_db\n";
  for (const analysis::BodePoint& p : analysis::bode(a, points))
    out += fmt::format("{:.9g},{:.9g},{:.6g},{:.6g},{:.9g},{:.9g},{:.6g},{:.6g}\n", p.frequency_hz, std::abs(p.L),
                       db(std::abs(p.L)), std::arg(p.L) * 180.0 / M_PI, p.L.real(), p.L.imag(), db(std::abs(p.S)),
                       db(std::abs(p.T)));
  return out;
}

std::vector<std::string> analysis_figure_names(const std::string& stem) {
  return {stem + "bode.svg", stem + "sensitivity.svg", stem + "nyquist.svg"};
}

std::string analysis_figures_script(const std::vector<BodeCurve>& curves, const std::string& stem) {
  const auto plot = [&](const std::string& using_clause, const std::string& suffix) {
    std::string s = "plot ";
    for (std::size_t i = 0; i < curves.size(); ++i)
      s += fmt::format("{}'{}' skip 1 using {} with lines lw 1.5 title '{}{}'", i ? ", " : "", curves[i].csv,
                       using_clause, curves[i].title, suffix);
    return s;
  };
  std::string s = "# Regenerate with: gnuplot " + stem + "analysis.gp (in this folder)\n" + gnuplot_terminal(900, 640);
  s += fmt::format("set output '{}bode.svg'\nset multiplot layout 2,1 title 'Loop L(z) broken at T* (docs/model.md section 10)'\n"
                   "set logscale x\nset format x '10^{{%L}}'\nset ylabel '|L| [dB]'\nunset xlabel\n", stem);
  s += plot("1:3", "") + ", 0 with lines dt 2 lc rgb 'gray' notitle\n";
  s += "set xlabel 'f [Hz]'\nset ylabel 'arg L [deg]'\nset yrange [-180:180]\nset ytics 45\n";
  s += plot("1:4", "") + ", -180 with lines dt 2 lc rgb 'gray' notitle, 180 with lines dt 2 lc rgb 'gray' notitle\n";
  s += "unset multiplot\nset autoscale y\nset ytics autofreq\n";
  s += fmt::format("set output '{}sensitivity.svg'\nset title 'Sensitivity S = 1/(1+L) and complementary T = L/(1+L)'\n"
                   "set xlabel 'f [Hz]'\nset ylabel 'magnitude [dB]'\nset yrange [-60:30]\n", stem);
  std::string st = "plot ";
  for (std::size_t i = 0; i < curves.size(); ++i)
    st += fmt::format("{}'{}' skip 1 using 1:7 with lines lw 1.5 title '{} |S|', '{}' skip 1 using 1:8 with lines "
                      "lw 1.5 dt 2 title '{} |T|'", i ? ", " : "", curves[i].csv, curves[i].title, curves[i].csv,
                      curves[i].title);
  s += st + "\n";
  s += fmt::format("set output '{}nyquist.svg'\nunset logscale x\nset format x '%g'\nset title 'Nyquist: L(e^{{jωTs}}), "
                   "unit circle and -1 (clipped)'\nset xlabel 'Re L'\nset ylabel 'Im L'\nset size ratio -1\n"
                   "set xrange [-3:2]\nset yrange [-2.5:2.5]\nset parametric\nset trange [0:2*pi]\n", stem);
  std::string ny = "plot cos(t), sin(t) with lines dt 2 lc rgb 'gray' title 'unit circle'";
  for (const BodeCurve& c : curves)
    ny += fmt::format(", '{}' skip 1 using 5:6 with lines lw 1.5 title '{}', '{}' skip 1 using 5:(-$6) with lines lw 1 "
                      "dt 3 notitle", c.csv, c.title, c.csv);
  s += ny + ", '+' using (-1):(0) with points pt 2 ps 2 lc rgb 'red' title '-1'\nunset parametric\n";
  return s;
}

std::string margins_table(const std::vector<std::string>& names, const std::vector<analysis::LoopAnalysis>& loops,
                          bool markdown) {
  std::string out;
  auto it = std::back_inserter(out);
  const char* sep = markdown ? " | " : "  ";
  const auto row = [&](const std::string& label, const std::string& unit, const auto& value) {
    if (markdown) out += "| ";
    fmt::format_to(it, "{:<22}{}{:<4}", label, sep, unit);
    for (const analysis::LoopAnalysis& a : loops) fmt::format_to(it, "{}{:>12}", sep, a.available ? value(a) : "-");
    out += markdown ? " |\n" : "\n";
  };
  const auto opt = [](const std::optional<double>& v, const char* f) {
    return v ? fmt::format(fmt::runtime(f), *v) : std::string("none");
  };
  if (markdown) out += "| ";
  fmt::format_to(it, "{:<22}{}{:<4}", "margin", sep, "unit");
  for (const std::string& n : names) fmt::format_to(it, "{}{:>12}", sep, n);
  out += markdown ? " |\n" : "\n";
  if (markdown) {
    out += "|---|---|";
    for (std::size_t i = 0; i < names.size(); ++i) out += "---:|";
    out += "\n";
  }
  using LA = analysis::LoopAnalysis;
  row("stable", "", [](const LA& a) { return std::string(a.stable ? "yes" : "NO"); });
  row("slowest_time_constant", "s", [](const LA& a) { return fmt::format("{:.4g}", a.slowest_time_constant); });
  row("phase_margin_deg", "deg", [&](const LA& a) { return opt(a.phase_margin_deg, "{:.2f}"); });
  row("crossover_hz", "Hz", [&](const LA& a) { return opt(a.crossover_hz, "{:.2f}"); });
  row("gain_margin", "1", [&](const LA& a) { return opt(a.gain_margin, "{:.4g}"); });
  row("gain_margin_db", "dB", [&](const LA& a) {
    return a.gain_margin ? fmt::format("{:.2f}", db(*a.gain_margin)) : std::string("none");
  });
  row("phase_crossover_hz", "Hz", [&](const LA& a) { return opt(a.phase_crossover_hz, "{:.1f}"); });
  row("gain_margin_low", "1", [&](const LA& a) { return opt(a.gain_margin_low, "{:.4g}"); });
  row("Ms", "1", [](const LA& a) { return fmt::format("{:.4g}", a.Ms); });
  row("resonance_hz", "Hz", [](const LA& a) { return fmt::format("{:.3f}", a.resonance_hz); });
  row("antiresonance_hz", "Hz", [](const LA& a) { return fmt::format("{:.3f}", a.antiresonance_hz); });
  return out;
}

std::string analysis_report_md(const std::string& controller, const analysis::LoopAnalysis& a,
                               const std::vector<std::string>& figures) {
  std::string s = fmt::format("# Linear analysis: {} at the hold q = {:.6g} rad\n\n", controller, a.q_hold);
  if (!a.available) return s + "No linearisation: " + a.why_not + ".\n";
  s += "The sampled loop (docs/model.md section 10) linearised at rest in static equilibrium at the hold (true plant, "
       "ideal sensors, no limits), broken at the torque command T*: L(z) = -C(z) P(z).\n\n";
  s += "**Verdict:** " + analysis::summary_line(a) + ".\n\n";
  s += margins_table({controller}, {a}, true) + "\n";
  s += "Gain crossovers (|L| = 1):\n\n| f [Hz] | arg L [deg] | phase margin [deg] |\n|---:|---:|---:|\n";
  for (const analysis::GainCrossover& c : a.gain_crossovers)
    s += fmt::format("| {:.4f} | {:.3f} | {:.3f} |\n", c.frequency_hz, c.phase_deg, c.phase_margin_deg);
  s += "\nCrossings of the negative real axis:\n\n| f [Hz] | abs L | margin 1/abs L |\n|---:|---:|---:|\n";
  for (const analysis::PhaseCrossover& c : a.phase_crossovers)
    s += fmt::format("| {:.4f} | {:.5g} | {:.5g} |\n", c.frequency_hz, c.magnitude, c.margin);
  if (!figures.empty()) {
    s += "\n";
    for (const std::string& f : figures) s += fmt::format("![{}]({})\n", f, f);
  }
  return s;
}

}  // namespace fjtune::report
