// What fjtune identify writes and prints (see fjtune/report/identify.hpp).
#include "fjtune/report/identify.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numeric>

#include "fjtune/report/output.hpp"
#include "fjtune/report/results.hpp"

namespace fjtune::report {
namespace {

using nlohmann::ordered_json;
namespace id = identification;

// The true values joint by joint (--truth), or none: empty.
Truth truth_of(const std::optional<PlantParams<double>>& truth) { return truth ? Truth{*truth} : Truth{}; }

// Whether joint j's Kt follows its KE; parameter `index` of `parameters` shown (an arm's last
// link length and a single joint's reach no further joint: not shown).
bool tied_kt(const id::IdentifyResult& r, std::size_t j = 0) {
  return !r.parameters[j * kParamInfo.size() + param_with(kTiedToKE)].free;
}
bool shown(const id::IdentifyResult& r, std::size_t index) {
  return !kParamInfo[index % kParamInfo.size()].has(kArmOnly) || index / kParamInfo.size() + 1 < static_cast<std::size_t>(r.joints);
}
double true_value(const Truth& truth, std::size_t index) {
  return truth[index / kParamInfo.size()].*kParamInfo[index % kParamInfo.size()].member;
}

ordered_json columns_json(const std::vector<id::ColumnSource>& columns) {
  ordered_json out = ordered_json::object();
  for (const id::ColumnSource& c : columns)
    out[c.name] = {{"column", c.column}, {"unit", c.unit.empty() ? ordered_json(nullptr) : ordered_json(c.unit)},
                   {"factor", c.factor}};
  return out;
}

ordered_json validation_json(const std::vector<id::Validation>& validations) {
  ordered_json out = ordered_json::array();
  for (const id::Validation& v : validations) {
    ordered_json channels = ordered_json::object();
    for (const id::ValidationChannel& c : v.channels)
      channels[c.name] = {{"rms", json_number(c.rms)}, {"nrmse", json_number(c.nrmse)}, {"fit_percent", json_number(c.fit_percent)}};
    out.push_back({{"file", v.source}, {"samples", v.samples}, {"Ts", v.Ts}, {"t0", v.t0},
                   {"method", "open loop from the first sample, driven by the log's V; the start state and encoder "
                              "offsets estimated on the first segment with the parameters held"},
                   {"finite", v.finite}, {"channels", channels}});
  }
  return out;
}


// The identified set as a [nominal] section that every command reads with --config, and the
// same values as [plant], so that tune and simulate design on the identified model.
std::string nominal_toml(const id::IdentifyResult& r, const std::vector<std::string>& header) {
  std::string out;
  for (const std::string& h : header)
    if (h.rfind("Replay", 0) != 0) out += "# " + h + "\n";  // this file is not a full config
  out += "# The identified parameters as the controllers' nominal model, for fjtune tune|simulate|robustness --config.\n"
         "# [plant] repeats them so that tune and simulate design on the identified model; to assess the\n"
         "# design against another true plant, override plant.* with --set. Fixed parameters keep the\n"
         "# value the identification started from.\n";
  if (r.interrupted)
    out += "# INTERRUPTED: the fit stopped early; the values below are where it stopped, without standard errors.\n";
  else if (!r.standard_errors_honest)
    out += "# NOT ADEQUATE: the model does not explain the log (identified.json: \"adequate\": false); the +- standard\n"
           "# errors below assume it does and are not honest.\n";
  const std::size_t n = static_cast<std::size_t>(r.joints);
  for (const char* section : {"nominal", "plant"}) {
    out += fmt::format("\n[{}]\n", section);
    if (n > 1 && section == std::string("plant")) {  // an arm: its size and gear ratios (known exactly)
      out += fmt::format("joints = {}\n", n);
      std::vector<double> N;
      for (std::size_t j = 0; j < n; ++j) N.push_back(r.parameters[j * kParamInfo.size() + param_with(kShared)].value);
      out += fmt::format("N = [{}]  # shared with the nominal model, never identified\n", fmt::join(N, ", "));
    }
    for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
      if (kParamInfo[i].has(kShared) || (kParamInfo[i].has(kArmOnly) && n == 1)) continue;  // N: set under [plant] only, never identified
      std::vector<std::string> values, hows;
      for (std::size_t j = 0; j < n; ++j) {
        const id::ParameterEstimate& e = r.parameters[j * kParamInfo.size() + i];
        values.push_back(fmt::format("{}", e.value));
        hows.push_back(!e.free ? (kParamInfo[i].has(kTiedToKE) && tied_kt(r, j) ? "= KE" : "fixed")
                       : std::isfinite(e.std_error) ? fmt::format("+- {:.3g}", e.std_error)
                                                    : "NOT DETERMINED by the data");
      }
      if (n == 1)
        out += fmt::format("{} = {}  # {}, {}\n", kParamInfo[i].name, values[0], kParamInfo[i].unit, hows[0]);
      else
        out += fmt::format("{} = [{}]  # {}, {}\n", kParamInfo[i].name, fmt::join(values, ", "), kParamInfo[i].unit,
                           fmt::join(hows, " / "));
    }
  }
  if (r.current_sensor.fitted) {  // the rig's current sensor as identified (docs/model.md section 9)
    const id::CurrentSensorEstimate& c = r.current_sensor;
    const auto how = [](bool free, double se) {
      return !free ? std::string("fixed") : std::isfinite(se) ? fmt::format("+- {:.3g}", se) : std::string("NOT DETERMINED by the data");
    };
    out += "\n[sensors]\n";
    out += fmt::format("current_gain = {}  # 1, {}\n", c.gain, how(c.gain_free, c.gain_std_error));
    out += fmt::format("current_offset = {}  # A, {}\n", c.offset, how(c.offset_free, c.offset_std_error));
    out += fmt::format("current_delay = {}  # samples, {}\n", c.delay, c.delay_searched ? "found by search" : "given");
  }
  return out;
}

// The log sample of each of the model's samples (the fitted windows, in order).
std::vector<std::size_t> fitted_samples(const id::ExperimentLog& log, const id::IdentifyResult& r) {
  std::vector<std::size_t> out;
  if (r.logs.empty()) {
    for (std::size_t k = 0; k < log.size(); ++k) out.push_back(k);
    return out;
  }
  const id::IdentifyResult::FittedLog& f = r.logs.front();
  for (std::size_t w = 0; w < f.window_begin.size(); ++w)
    for (long k = f.window_begin[w]; k < f.window_begin[w] + f.window_count[w]; ++k) out.push_back(static_cast<std::size_t>(k));
  return out;
}

std::string fit_csv(const id::ExperimentLog& log, const id::IdentifyResult& r) {
  const std::vector<std::size_t> sample = fitted_samples(log, r);
  if (log.joints > 1) {  // an arm: each joint's columns suffixed _1 .. _n, joint by joint
    const std::size_t n = static_cast<std::size_t>(log.joints);
    std::string out = "t";
    for (std::size_t j = 1; j <= n; ++j) {
      out += fmt::format(",V_{0},I_{0},I_model_{0},Omega_{0},Omega_model_{0},theta_{0},theta_model_{0}", j);
      if (log.has_q()) out += fmt::format(",q_{0},q_model_{0}", j);
    }
    out += '\n';
    auto it = std::back_inserter(out);
    for (std::size_t k = 0; k * n < r.I_sim.size(); ++k) {
      fmt::format_to(it, "{}", log.t0 + sample[k] * log.Ts);
      for (std::size_t at = k * n, in = sample[k] * n; at < k * n + n; ++at, ++in) {
        fmt::format_to(it, ",{},{},{},{},{},{},{}", log.V[in], log.I[in], r.I_sim[at], log.Omega[in], r.Omega_sim[at],
                       log.theta[in], r.theta_sim[at]);
        if (log.has_q()) fmt::format_to(it, ",{},{}", log.q[in], r.q_sim[at]);
      }
      out += '\n';
    }
    return out;
  }
  std::string out = log.has_q() ? "t,V,I,I_model,Omega,Omega_model,theta,theta_model,q,q_model\n"
                                : "t,V,I,I_model,Omega,Omega_model,theta,theta_model\n";
  auto it = std::back_inserter(out);
  for (std::size_t k = 0; k < r.I_sim.size(); ++k) {
    const std::size_t in = sample[k];
    fmt::format_to(it, "{},{},{},{},{},{},{},{}", log.t0 + in * log.Ts, log.V[in], log.I[in], r.I_sim[k], log.Omega[in],
                   r.Omega_sim[k], log.theta[in], r.theta_sim[k]);
    if (log.has_q()) fmt::format_to(it, ",{},{}", log.q[in], r.q_sim[k]);
    out += '\n';
  }
  return out;
}

std::string figures_script(bool has_q, std::size_t samples, int joints = 1) {
  // At most ~4000 points a curve: the figures stay small enough to commit and to open.
  const std::size_t every = std::max<std::size_t>(1, samples / 4000);
  const int panels = (has_q ? 4 : 3) * joints;
  std::string s = "# Regenerate the figures with: gnuplot fit.gp (in this folder)\n" +
                  gnuplot_terminal(1000, 230 * panels) +
                  "set key tmargin right horizontal\nset xlabel 't [s]'\n";  // the key above each panel, off the data
  struct Ch { const char* name; const char* label; int measured; };
  std::vector<Ch> ch{{"I", "I [A]", 3}, {"Omega", "Omega [rad/s]", 5}, {"theta", "theta [rad]", 7}};
  if (has_q) ch.push_back({"q", "q [rad]", 9});
  std::vector<std::string> arm_names;  // an arm: each joint's channels, labels suffixed (fit_csv's columns)
  if (joints > 1) {
    const int width = has_q ? 9 : 7;
    std::vector<Ch> all;
    arm_names.reserve(2 * ch.size() * static_cast<std::size_t>(joints));
    for (int j = 0; j < joints; ++j)
      for (const Ch& c : ch) {
        arm_names.push_back(fmt::format("{}_{}", c.name, j + 1));
        const char* name = arm_names.back().c_str();
        arm_names.push_back(fmt::format("{} joint {}", c.label, j + 1));
        all.push_back({name, arm_names.back().c_str(), c.measured + width * j});
      }
    ch = all;
  }
  s += fmt::format("set output 'fit.svg'\nset multiplot layout {},1 title 'Measured and identified model'\n", panels);
  for (const Ch& c : ch)
    s += fmt::format("set ylabel '{}'\nplot 'fit.csv' skip 1 every {} using 1:{} with lines lw 1 lc rgb '#999999' title 'measured', "
                     "'' skip 1 every {} using 1:{} with lines lw 1.5 lc rgb '#d62728' title 'model'\n",
                     c.label, every, c.measured, every, c.measured + 1);
  s += "unset multiplot\n";
  s += fmt::format("set output 'residuals.svg'\nset key off\nset multiplot layout {},1 title 'Residuals, model - measured'\n", panels);
  for (const Ch& c : ch)
    s += fmt::format("set ylabel '{}'\nplot 'fit.csv' skip 1 every {} using 1:(${}-${}) with lines lw 1 lc rgb '#1f77b4' title '{}'\n",
                     c.label, every, c.measured + 1, c.measured, c.name);
  s += "unset multiplot\n";
  return s;
}


// validation_K.csv: t, then each channel measured and model (an arm's suffixed _j), every sample.
std::string validation_csv(const id::Validation& v) {
  const std::size_t n = static_cast<std::size_t>(v.joints);
  std::string out = "t";
  for (const id::ValidationChannel& c : v.channels) out += fmt::format(",{0},{0}_model", c.name);
  out += '\n';
  auto it = std::back_inserter(out);
  const bool q = !v.q.empty();
  for (std::size_t k = 0; k < v.samples; ++k) {
    fmt::format_to(it, "{}", v.t0 + k * v.Ts);
    for (std::size_t at = k * n; at < k * n + n; ++at) {
      fmt::format_to(it, ",{},{},{},{},{},{}", v.I[at], v.I_sim[at], v.Omega[at], v.Omega_sim[at], v.theta[at], v.theta_sim[at]);
      if (q) fmt::format_to(it, ",{},{}", v.q[at], v.q_sim[at]);
    }
    out += '\n';
  }
  return out;
}

// validation.svg: each held-out log's channels, measured and model, the fit % in each title.
std::string validation_script(const std::vector<id::Validation>& validations) {
  std::size_t panels = 0;
  for (const id::Validation& v : validations) panels += v.channels.size();
  std::string s = "# Regenerate the figure with: gnuplot validation.gp (in this folder)\n" +
                  gnuplot_terminal(1000, static_cast<int>(230 * panels)) +
                  "set key tmargin right horizontal\nset xlabel 't [s]'\n";
  s += fmt::format("set output 'validation.svg'\nset multiplot layout {},1 title 'Validation on held-out logs: "
                   "measured and identified model, open loop'\n", panels);
  for (std::size_t k = 0; k < validations.size(); ++k) {
    const id::Validation& v = validations[k];
    const std::size_t every = std::max<std::size_t>(1, v.samples / 4000);
    const std::string file = fmt::format("validation_{}.csv", k + 1);
    for (std::size_t c = 0; c < v.channels.size(); ++c) {
      const id::ValidationChannel& ch = v.channels[c];
      std::string source = v.source;
      std::replace(source.begin(), source.end(), '\'', ' ');
      std::replace(source.begin(), source.end(), '_', '-');  // not a gnuplot subscript
      const std::string base = ch.name.substr(0, ch.name.find('_'));
      const char* unit = base == "I" ? "A" : base == "Omega" ? "rad/s" : "rad";
      s += fmt::format("set title '{}: {}, fit {:.1f} %' noenhanced\nset ylabel '{} [{}]' noenhanced\n"
                       "plot '{}' skip 1 every {} using 1:{} with lines lw 1 lc rgb '#999999' title 'measured', "
                       "'' skip 1 every {} using 1:{} with lines lw 1.5 lc rgb '#d62728' title 'model'\n",
                       source, ch.name, ch.fit_percent, ch.name, unit, file, every, 2 + 2 * c, every, 3 + 2 * c);
    }
  }
  s += "unset multiplot\n";
  return s;
}

}  // namespace

ordered_json identified_json(const id::ExperimentLog& log, const id::IdentifyOptions& options,
                             const id::IdentifyResult& r, const Truth& truth,
                             const ordered_json& provenance) {
  ordered_json params = ordered_json::object();
  for (std::size_t index = 0; index < r.parameters.size(); ++index) {
    const std::size_t i = index % kParamInfo.size();
    if (!shown(r, index)) continue;  // no effect
    const id::ParameterEstimate& e = r.parameters[index];
    const std::string name = id::parameter_name(index, r.joints);
    ordered_json p = {{"value", json_number(e.value)}, {"std_error", e.free && !e.determined ? ordered_json(nullptr) : json_number(e.std_error)},
                      {"initial", e.initial}, {"equation_error", json_number(e.equation_error)}, {"free", e.free},
                      {"determined", e.determined}, {"unit", std::string(kParamInfo[i].unit)}};
    if (kParamInfo[i].has(kTiedToKE) && tied_kt(r, index / kParamInfo.size()))
      p["tied_to"] = id::parameter_name(index - i + param_index("KE"), r.joints);
    if (!truth.empty()) p["true"] = true_value(truth, index);
    params[name] = p;
  }
  ordered_json names = ordered_json::array(), matrix = ordered_json::array();
  for (int i : r.free_index) names.push_back(id::parameter_name(static_cast<std::size_t>(i), r.joints));
  for (Eigen::Index a = 0; a < r.correlation.rows(); ++a) {
    ordered_json row = ordered_json::array();
    for (Eigen::Index b = 0; b < r.correlation.cols(); ++b) row.push_back(json_number(r.correlation(a, b)));
    matrix.push_back(row);
  }
  ordered_json fit = ordered_json::object();
  for (const id::ChannelFit& c : r.fit) {
    if (c.log != 0) continue;  // the other logs' are under "logs"
    const id::ChannelAdequacy& a = c.adequacy;
    ordered_json acf = ordered_json::array();
    for (double v : a.whiteness.autocorrelation) acf.push_back(json_number(v));
    fit[c.name] = {{"rms", c.rms}, {"nrmse", json_number(c.nrmse)}, {"noise_std", c.noise_std},
                   {"residual_autocorrelation", c.autocorrelation},
                   {"adequacy",
                    {{"adequate", r.interrupted ? ordered_json(nullptr) : ordered_json(a.adequate)},
                     {"noise_floor", json_number(a.noise_floor.value)},
                     {"noise_floor_method", a.noise_floor.method},
                     {"floor_ratio", json_number(a.floor_ratio)},
                     {"max_floor_ratio", r.adequacy_rule.max_floor_ratio},
                     {"unexplained_fraction", json_number(a.unexplained_fraction)},
                     {"whiteness", {{"test", "Ljung-Box"}, {"lags", a.whiteness.autocorrelation.size()},
                                    {"statistic", json_number(a.whiteness.ljung_box)},
                                    {"threshold", json_number(a.whiteness.threshold)},
                                    {"significance", r.adequacy_rule.significance}, {"white", a.whiteness.white},
                                    {"lag1_autocorrelation", json_number(acf.empty() ? 0.0 : a.whiteness.autocorrelation.front())},
                                    {"autocorrelation", acf}}}}}};
  }
  ordered_json free = ordered_json::array();
  for (int i : r.free_index) free.push_back(id::parameter_name(static_cast<std::size_t>(i), r.joints));
  bool all_tied = true;  // every joint's Kt follows its KE
  for (int j = 0; j < r.joints; ++j) all_tied = all_tied && tied_kt(r, static_cast<std::size_t>(j));
  ordered_json log_json = {{"file", log.source}, {"samples", log.size()}, {"Ts", log.Ts}, {"t0", log.t0}, {"has_q", log.has_q()}};
  if (!log.columns.empty()) log_json["columns"] = columns_json(log.columns);
  ordered_json offsets = {{"theta", r.theta_offset}, {"q", r.q_offset}};
  if (r.joints > 1) {  // an arm (docs/model.md section 8): its joints, offsets per joint, the fit's start
    log_json["joints"] = r.joints;
    offsets = ordered_json::object();
    for (int j = 0; j < r.joints; ++j) {
      offsets[fmt::format("theta_{}", j + 1)] = r.theta_offsets[static_cast<std::size_t>(j)];
      offsets[fmt::format("q_{}", j + 1)] = r.q_offsets[static_cast<std::size_t>(j)];
    }
  }
  ordered_json out = {
      {"log", log_json},
      {"options", {{"free", free}, {"Kt_equals_KE", all_tied}, {"segment_samples", options.segment_samples},
                   {"loss", id::to_string(options.loss)}, {"loss_scale", options.loss_scale},
                   {"max_iterations", options.max_iterations}, {"continuity_weight", options.continuity_weight},
                   {"encoder_offsets", options.encoder_offsets}, {"substeps", r.substeps}}},
      {"parameters", params},
      {"correlation", {{"names", names}, {"matrix", matrix}}},
      {"adequate", r.interrupted ? ordered_json(nullptr) : ordered_json(r.adequate)},
      {"standard_errors_honest", r.interrupted ? ordered_json(nullptr) : ordered_json(r.standard_errors_honest)},
      {"inadequacy", r.inadequacy},
      {"fit", fit},
      {"encoder_offsets", offsets},
      {"covariance", {{"method", r.covariance_method}, {"condition_number", json_number(r.condition_number)},
                      {"se_inflation_for_correlated_residuals", r.se_inflation}}},
      {"solver", {{"iterations", r.solver.iterations}, {"termination", r.solver.termination},
                  {"message", r.solver.message}, {"converged", r.solver.converged},
                  {"initial_cost", r.solver.initial_cost}, {"final_cost", r.solver.final_cost},
                  {"residuals", r.solver.residuals}, {"unknowns", r.solver.unknowns}, {"segments", r.solver.segments}}},
      {"warnings", r.warnings},
      {"provenance", provenance}};
  // Several logs (--log A --log B) or a long log fit on windows: every log, what of it was fit,
  // its encoder offsets and its channels' fit (the keys above are the first log's).
  if (r.logs.size() > 1 || (!r.logs.empty() && r.logs.front().windowed())) {
    out["options"]["max_samples"] = options.max_samples;
    out["options"]["windows"] = options.windows;
    ordered_json logs = ordered_json::array();
    for (std::size_t p = 0; p < r.logs.size(); ++p) {
      const id::IdentifyResult::FittedLog& f = r.logs[p];
      ordered_json windows = ordered_json::array();
      for (std::size_t w = 0; w < f.window_begin.size(); ++w)
        windows.push_back({{"first_sample", f.window_begin[w]}, {"samples", f.window_count[w]},
                           {"t_begin", f.t0 + static_cast<double>(f.window_begin[w]) * f.Ts}});
      ordered_json offs = ordered_json::object();
      for (std::size_t j = 0; j < f.theta_offsets.size(); ++j) {
        const std::string sfx = r.joints > 1 ? fmt::format("_{}", j + 1) : "";
        offs["theta" + sfx] = f.theta_offsets[j];
        offs["q" + sfx] = f.q_offsets[j];
      }
      ordered_json channels = ordered_json::object();
      for (const id::ChannelFit& c : r.fit)
        if (c.log == static_cast<int>(p))
          channels[c.name] = {{"rms", c.rms}, {"nrmse", json_number(c.nrmse)}, {"noise_std", c.noise_std},
                              {"adequate", r.interrupted ? ordered_json(nullptr) : ordered_json(c.adequacy.adequate)},
                              {"floor_ratio", json_number(c.adequacy.floor_ratio)},
                              {"ljung_box", json_number(c.adequacy.whiteness.ljung_box)}};
      logs.push_back({{"file", f.source}, {"samples", f.samples}, {"Ts", f.Ts}, {"t0", f.t0},
                      {"fitted_samples", std::accumulate(f.window_count.begin(), f.window_count.end(), 0L)},
                      {"windows", windows}, {"encoder_offsets", offs}, {"fit", channels}});
    }
    out["logs"] = logs;
  }
  if (!r.validation.empty()) out["validation"] = validation_json(r.validation);
  if (r.joints > 1) out["options"]["start"] = r.equation_error_start ? "equation error" : "nominal (the equation-error start is single-joint)";
  if (r.current_sensor.fitted) {  // docs/model.md section 9: I_m = gain I(t - delay Ts) + offset
    const id::CurrentSensorEstimate& c = r.current_sensor;
    out["current_sensor"] = {{"offset", c.offset}, {"offset_std_error", json_number(c.offset_std_error)}, {"offset_free", c.offset_free},
                             {"gain", c.gain}, {"gain_std_error", json_number(c.gain_std_error)}, {"gain_free", c.gain_free},
                             {"delay", c.delay}, {"delay_searched", c.delay_searched}, {"delay_costs", c.delay_costs}};
  }
  return out;
}

std::string validation_summary(const std::vector<id::Validation>& validations) {
  std::string out;
  for (const id::Validation& v : validations) {
    out += fmt::format("validation on {} ({} samples, open loop):", v.source, v.samples);
    for (const id::ValidationChannel& c : v.channels) out += fmt::format("  {} fit {:.1f} % (nrmse {:.3g})", c.name, c.fit_percent, c.nrmse);
    out += v.finite ? "\n" : "  (the model's signals left the finite numbers)\n";
  }
  return out;
}

std::string identification_table(const id::IdentifyResult& r, const Truth& truth, bool markdown) {
  const char* sep = markdown ? " | " : " ";
  std::string out = markdown ? "| " : "";
  out += fmt::format(fmt::runtime(markdown ? "{}{}{}{}{}{}{}{}{}{}{}" : "{:<5}{}{:>11}{}{:>11}{}{:>11}{}{:>12}{}{:>8}"), "param", sep,
                     "initial", sep, "eq. error", sep, "identified", sep, "std error", sep, "rel");
  if (!truth.empty()) out += fmt::format(fmt::runtime(markdown ? "{}{}{}{}{}{}" : "{}{:>11}{}{:>8}{}{:>6}"), sep, "true", sep, "error", sep, "/ s.e.");
  out += markdown ? " |\n" : "\n";
  if (markdown) out += !truth.empty() ? "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n" : "|---|---:|---:|---:|---:|---:|\n";
  for (std::size_t index = 0; index < r.parameters.size(); ++index) {
    const std::size_t i = index % kParamInfo.size();
    const id::ParameterEstimate& e = r.parameters[index];
    const bool tied = kParamInfo[i].has(kTiedToKE) && tied_kt(r, index / kParamInfo.size());
    const std::string name = id::parameter_name(index, r.joints);
    if (!e.free && !tied) continue;
    const char* mark = r.standard_errors_honest || r.interrupted ? "" : "*";  // not honest: the model does not explain the log
    const std::string se = tied ? "(= KE)" : std::isfinite(e.std_error) ? fmt::format("{:.4g}{}", e.std_error, mark) : "undetermined";
    const std::string rel = std::isfinite(e.std_error) ? fmt::format("{:.2g} %", 100 * e.std_error / e.value) : "";
    out += markdown ? "| " : "";
    out += fmt::format(fmt::runtime(markdown ? "`{}`{}{:.5g}{}{:.5g}{}{:.5g}{}{}{}{}" : "{:<5}{}{:>11.5g}{}{:>11.5g}{}{:>11.5g}{}{:>12}{}{:>8}"),
                       name, sep, e.initial, sep, e.equation_error, sep, e.value, sep, se, sep, rel);
    if (!truth.empty()) {
      const double t = true_value(truth, index);
      const double err = e.value - t;
      const std::string z = std::isfinite(e.std_error) && e.std_error > 0 ? fmt::format("{:.1f}", err / e.std_error) : "";
      out += fmt::format(fmt::runtime(markdown ? "{}{:.5g}{}{:.2f} %{}{}" : "{}{:>11.5g}{}{:>6.2f} %{}{:>6}"), sep, t, sep, 100 * err / t, sep, z);
    }
    out += markdown ? " |\n" : "\n";
  }
  if (!r.standard_errors_honest && !r.interrupted)
    out += markdown ? "\n\\* not honest: the model does not explain the log (`adequate: false`); they assume it does.\n"
                    : "* not honest: the model does not explain the log (adequate: false); they assume it does\n";
  return out;
}

std::string identification_table(const id::IdentifyResult& r, const std::optional<PlantParams<double>>& truth, bool markdown) {
  return identification_table(r, truth_of(truth), markdown);
}

bool write_identify_outputs(const OutputFolder& folder, const std::string& subdir, const id::ExperimentLog& log,
                            const id::IdentifyOptions& options, const id::IdentifyResult& r, const Truth& truth,
                            const Config& config, const nlohmann::ordered_json& provenance,
                            const std::vector<std::string>& header, bool interrupted) {
  const std::string prefix = subdir.empty() ? "" : subdir + "/";
  ordered_json json = identified_json(log, options, r, truth, provenance);
  if (interrupted) json["interrupted"] = true;
  folder.write(prefix + "identified.json", json.dump(2) + "\n");
  folder.write(prefix + "nominal.toml", nominal_toml(r, header));
  folder.write(prefix + "config.toml", to_toml(config, header));
  folder.write(prefix + "fit.csv", fit_csv(log, r));
  if (interrupted) {  // the figures of a cut-short fit are not drawn (fit.gp still is written)
    folder.write(prefix + "fit.gp", figures_script(log.has_q(), log.size(), log.joints));
    return false;
  }
  for (std::size_t k = 0; k < r.validation.size(); ++k)
    folder.write(fmt::format("{}validation_{}.csv", prefix, k + 1), validation_csv(r.validation[k]));
  bool drawn = run_gnuplot(folder.staged(prefix + "fit.gp").parent_path(), "fit.gp",
                           figures_script(log.has_q(), log.size(), log.joints));
  if (!r.validation.empty())
    drawn = run_gnuplot(folder.staged(prefix + "fit.gp").parent_path(), "validation.gp", validation_script(r.validation)) && drawn;
  return drawn;
}

bool write_identify_outputs(const OutputFolder& folder, const std::string& subdir, const id::ExperimentLog& log,
                            const id::IdentifyOptions& options, const id::IdentifyResult& r,
                            const std::optional<PlantParams<double>>& truth, const Config& config,
                            const nlohmann::ordered_json& provenance, const std::vector<std::string>& header,
                            bool interrupted) {
  return write_identify_outputs(folder, subdir, log, options, r, truth_of(truth), config, provenance, header, interrupted);
}

std::string identification_summary(const id::IdentifyResult& r) {
  std::string out;
  for (const id::ChannelFit& c : r.fit) {
    const id::ChannelAdequacy& a = c.adequacy;
    out += fmt::format("fit {:<6} rms {:.4g}  nrmse {:.4g}  noise {:.3g}  floor {:.3g} (rms x{:.2f})  Ljung-Box {:.3g} {} {:.3g}{}\n",
                       c.log_label.empty() ? c.name : fmt::format("{} of {}", c.name, c.log_label), c.rms, c.nrmse, c.noise_std, a.noise_floor.value, a.floor_ratio, a.whiteness.ljung_box,
                       a.whiteness.white ? "<=" : ">", a.whiteness.threshold, a.adequate || r.interrupted ? "" : "  NOT EXPLAINED");
  }
  if (r.current_sensor.fitted) {
    const id::CurrentSensorEstimate& c = r.current_sensor;
    const auto term = [](double v, bool free, double se, const char* unit) {
      return free ? fmt::format("{:.5g} +- {:.2g}{}", v, se, unit) : fmt::format("{:.5g}{} (fixed)", v, unit);
    };
    std::string delay = fmt::format("{} samples", c.delay);
    if (c.delay_searched) {
      std::vector<std::string> costs;
      for (double v : c.delay_costs) costs.push_back(fmt::format("{:.4g}", v));
      delay += fmt::format(" (searched 0..{}: costs {})", c.delay_costs.size() - 1, fmt::join(costs, ", "));
    }
    out += fmt::format("current sensor: offset {}, gain {}, delay {}\n", term(c.offset, c.offset_free, c.offset_std_error, " A"),
                       term(c.gain, c.gain_free, c.gain_std_error, ""), delay);
  }
  if (r.interrupted) {
    out += fmt::format("model: not assessed: the fit was interrupted after {} iterations; the values are where it stopped, "
                       "without standard errors\n",
                       r.solver.iterations);
  } else if (r.adequate) {
    out += fmt::format("model: adequate (no channel has residuals both above {:g} x its noise floor and not white)\n",
                       r.adequacy_rule.max_floor_ratio);
  } else {
    out += "model: NOT ADEQUATE: the model does not explain the log, and the standard errors are not honest\n";
    for (const std::string& line : r.inadequacy) out += fmt::format("  {}\n", line);
  }
  out += fmt::format("solver: {} after {} iterations, {:.2f} s; covariance: {}\n", r.solver.termination, r.solver.iterations,
                     r.solver.time_s, r.covariance_method);
  for (const std::string& w : r.warnings) out += fmt::format("warning: {}\n", w);
  return out;
}

}  // namespace fjtune::report
