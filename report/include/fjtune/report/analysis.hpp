#pragma once
// What a linear analysis (docs/model.md section 10) writes: margins as JSON, the frequency response
// as CSV, the Bode, sensitivity and Nyquist figures, a short Markdown report.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fjtune/analysis.hpp"

namespace fjtune::report {

// gain_margin, gain_margin_db, gain_margin_low, phase_crossover_hz, phase_margin_deg,
// crossover_hz, Ms, stable, slowest_time_constant, resonance_hz, antiresonance_hz and every
// crossing (null where there is none). {"available": false, "why_not": ...} without a
// linearisation.
nlohmann::ordered_json margins_json(const analysis::LoopAnalysis& a);
// The compact form recorded by simulate, tune and robustness (the same names, no crossings lists).
nlohmann::ordered_json margins_json(const analysis::Margins& m);
// The verdict in one line, from the compact form.
std::string margins_line(const analysis::Margins& m);

// bode.csv: f_hz, L_mag, L_db, L_phase_deg, L_re, L_im, S_db, T_db.
std::string bode_csv(const analysis::LoopAnalysis& a, int points = 800);

// One loop of a figure: its title and its bode.csv (relative to the folder gnuplot runs in).
struct BodeCurve {
  std::string title;
  std::string csv;
};
// A gnuplot script drawing `<stem>bode.svg` (|L| and arg L), `<stem>sensitivity.svg` (|S| and
// |T|) and `<stem>nyquist.svg` (L with the unit circle and -1), one curve per loop.
std::string analysis_figures_script(const std::vector<BodeCurve>& curves, const std::string& stem = "");
// The SVG names that script writes.
std::vector<std::string> analysis_figure_names(const std::string& stem = "");

// report.md: the verdict, the margins table and the crossings.
std::string analysis_report_md(const std::string& controller, const analysis::LoopAnalysis& a,
                               const std::vector<std::string>& figures);

// The margins table rows, shared by the report and the terminal.
std::string margins_table(const std::vector<std::string>& names,
                          const std::vector<analysis::LoopAnalysis>& loops, bool markdown);

}  // namespace fjtune::report
