// What fjtune robustness writes and prints (see fjtune/report/robustness.hpp).
#include "fjtune/report/robustness.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

#include "fjtune/error.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/gains_file.hpp"
#include "fjtune/report/html.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/version.hpp"

namespace fjtune::report {
namespace {

using nlohmann::ordered_json;
namespace rb = robustness;

const std::array<const char*, 6> kColours{"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

// A coordinate's name: "K", or an arm's "K_2" (docs/model.md section 8).
const std::string& pname(const UncertainParam& u) { return u.name; }

// A statistic for a table: "-" when there is none (NaN: no draw counted).
std::string stat(double v) { return std::isfinite(v) ? fmt::format("{:.4g}", v) : std::string("-"); }
std::string percent(double v) { return std::isfinite(v) ? fmt::format("{:.1f} %", 100 * v) : std::string("-"); }

ordered_json summary_json(const rb::Summary& s) {
  return {{"mean", json_number(s.mean)}, {"min", json_number(s.min)}, {"p5", json_number(s.p5)}, {"p25", json_number(s.p25)},
          {"p50", json_number(s.p50)}, {"p75", json_number(s.p75)}, {"p95", json_number(s.p95)}, {"max", json_number(s.max)}};
}

ordered_json outcome_json(const rb::Outcome& o) {
  ordered_json m = ordered_json::object();
  for (const MetricInfo& info : kMetricInfo) m[std::string(info.name)] = json_number(o.metrics.*info.member);
  return {{"status", to_string(o.status)}, {"cost", o.cost}, {"spec_margin", o.margin}, {"meets_spec", o.meets_spec()},
          {"metrics", m}, {"margins", margins_json(o.loop)}};
}

ordered_json deltas_json(const Deltas& d, const std::vector<UncertainParam>& varied) {
  ordered_json j = ordered_json::object();
  for (const UncertainParam& u : varied) j[pname(u)] = d[u];
  return j;
}

// The columns of d_<param>: the varied coordinates, and Kt (each joint's) when it follows KE.
std::vector<UncertainParam> delta_columns(const rb::Analysis& a, const Config& config) {
  std::vector<UncertainParam> cols = a.varied;
  if (config.uncertainty.Kt_follows_KE) {
    const std::size_t kt = param_with(kTiedToKE);
    for (const UncertainParam& u : a.varied)
      if (kParamInfo[u.param].name == "KE")
        cols.push_back({kt, u.joint, a.joints == 1 ? std::string(kParamInfo[kt].name) : fmt::format("{}_{}", kParamInfo[kt].name, u.joint + 1)});
  }
  return cols;
}

// `fjtune simulate` on draw `d` of candidate `label` (its config is candidates/<label>.toml); an
// arm's perturbed parameters as arrays of every joint's value.
std::string replay_command(const std::string& dir, const rb::Candidate& c, const Deltas& d) {
  std::string cmd = "fjtune simulate --config " + shell_quote(fmt::format("{}/candidates/{}.toml", dir, c.label));
  const int n = c.scenario.joints;
  std::array<PlantParams<double>, kMaxJoints> plant = c.scenario.plant;
  perturb_plant(plant, c.scenario.nominal, n, d);
  for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
    std::vector<std::string> values;
    bool changed = false;
    for (int j = 0; j < n; ++j) {
      changed = changed || d.joint[static_cast<std::size_t>(j)][i] != 0.0;
      values.push_back(fmt::format("{}", plant[static_cast<std::size_t>(j)].*kParamInfo[i].member));
    }
    if (changed)
      cmd += " --set " + shell_quote(n == 1 ? fmt::format("plant.{}={}", kParamInfo[i].name, values[0])
                                            : fmt::format("plant.{}=[{}]", kParamInfo[i].name, fmt::join(values, ",")));
  }
  return cmd;
}

std::string samples_csv(const rb::Analysis& a, const Config& config) {
  const std::vector<UncertainParam> cols = delta_columns(a, config);
  std::string out = "index";
  for (const UncertainParam& u : cols) out += ",d_" + pname(u);
  for (const std::string& l : a.labels) {
    for (const MetricInfo& m : kMetricInfo) out += fmt::format(",{}.{}", l, m.name);
    out += fmt::format(",{0}.status,{0}.cost,{0}.spec_margin,{0}.loop_stable,{0}.Ms", l);
  }
  out += "\n";
  auto it = std::back_inserter(out);
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    fmt::format_to(it, "{}", k);
    for (const UncertainParam& u : cols) fmt::format_to(it, ",{}", a.samples[k][u]);
    for (std::size_t c = 0; c < a.labels.size(); ++c) {
      const rb::Outcome& o = a.monte_carlo[c][k];
      for (const MetricInfo& m : kMetricInfo) fmt::format_to(it, ",{}", o.metrics.*m.member);
      fmt::format_to(it, ",{},{},{}", to_string(o.status), o.cost, o.margin);
      if (o.loop.available) fmt::format_to(it, ",{},{}", o.loop.stable ? 1 : 0, o.loop.Ms);
      else out += ",,";
    }
    out += "\n";
  }
  return out;
}

std::string fmt_margin(const rb::Margin& m, bool upper) {
  if (!m.computed) return "not computed";
  if (m.fails_at_nominal) return "fails at 0";
  const double v = upper ? m.upper : m.lower;
  return fmt::format("{}{:+.1f} %", (upper ? m.upper_open : m.lower_open) ? "beyond " : "", 100 * v);
}

// ---- figures --------------------------------------------------------------------------------

struct FigureData {
  std::string script;
  std::vector<std::string> files;  // SVGs the script writes
};

std::string tornado_csv(const rb::Analysis& a, bool margin) {
  // row, name, then per candidate: value at the low end, value at the high end, nominal value.
  std::string out = "row,param";
  for (const std::string& l : a.labels) out += fmt::format(",{0}_low,{0}_high,{0}_nominal", l);
  out += "\n";
  for (std::size_t j = 0; j < a.sweeps.size(); ++j) {
    const rb::Sweep& s = a.sweeps[j];
    out += fmt::format("{},{}", j, pname(s.param));
    for (std::size_t c = 0; c < a.labels.size(); ++c) {
      const auto& o = s.outcomes[c];
      auto value = [&](const rb::Outcome& x) {
        if (!x.ran) return std::numeric_limits<double>::quiet_NaN();
        return margin ? x.margin : x.cost / std::max(1e-300, a.nominal[c].cost);
      };
      out += fmt::format(",{},{},{}", value(o.front()), value(o.back()), margin ? a.nominal[c].margin : 1.0);
    }
    out += "\n";
  }
  return out;
}

// The gains under test, one row per candidate, with the nominal model's differences from the defaults.
std::string gains_table(const std::vector<rb::Candidate>& candidates) {
  std::string md = "## Gains under test\n\n| candidate | controller | gains |\n|---|---|---|\n";
  for (const rb::Candidate& c : candidates) {
    std::vector<std::string> g;
    for (const GainInfo& info : gains_of(c.scenario.controller))
      if (c.scenario.joints == 1) {
        g.push_back(fmt::format("`{}` = {:.6g} {}", info.name, gain(c.scenario, info), info.unit));
      } else {  // an arm: joint by joint
        std::vector<std::string> v;
        for (int j = 0; j < c.scenario.joints; ++j) v.push_back(fmt::format("{:.6g}", gain(c.scenario, info, j)));
        g.push_back(fmt::format("`{}` = [{}] {}", info.name, fmt::join(v, ", "), info.unit));
      }
    md += fmt::format("| {} | {} | {} |\n", c.label, to_string(c.scenario.controller), fmt::join(g, ", "));
  }
  return md + "\n";
}

FigureData figures(const rb::Analysis& a, const std::map<std::string, bool>& log_bins, const RobustnessSpec& spec) {
  FigureData f;
  const std::size_t C = a.labels.size(), K = a.sweeps.size();
  std::string& s = f.script;
  s = "# Regenerate the figures with: gnuplot figures.gp (in this folder)\n" + gnuplot_terminal(1200, 120 + 34 * static_cast<int>(K)) + "set key off\n";
  // Plain text labels: metric and signal names have underscores.
  const std::string plain = "set termoption noenhanced\n";
  s += plain;
  // Tornado charts: cost ratio (log axis) and spec margin, shared x axis across the candidates.
  double lo = 1, hi = 1, mlo = 0, mhi = 0;
  for (const rb::Sweep& sw : a.sweeps)
    for (std::size_t c = 0; c < C; ++c)
      for (const rb::Outcome& o : {sw.outcomes[c].front(), sw.outcomes[c].back()}) {
        if (!o.ran) continue;
        const double r = o.cost / std::max(1e-300, a.nominal[c].cost);
        lo = std::min(lo, r);
        hi = std::max(hi, r);
        mlo = std::min({mlo, o.margin, a.nominal[c].margin});
        mhi = std::max({mhi, o.margin, a.nominal[c].margin});
      }
  mlo = std::max(mlo, -2.0);
  std::string ytics = "set ytics (";
  for (std::size_t j = 0; j < K; ++j) ytics += fmt::format("{}'{}' {}", j ? ", " : "", pname(a.sweeps[j].param), j);
  ytics += ")\n";
  for (const bool margin : {false, true}) {
    if (!a.ran.sweeps) break;
    const std::string name = margin ? "tornado_margin.svg" : "tornado_cost.svg";
    f.files.push_back(name);
    s += fmt::format("\nset output '{}'\nset multiplot layout 1,{} title '{}'\n{}set yrange [-0.7:{}]\n", name, C,
                     margin ? "Spec margin (>= 0: acceptable) at each end of the parameter box, the others nominal "
                              "(blue: low end, red: high end)"
                            : "Cost on the perturbed plant / cost on the nominal plant, at each end of the box "
                              "(blue: low end, red: high end)",
                     ytics, K - 0.3);
    if (margin) {
      // The spec bound is margin 0: a dotted line, acceptable to its right.
      s += fmt::format("unset logscale x\nset xrange [{}:{}]\nset xlabel 'spec margin [1]'\n"
                       "set arrow 1 from first 0, graph 0 to first 0, graph 1 nohead dt 3 lw 2 lc rgb '#000000'\n",
                       mlo - 0.05, mhi + 0.05);
    } else {
      s += fmt::format("set logscale x\nset xrange [{}:{}]\nset xlabel 'cost / nominal cost [1]'\n"
                       "", lo / 1.3, hi * 1.3);
    }
    for (std::size_t c = 0; c < C; ++c) {
      const int col = 3 + 3 * static_cast<int>(c);
      s += fmt::format("set title '{}'\n", a.labels[c]);
      // A bar from the nominal value to the value at each end.
      s += fmt::format(
          "plot 'tornado_{0}.csv' skip 1 using ((${1}+${3})/2):($1+0.18):((${1}<${3})?${1}:${3}):((${1}<${3})?${3}:${1}):($1):($1+0.36) "
          "with boxxyerror fs solid 0.7 lc rgb '#1f77b4', "
          "'' skip 1 using ((${2}+${3})/2):($1-0.18):((${2}<${3})?${2}:${3}):((${2}<${3})?${3}:${2}):($1-0.36):($1) "
          "with boxxyerror fs solid 0.7 lc rgb '#d62728', "
          "'' skip 1 using {4}:1 with lines dt 2 lc rgb '#444444'\n",
          margin ? "margin" : "cost", col, col + 1, col + 2, margin ? "(0)" : "(1)");
    }
    s += "unset multiplot\nunset logscale x\nset yrange [*:*]\nset xrange [*:*]\nset ytics autofreq\n"
         "unset arrow 1\nunset xlabel\n";
  }
  // Distributions of four metrics, overlaid per candidate (none when every draw diverged: no data).
  const bool distributions = a.ran.monte_carlo && a.any_draw_finished();
  if (distributions) {
  s += "\n" + gnuplot_terminal(1200, 700) + plain + "unset title\nset output 'distributions.svg'\nset key tmargin right horizontal\nset format x '%g'\nset ylabel 'fraction of draws [1]'\n"
       "set multiplot layout 2,2 title 'Metric distributions over the Monte Carlo draws (dotted: the spec bound)'\n";
  f.files.push_back("distributions.svg");
  for (const char* m : {"itae_theta", "max_abs_e_q", "peak_current", "tv_voltage"}) {
    const std::size_t mi = metric_index(m);
    s += fmt::format("{}set xlabel '{} [{}]'\n", log_bins.at(m) ? "set logscale x\n" : "unset logscale x\n", m,
                     kMetricInfo[mi].unit);
    // The spec bound, when [spec] sets one for this metric; the x range stretches to show it.
    // A bound far off the data would squash the histogram: then it is named, not drawn.
    if (spec.spec[mi])
      s += fmt::format(
          "set xrange [*:*]\nstats 'dist_{1}.csv' skip 1 using 1 nooutput\nb_ = {0}; lo_ = STATS_min; hi_ = STATS_max\n"
          "near_ = {2} ? (b_ > lo_ / 3 && b_ < hi_ * 3) : (b_ > lo_ - 0.5 * (hi_ - lo_) && b_ < hi_ + 0.5 * (hi_ - lo_))\n"
          "if (near_) {{\n  lo_ = b_ < lo_ ? b_ : lo_; hi_ = b_ > hi_ ? b_ : hi_\n"
          "  set xrange [{2} ? lo_ / 1.1 : lo_ - 0.05 * (hi_ - lo_) : {2} ? hi_ * 1.1 : hi_ + 0.05 * (hi_ - lo_)]\n"
          "  set arrow 1 from first b_, graph 0 to first b_, graph 1 nohead dt 3 lw 2 lc rgb '#000000'\n  unset label 1\n"
          "}} else {{\n  unset arrow 1\n"
          "  set label 1 sprintf('spec bound %g {3}, off the scale', b_) at graph 0.98, graph 0.92 right\n}}\n",
          *spec.spec[mi], m, log_bins.at(m) ? 1 : 0, kMetricInfo[mi].unit);
    else
      s += "unset arrow 1\nunset label 1\nset xrange [*:*]\n";
    s += "plot ";
    for (std::size_t c = 0; c < C; ++c)
      s += fmt::format("{}'dist_{}.csv' skip 1 using 1:{} with steps lw 2 lc rgb '{}' title '{}'", c ? ", " : "", m, c + 2,
                       kColours[c % kColours.size()], a.labels[c]);
    s += "\n";
  }
  s += "unset multiplot\nunset logscale x\nunset arrow 1\nunset label 1\nset xrange [*:*]\nunset ylabel\nset xlabel 't [s]'\n";
  }
  // Envelopes, one column per candidate, on shared y ranges.
  // An arm: two rows per joint.
  const std::size_t J = static_cast<std::size_t>(a.envelope.joints);
  if (distributions) {
  s += "\n" + gnuplot_terminal(1200, 380 * 2 * static_cast<int>(J)) + plain + "set output 'envelope.svg'\nset key below\n" +
       fmt::format("set multiplot layout {},{} title '5-95 % envelope (band) and median (line) over the Monte Carlo draws'\n", 2 * J, C);
  f.files.push_back("envelope.svg");
  for (std::size_t j = 0; j < J; ++j)
  for (int which = 0; which < 2; ++which) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t c = 0; c < C; ++c) {
      const auto& band = which == 0 ? a.envelope.q[c * J + j] : a.envelope.motor_error[c * J + j];
      for (double v : band[0]) lo = std::min(lo, v);
      for (double v : band[2]) hi = std::max(hi, v);
    }
    if (!(hi > lo)) hi = lo + 1e-9;
    const double pad = 0.05 * (hi - lo);
    const std::string joint = J == 1 ? "" : fmt::format(", joint {}", j + 1);
    for (std::size_t c = 0; c < C; ++c) {
      const int base = 2 + 6 * static_cast<int>(c * J + j) + 3 * which;
      s += fmt::format("set title '{}{}'\nset ylabel '{}'\nset yrange [{}:{}]\nplot 'envelope.csv' skip 1 using 1:{}:{} with filledcurves "
                       "fs transparent solid 0.3 lc rgb '{}' title '5-95 %', '' skip 1 using 1:{} with lines lw 2 lc rgb '{}' "
                       "title 'median'\n",
                       a.labels[c], joint, which == 0 ? "link angle q [rad]" : "motor error (theta_ref - theta)/N [rad]", lo - pad,
                       hi + pad, base, base + 2, kColours[c % kColours.size()], base + 1, kColours[c % kColours.size()]);
    }
  }
  s += "unset multiplot\nset yrange [*:*]\nunset title\n";
  }
  // Worst-case responses against the nominal ones.
  if (a.ran.worst) {
  s += "\n" + gnuplot_terminal(1200, 380 * 2 * static_cast<int>(J)) + plain + "set output 'worst_case.svg'\nset key below\n" +
       fmt::format("set multiplot layout {},{} title 'Worst-case plant (largest cost) against the nominal plant'\n", 2 * J, C);
  f.files.push_back("worst_case.svg");
  const std::optional<double> e_q_bound = spec.spec[metric_index("max_abs_e_q")];
  for (std::size_t j = 0; j < J; ++j)
  for (int which = 0; which < 2; ++which)
    for (std::size_t c = 0; c < C; ++c) {
      const int col = 2 + 3 * static_cast<int>(j) + which;  // worst/<label>.csv: q, motor_error, q_ref per joint
      const std::string joint = J == 1 ? "" : fmt::format(", joint {}", j + 1);
      s += fmt::format("set title '{}{}'\nset ylabel '{}'\nplot 'worst/{}.csv' skip 1 using 1:{} with lines lw 2 lc rgb '#d62728' "
                       "title 'worst case', 'worst/{}_nominal.csv' skip 1 using 1:{} with lines lw 1.5 lc rgb '#1f77b4' "
                       "title 'nominal'",
                       a.labels[c], joint, which == 0 ? "q [rad]" : "motor error, link side [rad]", a.labels[c], col,
                       a.labels[c], col);
      // The link angle's spec: q_ref ± max_abs_e_q.
      if (which == 0 && e_q_bound)
        s += fmt::format(", 'worst/{0}_nominal.csv' skip 1 using 1:(${2}-{1}) with lines dt 3 lw 1.5 lc rgb '#000000' "
                         "title 'q_ref ± {1} rad (spec)', '' skip 1 using 1:(${2}+{1}) with lines dt 3 lw 1.5 lc rgb '#000000' notitle",
                         a.labels[c], *e_q_bound, col + 2);
      s += "\n";
    }
  s += "unset multiplot\n";
  }
  // Sweeps: cost against each parameter's error.
  const int cols = 4, rows_n = static_cast<int>((K + cols - 1) / cols);
  if (a.ran.sweeps) {
  s += "\n" + gnuplot_terminal(1200, 300 * std::max(1, rows_n)) + plain + "set output 'sweeps.svg'\nset key below\n" +
       fmt::format("set multiplot layout {},{} title 'Cost against one parameter error at a time (log scale)'\n"
                   "set logscale y\nset format y '%.0e'\nset xlabel 'relative error [1]'\nset ylabel 'cost [1]'\n", std::max(1, rows_n), cols);
  f.files.push_back("sweeps.svg");
  for (std::size_t j = 0; j < K; ++j) {
    // Five ticks across the box, so that the labels of a narrow panel do not run together.
    const double lo_j = a.sweeps[j].deltas.front(), hi_j = a.sweeps[j].deltas.back();
    s += fmt::format("set title '{}'\nset xtics ({:g}, {:g}, 0, {:g}, {:g})\nplot ", pname(a.sweeps[j].param), lo_j, lo_j / 2,
                     hi_j / 2, hi_j);
    for (std::size_t c = 0; c < C; ++c)
      s += fmt::format("{}'sweeps.csv' skip 1 using ($1=={} ? $2 : NaN):{} with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '{}' title '{}'",
                       c ? ", " : "", j, 3 + 2 * c, kColours[c % kColours.size()], a.labels[c]);
    s += "\n";
  }
  s += "unset multiplot\nunset logscale y\nset format y '%g'\nset xtics autofreq\n";
  }
  return f;
}

// A histogram of one metric over the draws, per candidate (fraction of draws per bin); bins in
// log scale when the values are positive and span more than a factor 20.
std::string distribution_csv(const rb::Analysis& a, std::size_t metric, bool& log_bins) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& runs : a.monte_carlo)
    for (const rb::Outcome& o : runs)
      if (o.status == RunStatus::Ok) {
        lo = std::min(lo, o.metrics.*kMetricInfo[metric].member);
        hi = std::max(hi, o.metrics.*kMetricInfo[metric].member);
      }
  const int bins = 40;
  if (!(hi > lo)) hi = lo + 1e-12 + std::abs(lo) * 1e-6;
  log_bins = lo > 0 && hi / lo > 20;
  auto to_axis = [&](double v) { return log_bins ? std::log(v) : v; };
  auto from_axis = [&](double v) { return log_bins ? std::exp(v) : v; };
  const double alo = to_axis(lo), ahi = to_axis(hi);
  std::vector<std::vector<double>> count(a.labels.size(), std::vector<double>(bins, 0.0));
  for (std::size_t c = 0; c < a.labels.size(); ++c)
    for (const rb::Outcome& o : a.monte_carlo[c]) {
      if (o.status != RunStatus::Ok) continue;
      const int b = std::clamp(static_cast<int>((to_axis(o.metrics.*kMetricInfo[metric].member) - alo) / (ahi - alo) * bins), 0, bins - 1);
      count[c][b] += 1.0 / static_cast<double>(a.samples.size());
    }
  std::string out = "bin";
  for (const std::string& l : a.labels) out += "," + l;
  out += "\n";
  for (int b = 0; b < bins; ++b) {
    out += fmt::format("{}", from_axis(alo + (ahi - alo) * (b + 0.5) / bins));
    for (std::size_t c = 0; c < a.labels.size(); ++c) out += fmt::format(",{}", count[c][b]);
    out += "\n";
  }
  return out;
}

// Per candidate (and an arm's joint, suffixed _j): q5, q50, q95, e5, e50, e95.
std::string envelope_csv(const rb::Analysis& a) {
  const int J = a.envelope.joints;
  std::string out = "t";
  for (const std::string& l : a.labels)
    for (int j = 0; j < J; ++j)
      out += fmt::format(",{0}.q5{1},{0}.q50{1},{0}.q95{1},{0}.e5{1},{0}.e50{1},{0}.e95{1}", l,
                         J == 1 ? std::string() : fmt::format("_{}", j + 1));
  out += "\n";
  for (std::size_t r = 0; r < a.envelope.t.size(); ++r) {
    out += fmt::format("{}", a.envelope.t[r]);
    for (std::size_t c = 0; c < a.labels.size() * static_cast<std::size_t>(J); ++c) {
      for (int k = 0; k < 3; ++k) out += fmt::format(",{}", a.envelope.q[c][k][r]);
      for (int k = 0; k < 3; ++k) out += fmt::format(",{}", a.envelope.motor_error[c][k][r]);
    }
    out += "\n";
  }
  return out;
}

std::string sweeps_csv(const rb::Analysis& a) {
  std::string out = "sweep,delta";
  for (const std::string& l : a.labels) out += fmt::format(",{0}.cost,{0}.spec_margin", l);
  out += ",param\n";
  for (std::size_t j = 0; j < a.sweeps.size(); ++j)
    for (std::size_t k = 0; k < a.sweeps[j].deltas.size(); ++k) {
      out += fmt::format("{},{}", j, a.sweeps[j].deltas[k]);
      for (std::size_t c = 0; c < a.labels.size(); ++c) {
        const rb::Outcome& o = a.sweeps[j].outcomes[c][k];
        out += o.ran ? fmt::format(",{},{}", o.cost, o.margin) : std::string(",NaN,NaN");
      }
      out += fmt::format(",{}\n", pname(a.sweeps[j].param));
    }
  return out;
}

// t, q, motor error, q_ref of a run (thinned), for the worst-case figure; an arm's joint by
// joint (q_1, motor_error_1, q_ref_1, q_2, …).
std::string response_csv(const SimResult& r, const Scenario& sc) {
  const std::size_t J = static_cast<std::size_t>(sc.joints);
  std::string out = "t";
  for (std::size_t j = 0; j < J; ++j)
    out += J == 1 ? std::string(",q,motor_error,q_ref") : fmt::format(",q_{0},motor_error_{0},q_ref_{0}", j + 1);
  out += "\n";
  for (std::size_t k = 0; k + J <= r.log.size(); k += J) {
    out += fmt::format("{}", r.log[k].t);
    for (std::size_t j = 0; j < J; ++j) {
      const LogRow& x = r.log[k + j];
      out += fmt::format(",{},{},{}", x.q, (x.theta_ref - x.theta) / sc.plant[j].N, x.q_ref);
    }
    out += "\n";
  }
  return out;
}

// The headline numbers per candidate, for report.md (long labels) and the terminal (short ones).
struct GlanceRow {
  std::string label, short_label;
  std::vector<std::string> values;  // per candidate
};
std::vector<GlanceRow> glance(const rb::Analysis& a) {
  std::vector<GlanceRow> rows;
  auto add = [&](std::string label, std::string short_label, auto value) {
    GlanceRow r{std::move(label), std::move(short_label), {}};
    for (std::size_t c = 0; c < a.labels.size(); ++c) r.values.push_back(value(c));
    rows.push_back(std::move(r));
  };
  add("cost, nominal plant", "cost, nominal", [&](std::size_t c) { return fmt::format("{:.4g}", a.nominal[c].cost); });
  if (a.ran.monte_carlo) {
    add("cost, Monte Carlo median", "cost, median", [&](std::size_t c) { return stat(a.cost_summary[c].p50); });
    add("cost, Monte Carlo 95 %", "cost, 95 %", [&](std::size_t c) { return stat(a.cost_summary[c].p95); });
  }
  if (a.ran.worst)
    add("cost, worst case found", "cost, worst case", [&](std::size_t c) { return fmt::format("{:.4g}", a.worst_cost[c].outcome.cost); });
  if (a.ran.monte_carlo) {
    add("P(spec met)", "P(spec met)", [&](std::size_t c) { return percent(a.spec_probability[c]); });
    add("diverged", "diverged", [&](std::size_t c) { return percent(a.divergence_rate[c]); });
  }
  // The linearised loop at the hold (docs/model.md section 10): nominal plant, then over the draws.
  const auto linearised = [&](std::size_t c) { return a.nominal[c].loop.available; };
  add("loop at the hold, nominal", "loop, nominal", [&](std::size_t c) {
    const analysis::Margins& m = a.nominal[c].loop;
    if (!m.available) return std::string("no linearisation");
    return fmt::format("{}, PM {}", m.stable ? "stable" : "UNSTABLE",
                       m.phase_margin_deg ? fmt::format("{:.1f} deg", *m.phase_margin_deg) : std::string("none"));
  });
  add("Ms, nominal plant", "Ms, nominal", [&](std::size_t c) {
    return linearised(c) ? fmt::format("{:.3g}", a.nominal[c].loop.Ms) : std::string("-");
  });
  if (!a.ran.monte_carlo) return rows;
  add("Ms, Monte Carlo median (stable draws)", "Ms, median", [&](std::size_t c) {
    return linearised(c) && std::isfinite(a.Ms_summary[c].p50) ? fmt::format("{:.3g}", a.Ms_summary[c].p50) : std::string("-");
  });
  add("Ms, Monte Carlo 95 % (stable draws)", "Ms, 95 %", [&](std::size_t c) {
    return linearised(c) && std::isfinite(a.Ms_summary[c].p95) ? fmt::format("{:.3g}", a.Ms_summary[c].p95) : std::string("-");
  });
  add("Ms, Monte Carlo max (stable draws)", "Ms, max", [&](std::size_t c) {
    return linearised(c) && std::isfinite(a.Ms_summary[c].max) ? fmt::format("{:.3g}", a.Ms_summary[c].max) : std::string("-");
  });
  add("P(stable at the hold)", "P(stable)", [&](std::size_t c) {
    return linearised(c) ? percent(a.stable_probability[c]) : std::string("-");
  });
  return rows;
}

std::string spec_text(const RobustnessSpec& rs) {
  std::string s;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (rs.spec[i]) s += fmt::format("{}`{} <= {:g}`", s.empty() ? "" : ", ", kMetricInfo[i].name, *rs.spec[i]);
  if (rs.stable) s += std::string(s.empty() ? "" : ", ") + "the linearised loop at the hold stable (`spec.stable`)";
  return s.empty() ? "no bound (every run acceptable)" : s;
}

std::string uncertainty_text(const rb::Analysis& a, const Config& config) {
  std::string s;
  for (std::size_t i : config.uncertainty.varied())
    s += fmt::format("{}`{}` {} ±{:g} %", s.empty() ? "" : ", ", kParamInfo[i].name, to_string(config.uncertainty.params[i].distribution),
                     100 * config.uncertainty.params[i].range);
  if (config.uncertainty.Kt_follows_KE) s += " (`Kt` follows `KE`)";
  if (a.joints > 1)
    s += fmt::format(", on each of the {} joints, drawn independently (`K_1`, `K_2`, …: joint 1's, joint 2's); the sweeps "
                     "and margins take one joint's parameter at a time", a.joints);
  return s;
}

}  // namespace

ordered_json robustness_summary_json(const std::vector<robustness::Candidate>& candidates, const robustness::Analysis& a,
                                     const Config& config, const std::string* shown_dir, const ordered_json* provenance) {
  const std::size_t C = candidates.size();
  ordered_json per = ordered_json::object();
  for (std::size_t c = 0; c < C; ++c) {
    ordered_json metrics = ordered_json::object();
    for (std::size_t m = 0; m < kMetricInfo.size(); ++m) metrics[std::string(kMetricInfo[m].name)] = summary_json(a.metric_summary[c][m]);
    ordered_json wins = ordered_json::object();
    for (std::size_t d = 0; d < C; ++d)
      if (d != c) wins[a.labels[d]] = json_number(a.win_rate[c][d]);
    ordered_json margins = ordered_json::object();
    for (std::size_t j = 0; a.ran.margins && j < a.varied.size(); ++j) {
      const rb::Margin& m = a.margins[c][j];
      margins[pname(a.varied[j])] = m.computed ? ordered_json{{"lower", m.lower}, {"upper", m.upper}, {"lower_open", m.lower_open},
                                                              {"upper_open", m.upper_open}, {"fails_at_nominal", m.fails_at_nominal}}
                                               : ordered_json(nullptr);
    }
    ordered_json sweeps = ordered_json::object();
    for (const rb::Sweep& s : a.sweeps) {
      ordered_json pts = ordered_json::array();
      for (std::size_t k = 0; k < s.deltas.size(); ++k)
        pts.push_back({{"delta", s.deltas[k]}, {"cost", s.outcomes[c][k].ran ? json_number(s.outcomes[c][k].cost) : ordered_json(nullptr)},
                       {"spec_margin", s.outcomes[c][k].ran ? json_number(s.outcomes[c][k].margin) : ordered_json(nullptr)}});
      sweeps[pname(s.param)] = pts;
    }
    auto worst_json = [&](const rb::WorstCase& w) {
      ordered_json j{{"objective", w.objective}, {"deltas", deltas_json(w.deltas, a.varied)},
                     {"outcome", outcome_json(w.outcome)}, {"evaluations", w.evaluations},
                     {"from_monte_carlo", w.from_monte_carlo}};
      if (shown_dir) j["replay"] = replay_command(*shown_dir, candidates[c], w.deltas);
      return j;
    };
    // The keys of the analyses that ran, in the same order as ever.
    ordered_json& cand = per[a.labels[c]];
    cand = {{"nominal", outcome_json(a.nominal[c])}};
    if (!a.nominal_message[c].empty()) cand["nominal"]["message"] = a.nominal_message[c];
    if (a.ran.monte_carlo)
      cand["monte_carlo"] = {{"samples", a.samples.size()}, {"cost", summary_json(a.cost_summary[c])},
                             {"metrics", metrics}, {"spec_probability", json_number(a.spec_probability[c])},
                             {"divergence_rate", json_number(a.divergence_rate[c])}, {"win_rate_against", wins},
                             {"linearised_draws", a.linearised_draws[c]},
                             {"unstable_rate", json_number(a.unstable_rate[c])},
                             {"stable_probability", json_number(a.stable_probability[c])},
                             {"Ms", summary_json(a.Ms_summary[c])}};
    if (a.ran.worst) cand["worst_case"] = {{"cost", worst_json(a.worst_cost[c])}, {"margin", worst_json(a.worst_margin[c])}};
    if (a.ran.margins) cand["margins"] = margins;
    if (a.ran.sweeps) cand["sweeps"] = sweeps;
  }
  ordered_json box = ordered_json::object();
  for (std::size_t j = 0; j < a.varied.size(); ++j) box[pname(a.varied[j])] = {a.box[j].first, a.box[j].second};
  ordered_json spec = ordered_json::object();
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (config.robustness.spec[i]) spec[std::string(kMetricInfo[i].name)] = *config.robustness.spec[i];
  spec["stable"] = config.robustness.stable;
  ordered_json summary = {{"status", a.interrupted ? "interrupted" : "ok"},
                          {"candidates", a.labels},
                          {"seed", config.uncertainty.seed},
                          {"samples", a.samples.size()},
                          {"box", box},
                          {"spec", spec},
                          {"controllers", per}};
  if (provenance) summary["provenance"] = *provenance;
  // A partial selection says which ran (a default run's summary.json is as it always was).
  if (!a.ran.all()) summary["analyses"] = rb::analysis_names(a.ran);
  return summary;
}

RobustnessReport write_robustness_report(const OutputFolder& folder, const std::string& subdir,
                                         const std::vector<robustness::Candidate>& candidates,
                                         const robustness::Analysis& a, const Config& config,
                                         const nlohmann::ordered_json& provenance,
                                         const std::vector<std::string>& header, const std::string& title) {
  const std::string prefix = subdir.empty() ? "" : subdir + "/";
  const std::filesystem::path dir = folder.staged(prefix + "x").parent_path();
  const std::string shown_dir = subdir.empty() ? folder.dir().string() : (folder.dir() / subdir).lexically_normal().string();
  const std::size_t C = candidates.size();
  RobustnessReport out;

  folder.write(prefix + "config.toml", to_toml(config, header));
  for (const rb::Candidate& c : candidates) {
    Config cc = config;
    cc.scenario = c.scenario;
    folder.write(prefix + "candidates/" + c.label + ".toml", to_toml(cc, header));
  }
  // Only the files of the analyses that ran (--analyses).
  if (a.ran.monte_carlo) folder.write(prefix + "samples.csv", samples_csv(a, config));
  if (a.ran.sweeps) {
    folder.write(prefix + "tornado_cost.csv", tornado_csv(a, false));
    folder.write(prefix + "tornado_margin.csv", tornado_csv(a, true));
  }
  std::map<std::string, bool> log_bins;
  for (const char* m : {"itae_theta", "max_abs_e_q", "peak_current", "tv_voltage"}) {
    if (a.ran.monte_carlo) folder.write(prefix + "dist_" + m + ".csv", distribution_csv(a, metric_index(m), log_bins[m]));
  }
  if (a.ran.monte_carlo) folder.write(prefix + "envelope.csv", envelope_csv(a));
  if (a.ran.sweeps) folder.write(prefix + "sweeps.csv", sweeps_csv(a));
  for (std::size_t c = 0; a.ran.worst && c < C; ++c) {
    const long every = std::max(1L, candidates[c].scenario.sample_count() / 1000);
    SimResult worst, nominal;
    rb::evaluate(candidates[c], a.worst_cost[c].deltas, config, every, &worst);
    rb::evaluate(candidates[c], Deltas{}, config, every, &nominal);
    folder.write(prefix + "worst/" + a.labels[c] + ".csv", response_csv(worst, candidates[c].scenario));
    folder.write(prefix + "worst/" + a.labels[c] + "_nominal.csv", response_csv(nominal, candidates[c].scenario));
  }
  const FigureData fig = figures(a, log_bins, config.robustness);
  // Interrupted: the figures of a partial analysis are not drawn (figures.gp still is written).
  const bool plotted = !a.interrupted && run_gnuplot(dir, "figures.gp", fig.script);
  if (a.interrupted) folder.write(prefix + "figures.gp", fig.script);
  if (plotted) out.figures = fig.files;

  const ordered_json summary = robustness_summary_json(candidates, a, config, &shown_dir, &provenance);
  folder.write(prefix + "summary.json", summary.dump(2) + "\n");
  out.summary = summary;

  // report.md, then report.html from it.
  std::string md = fmt::format("# {}\n\n", title);
  md += fmt::format("fjtune {} ({}), {}.\n\n", kVersion, kGitDescribe, utc_date());
  if (a.interrupted) md += "**Interrupted**: the analyses below are incomplete.\n\n";
  md += gains_table(candidates);
  md += fmt::format(
      "Candidates: {}. Each runs on the same plants, `true = nominal × (1 + delta)`, with its own nominal model "
      "and gains (`candidates/<name>.toml`). Uncertainty: {}. Spec (acceptable): {}. Cost: the tuning cost "
      "(`[tuning.cost]`). ",
      fmt::join(a.labels, ", "), uncertainty_text(a, config), spec_text(config.robustness));
  if (a.ran.monte_carlo)
    md += fmt::format("Monte Carlo: {} draws, seed {} (draw i depends only on the seed and i; `samples.csv` holds "
                      "every draw and every metric).",
                      a.samples.size(), config.uncertainty.seed);
  if (!a.ran.all())
    md += fmt::format("{}Analyses run (`--analyses`): {}; the others were not run.", a.ran.monte_carlo ? " " : "",
                      fmt::join(rb::analysis_names(a.ran), ", "));
  md += "\n\n";
  // Headline table.
  md += fmt::format("## At a glance\n\n| | {} |\n|---|", fmt::join(a.labels, " | "));
  for (std::size_t c = 0; c < C; ++c) md += "---:|";
  md += "\n";
  std::vector<GlanceRow> rows = glance(a);
  if (a.ran.worst) {
    rows.push_back({"smallest spec margin found", "", {}});
    for (std::size_t c = 0; c < C; ++c) rows.back().values.push_back(fmt::format("{:+.3f}", a.worst_margin[c].outcome.margin));
  }
  for (const GlanceRow& r : rows) md += fmt::format("| {} | {} |\n", r.label, fmt::join(r.values, " | "));
  md += "\n";
  for (std::size_t c = 0; c < C; ++c)
    if (!a.nominal_message[c].empty())
      md += fmt::format("**The nominal run of {} {}**: {}.\n\n", a.labels[c], to_string(a.nominal[c].status), a.nominal_message[c]);
  if (C > 1 && a.ran.monte_carlo) {
    bool diverged = false;
    for (std::size_t c = 0; c < C; ++c) diverged = diverged || a.divergence_rate[c] > 0;
    md += fmt::format("Pairwise win rate (fraction of draws where the row's cost is lower than the column's{}):\n\n| |",
                      diverged ? "; a draw on which both diverged counts for neither" : "");
    for (const std::string& l : a.labels) md += " " + l + " |";
    md += "\n|---|";
    for (std::size_t c = 0; c < C; ++c) md += "---:|";
    md += "\n";
    for (std::size_t x = 0; x < C; ++x) {
      md += "| " + a.labels[x] + " |";
      for (std::size_t y = 0; y < C; ++y) md += x == y ? " |" : " " + percent(a.win_rate[x][y]) + " |";
      md += "\n";
    }
    md += "\n";
  }
  auto figure = [&](const char* alt, const char* file) {
    return plotted ? fmt::format("![{}]({}{})\n\n", alt, prefix, file) : std::string();
  };
  // Monte Carlo statistics.
  if (a.ran.monte_carlo) {
  md += "## Monte Carlo: metric distributions\n\nMedian [5 %, 95 %] over the draws that did not diverge.\n\n| metric | unit |";
  for (const std::string& l : a.labels) md += " " + l + " |";
  md += "\n|---|---|";
  for (std::size_t c = 0; c < C; ++c) md += "---:|";
  md += "\n";
  for (std::size_t m = 0; m < kMetricInfo.size(); ++m) {
    md += fmt::format("| `{}` | {} |", kMetricInfo[m].name, kMetricInfo[m].unit);
    for (std::size_t c = 0; c < C; ++c) {
      const rb::Summary& s = a.metric_summary[c][m];
      md += s.count > 0 ? fmt::format(" {:.4g} [{:.4g}, {:.4g}] |", s.p50, s.p5, s.p95) : std::string(" - |");
    }
    md += "\n";
  }
  md += "\n";
  if (a.any_draw_finished()) md += figure("distributions", "distributions.svg") + figure("envelope", "envelope.svg");
  else md += "Every draw of every candidate diverged: there is no distribution or envelope to draw.\n\n";
  }
  // Sweeps and tornado.
  if (a.ran.sweeps)
  md += "## One parameter at a time\n\nEach parameter across its box, the others nominal: the cost relative to the "
        "nominal plant's, and the spec margin, at the two ends.\n\n" + figure("tornado cost", "tornado_cost.svg") +
        figure("tornado margin", "tornado_margin.svg") + figure("sweeps", "sweeps.svg");
  if (a.ran.margins) {
  md += "## Margins\n\nFor each parameter, the largest error either way for which the spec holds, the others nominal "
        "(a grid, then bisection to 0.1 % of the limit ±" + fmt::format("{:g}", 100 * config.robustness.margin_limit) +
        " %; \"beyond\": it still holds there).\n\n| parameter |";
  for (const std::string& l : a.labels) md += " " + l + " low | " + l + " high |";
  md += "\n|---|";
  for (std::size_t c = 0; c < C; ++c) md += "---:|---:|";
  md += "\n";
  for (std::size_t j = 0; j < a.varied.size(); ++j) {
    md += fmt::format("| `{}` |", pname(a.varied[j]));
    for (std::size_t c = 0; c < C; ++c) md += fmt::format(" {} | {} |", fmt_margin(a.margins[c][j], false), fmt_margin(a.margins[c][j], true));
    md += "\n";
  }
  md += "\n";
  }
  // Worst case.
  if (a.ran.worst) {
  md += "## Worst case\n\nNLopt DIRECT-L over the box, then BOBYQA from the worse of its best point and the worst "
        "Monte Carlo draw (so the worst case is never better than a draw).\n\n| parameter |";
  for (const std::string& l : a.labels) md += " " + l + " (max cost) | " + l + " (min margin) |";
  md += "\n|---|";
  for (std::size_t c = 0; c < C; ++c) md += "---:|---:|";
  md += "\n";
  for (std::size_t j = 0; j < a.varied.size(); ++j) {
    md += fmt::format("| `{}` |", pname(a.varied[j]));
    for (std::size_t c = 0; c < C; ++c)
      md += fmt::format(" {:+.1f} % | {:+.1f} % |", 100 * a.worst_cost[c].deltas[a.varied[j]], 100 * a.worst_margin[c].deltas[a.varied[j]]);
    md += "\n";
  }
  md += "| **cost** |";
  for (std::size_t c = 0; c < C; ++c) md += fmt::format(" {:.4g} | {:.4g} |", a.worst_cost[c].outcome.cost, a.worst_margin[c].outcome.cost);
  md += "\n| **spec margin** |";
  for (std::size_t c = 0; c < C; ++c) md += fmt::format(" {:+.3f} | {:+.3f} |", a.worst_cost[c].outcome.margin, a.worst_margin[c].outcome.margin);
  md += "\n\n" + figure("worst case", "worst_case.svg") + "Replay a worst case:\n\n";
  for (std::size_t c = 0; c < C; ++c) md += "- `" + replay_command(shown_dir, candidates[c], a.worst_cost[c].deltas) + "`\n";
  }
  if (a.ran.monte_carlo)
  md += "\nReplay Monte Carlo draw i: the same command with `plant.<p> = nominal.<p> × (1 + d_<p>)` from row i of "
        "`samples.csv`" +
        std::string(a.joints > 1 ? " (an arm's link k >= 2: `J1 = m1 l1² + (J1 - m1 l1²)(1 + d_J1_k)` with the perturbed "
                                   "`m1`, `l1` on the nominal's central inertia)" : "") + ".\n";
  if (!plotted)
    md += a.interrupted ? "\n(Interrupted: the figures were not drawn; `gnuplot figures.gp` in this folder draws them.)\n"
                        : "\n(gnuplot was not available: run `gnuplot figures.gp` in this folder to draw the figures.)\n";
  out.markdown = md;
  folder.write(prefix + "report.md", md);
  // In report.html the figures are relative to its own folder.
  std::string local = md;
  if (!prefix.empty())
    for (std::size_t p = 0; (p = local.find("](" + prefix, p)) != std::string::npos;) local.erase(p + 2, prefix.size());
  const HtmlPage page = markdown_to_html(local, dir, title);
  folder.write(prefix + "report.html", page.html);
  out.missing_figures = page.missing;
  return out;
}

std::vector<robustness::Candidate> robustness_candidates(const Config& config, const std::string& controllers,
                                                         const std::vector<std::string>& gains_files) {
  std::vector<rb::Candidate> out;
  std::vector<GainsFile> gains;
  for (const std::string& f : gains_files) gains.push_back(read_gains_file(f));
  std::stringstream in(controllers);
  std::string name;
  while (std::getline(in, name, ',')) {
    if (name.empty()) continue;
    rb::Candidate c{name, config.scenario};
    c.scenario.controller = controller_kind(name, fmt::format("--controllers {}: ", controllers));
    int used = 0;
    for (std::size_t k = 0; k < gains.size(); ++k) {
      if (gains[k].controller != c.scenario.controller) continue;
      if (++used > 1) throw InputError(fmt::format("--gains: two files hold {} gains (one per controller)", name));
      report::check_joints(gains[k], c.scenario.joints, gains_files[k]);
      for (const auto& [g, v] : gains[k].gains)
        for (const GainInfo& info : gains_of(c.scenario.controller))
          if (info.name == g)
            for (int j = 0; j < c.scenario.joints; ++j) gain(c.scenario, info, j) = v[static_cast<std::size_t>(j)];
      c.label = name + "_tuned";
    }
    for (const rb::Candidate& other : out)
      if (other.label == c.label) throw InputError(fmt::format("--controllers {}: '{}' appears twice", controllers, name));
    validate(c.scenario);
    out.push_back(std::move(c));
  }
  for (const GainsFile& g : gains) {
    bool listed = false;
    for (const rb::Candidate& c : out) listed = listed || c.scenario.controller == g.controller;
    if (!listed)
      throw InputError(fmt::format("--gains: a file holds {} gains, but --controllers {} does not include {}",
                                   to_string(g.controller), controllers, to_string(g.controller)));
  }
  if (out.empty())
    throw InputError(fmt::format("--controllers: no controller given (a comma-separated list of {})",
                                 fmt::join(controller_names(), ", ")));
  return out;
}

namespace {

// A --candidate label names files (candidates/<label>.toml, worst/<label>.csv), CSV columns,
// gnuplot titles and markdown cells: the characters that none of them treats specially.
void check_label(const std::string& label, const std::string& argument) {
  const auto allowed = [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == ' ' || ch == '_' || ch == '-' || ch == '.' || ch == '+';
  };
  if (label.empty()) throw InputError(fmt::format("--candidate \"{}\": the label before '=' is empty", argument));
  if (!std::all_of(label.begin(), label.end(), allowed) || label.front() == ' ' || label.back() == ' ' || label.front() == '.')
    throw InputError(fmt::format("--candidate \"{}\": the label '{}' may hold letters, digits, spaces and _ - . + "
                                 "(not first a space or a dot, not last a space): it names the report's files",
                                 argument, label));
}

}  // namespace

std::vector<robustness::Candidate> robustness_candidates(const Config& config, const std::optional<std::string>& controllers,
                                                         const std::vector<std::string>& gains_files,
                                                         const std::vector<std::string>& labelled) {
  if (labelled.empty()) return robustness_candidates(config, controllers.value_or("pi,smc"), gains_files);
  if (!controllers && !gains_files.empty())
    throw InputError(fmt::format("--gains {}: with --candidate, --gains replaces the gains of a --controllers controller "
                                 "and needs --controllers; or give the file its own --candidate \"LABEL={}\"",
                                 gains_files.front(), gains_files.front()));
  std::vector<rb::Candidate> out;
  if (controllers) out = robustness_candidates(config, *controllers, gains_files);
  for (const std::string& arg : labelled) {
    const std::size_t eq = arg.find('=');
    if (eq == std::string::npos)
      throw InputError(fmt::format("--candidate \"{}\": expected LABEL=PATH (a label, '=', a gains.json from fjtune tune)", arg));
    const std::string label = arg.substr(0, eq), path = arg.substr(eq + 1);
    check_label(label, arg);
    if (path.empty()) throw InputError(fmt::format("--candidate \"{}\": no gains file after '='", arg));
    if (!std::filesystem::is_regular_file(path))
      throw InputError(fmt::format("--candidate \"{}\": {}: no such file (a gains.json from fjtune tune)", arg, path));
    for (const rb::Candidate& other : out)
      if (other.label == label)
        throw InputError(fmt::format("--candidate \"{}\": the label '{}' is used twice (each candidate needs its own)", arg, label));
    GainsFile g;
    try {
      g = read_gains_file(path);
      report::check_joints(g, config.scenario.joints, path);
    } catch (const InputError& e) {
      throw InputError(fmt::format("--candidate \"{}\": {}", arg, e.what()));
    }
    rb::Candidate c{label, config.scenario};
    c.scenario.controller = g.controller;
    for (const auto& [name, v] : g.gains)
      for (const GainInfo& info : gains_of(g.controller))
        if (info.name == name)
          for (int j = 0; j < c.scenario.joints; ++j) gain(c.scenario, info, j) = v[static_cast<std::size_t>(j)];
    validate(c.scenario);
    out.push_back(std::move(c));
  }
  return out;
}

std::string robustness_glance_table(const rb::Analysis& a) {
  std::string out = fmt::format("{:<28}", "");
  for (const std::string& l : a.labels) out += fmt::format("  {:>20}", l);
  out += "\n";
  for (const GlanceRow& r : glance(a)) {
    out += fmt::format("{:<28}", r.short_label);
    for (const std::string& v : r.values) out += fmt::format("  {:>20}", v);
    out += "\n";
  }
  for (std::size_t c = 0; c < a.nominal_message.size(); ++c)
    if (!a.nominal_message[c].empty())
      out += fmt::format("note: the nominal run of {} {}: {}\n", a.labels[c], to_string(a.nominal[c].status), a.nominal_message[c]);
  return out;
}

}  // namespace fjtune::report
