// The Python module `fjtune`: the commands as functions that return their numbers
// (dicts, and the trajectory as NumPy arrays) instead of writing folders. They read the
// configuration exactly as the command line does (defaults, then `config`, then `set`), call
// the same library functions, and release the GIL while they run.
//
//   import fjtune
//   r = fjtune.simulate(controller="pi", set={"plant.K": 40})
//   r.status, r.metrics["itae_theta"], r.trajectory["q"]
#include <fmt/format.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <signal.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "fjtune/analysis.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/analysis.hpp"
#include "fjtune/report/identify.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/report/robustness.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/tuning/tuner.hpp"
#include "fjtune/version.hpp"

namespace py = pybind11;
using nlohmann::ordered_json;

namespace fjtune::python {
namespace {

// A JSON value as the Python object json.loads would give.
py::object to_python(const ordered_json& j) {
  switch (j.type()) {
    case ordered_json::value_t::null: return py::none();
    case ordered_json::value_t::boolean: return py::bool_(j.get<bool>());
    case ordered_json::value_t::number_integer: return py::int_(j.get<long long>());
    case ordered_json::value_t::number_unsigned: return py::int_(j.get<unsigned long long>());
    case ordered_json::value_t::number_float: return py::float_(j.get<double>());
    case ordered_json::value_t::string: return py::str(j.get<std::string>());
    case ordered_json::value_t::array: {
      py::list l;
      for (const ordered_json& e : j) l.append(to_python(e));
      return l;
    }
    default: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = to_python(v);
      return d;
    }
  }
}

// Ctrl-C during a long call (tune, identify, robustness). The call runs on the calling thread with
// the GIL released, so Python's own SIGINT handler cannot run until it returns; for its duration
// (when called from the main thread, which Python's signals belong to) a C handler takes SIGINT
// and sets the library's stop flag, which those calls poll: the call ends within about a second
// with what finished, the previous handler is restored, and the caller raises KeyboardInterrupt
// with that partial result (raise_with).
std::atomic<std::atomic<bool>*> g_stop_flag{nullptr};  // lock-free: read in the handler
std::thread::id g_main_thread;

extern "C" void on_interrupt(int) {
  if (std::atomic<bool>* stop = g_stop_flag.load()) stop->store(true);
}

template <class F>
auto interruptible(F&& work, bool& interrupted) {
  std::atomic<bool> stop{false};
  const bool main_thread = std::this_thread::get_id() == g_main_thread && g_stop_flag.load() == nullptr;
  struct sigaction previous {};
  if (main_thread) {
    struct sigaction take {};
    take.sa_handler = on_interrupt;
    sigemptyset(&take.sa_mask);
    g_stop_flag = &stop;
    sigaction(SIGINT, &take, &previous);
  }
  struct Restore {
    bool active;
    struct sigaction* previous;
    ~Restore() {
      if (!active) return;
      sigaction(SIGINT, previous, nullptr);
      g_stop_flag = nullptr;
    }
  } restore{main_thread, &previous};
  const py::gil_scoped_release unlocked;
  auto result = work(static_cast<const std::atomic<bool>&>(stop));
  interrupted = stop.load();
  return result;
}

// The result, or (interrupted) KeyboardInterrupt carrying it as its `result` attribute.
py::object raise_with(bool interrupted, py::object result) {
  if (!interrupted) return result;
  py::object error = py::module_::import("builtins").attr("KeyboardInterrupt")("interrupted: e.result holds what finished");
  py::setattr(error, "result", result);
  PyErr_SetObject(PyExc_KeyboardInterrupt, error.ptr());
  throw py::error_already_set();
}

// A Python value as the TOML text of `--set KEY=VALUE`: numbers exact to the bit, booleans,
// lists as arrays; a string is taken as TOML already (as on the command line: pi, "pi", [1, 2]).
std::string toml_value(const py::handle& v, const std::string& key) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v).cast<std::string>();
  if (py::isinstance<py::float_>(v)) return fmt::format("{}", v.cast<double>());
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string out = "[";
    for (const py::handle& e : v) out += (out.size() > 1 ? ", " : "") + toml_value(e, key);
    return out + "]";
  }
  throw InputError(fmt::format("set[\"{}\"]: expected a number, a boolean, a string or a list, got {}", key,
                               py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>()));
}

std::vector<std::string> set_list(const std::optional<py::dict>& set) {
  std::vector<std::string> sets;
  if (!set) return sets;
  for (const auto& [k, v] : *set) {
    const std::string key = py::str(k).cast<std::string>();
    sets.push_back(key + "=" + toml_value(v, key));
  }
  return sets;
}

ordered_json metrics_object(const Metrics& m) {
  ordered_json j = ordered_json::object();
  for (const MetricInfo& info : kMetricInfo) j[std::string(info.name)] = report::json_number(m.*info.member);
  return j;
}

// The result of simulate(): status, message, t_stop, samples, metrics, trajectory.
struct Simulation {
  std::string controller, status, message;
  double t_stop = 0.0;
  long samples = 0;
  py::dict metrics;     // name -> value (metrics.json's "metrics"; None where not finite)
  py::dict trajectory;  // column -> numpy array (trajectory.csv's columns, and the measured ones)
  py::object drive = py::none();  // the three-phase drive's metrics (metrics.json's "drive"), or None
};

// The trajectory columns, as trajectory.csv names them, then what the sensors measured.
py::dict trajectory_arrays(const SimResult& r) {
  struct Column {
    const char* name;
    double LogRow::*member;
  };
  static constexpr Column columns[] = {
      {"t", &LogRow::t},         {"q_ref", &LogRow::q_ref},         {"q", &LogRow::q},
      {"w", &LogRow::w},         {"theta_ref", &LogRow::theta_ref}, {"theta", &LogRow::theta},
      {"Omega_ref", &LogRow::Omega_ref}, {"Omega", &LogRow::Omega}, {"I_ref", &LogRow::I_ref},
      {"I", &LogRow::I},         {"V", &LogRow::V},                 {"T_ref", &LogRow::T_ref},
      {"q_m", &LogRow::q_m},             {"theta_m", &LogRow::theta_m},
      {"Omega_m", &LogRow::Omega_m}, {"I_m", &LogRow::I_m}};
  // An arm's columns carry the joint's suffix (q_1, q_2, …), as its trajectory.csv does.
  py::dict d;
  const std::size_t joints = static_cast<std::size_t>(r.joints);
  const auto n = static_cast<py::ssize_t>(r.log.size() / joints);
  auto name = [&](std::string_view base, std::size_t j) {
    return joints == 1 || base == "t" ? std::string(base) : fmt::format("{}_{}", base, j + 1);
  };
  auto column = [&](const std::string& key, std::size_t j, auto&& value) {
    py::array_t<double> a(n);
    double* out = a.mutable_data();
    for (py::ssize_t k = 0; k < n; ++k) out[k] = value(r.log[static_cast<std::size_t>(k) * joints + j]);
    d[key.c_str()] = a;
  };
  for (const Column& c : columns)
    for (std::size_t j = 0; j < (std::string_view(c.name) == "t" ? 1 : joints); ++j)
      column(name(c.name, j), j, [&](const LogRow& row) { return row.*c.member; });
  for (std::size_t ch = 0; ch < r.channels.size(); ++ch)  // the controller's own channels, e.g. S
    for (std::size_t j = 0; j < joints; ++j)
      column(name(r.channels[ch].name, j), j, [&](const LogRow& row) { return row.channels[ch]; });
  if (r.phase_log.size() == r.log.size() && !r.phase_log.empty()) {  // the three-phase drive's columns
    struct Phase {
      const char* name;
      double (*get)(const PhaseSample&);
    };
    static constexpr Phase phases[] = {{"ia", [](const PhaseSample& p) { return p.ia; }},
                                       {"ib", [](const PhaseSample& p) { return p.ib; }},
                                       {"ic", [](const PhaseSample& p) { return p.ic; }},
                                       {"Te", [](const PhaseSample& p) { return p.Te; }},
                                       {"sector", [](const PhaseSample& p) { return static_cast<double>(p.sector); }}};
    for (const Phase& ph : phases) {
      py::array_t<double> a(n);
      double* out = a.mutable_data();
      for (py::ssize_t k = 0; k < n; ++k) out[k] = ph.get(r.phase_log[static_cast<std::size_t>(k)]);
      d[ph.name] = a;
    }
  }
  return d;
}

// A file argument checked as the fjtune command checks it (CLI11's ExistingFile), in its words:
// a folder (or a missing path) given as `config` would otherwise read as an empty file, the defaults.
const std::optional<std::string>& existing_file(const char* argument, const std::optional<std::string>& path) {
  if (!path) return path;
  std::error_code ec;
  if (!std::filesystem::exists(*path, ec))
    throw InputError(fmt::format("{}: File does not exist: {}", argument, *path));
  if (std::filesystem::is_directory(*path, ec))
    throw InputError(fmt::format("{}: File is actually a directory: {}", argument, *path));
  return path;
}

Simulation simulate(const std::optional<std::string>& config, const std::optional<std::string>& controller,
                    const std::optional<py::dict>& set, const std::optional<std::string>& gains, long log_every,
                    bool experiment) {
  if (log_every < 1) throw InputError(fmt::format("log_every must be >= 1, got {}", log_every));
  existing_file("gains", gains);
  const Scenario sc = load_scenario(existing_file("config", config), cli::controller_sets(controller, gains, set_list(set)));
  SimResult r;
  {
    const py::gil_scoped_release unlocked;
    r = fjtune::simulate(sc, {log_every, experiment});
  }
  const ordered_json j = report::metrics_json(sc, r);
  Simulation s{j["controller"].get<std::string>(), j["status"].get<std::string>(), j["message"].get<std::string>(),
               r.t_stop, r.samples, {}, {}};
  s.metrics = py::dict(to_python(j["metrics"]));
  s.trajectory = trajectory_arrays(r);
  if (j.contains("drive")) s.drive = to_python(j["drive"]);
  return s;
}

// A sampled state space as python-control's ss(A, B, C, D, dt) takes it: NumPy arrays and dt.
py::dict state_space(const analysis::StateSpace& s, double Ts) {
  py::dict d;
  d["A"] = s.A, d["B"] = s.B, d["C"] = s.C, d["D"] = s.D, d["dt"] = Ts;
  return d;
}

// margins.json's numbers (fjtune analyze), and the linear model: the loop L(z) = -C(z) P(z) broken
// at the torque command, the plant P and the controller's linear part C, each as a state space.
py::object analyze(const std::optional<std::string>& config, const std::optional<std::string>& controller,
                   const std::optional<py::dict>& set, const std::optional<std::string>& gains,
                   std::optional<double> at) {
  existing_file("gains", gains);
  const Scenario sc = load_scenario(existing_file("config", config), cli::controller_sets(controller, gains, set_list(set)));
  analysis::AnalysisOptions options;
  if (at) {
    if (!std::isfinite(*at)) throw InputError(fmt::format("at: expected the link angle of the hold in rad, a finite number, got {}", *at));
    options.q_hold = *at;
  }
  analysis::LoopAnalysis a;
  {
    const py::gil_scoped_release unlocked;
    a = analysis::analyze_loop(sc, options);
  }
  if (!a.available) throw InputError("controller " + to_string(sc.controller) + ": " + a.why_not);
  py::dict d = to_python(report::margins_json(a));
  d["controller"] = to_string(sc.controller);
  d["loop"] = state_space(a.loop, a.Ts);
  d["plant"] = state_space(a.plant, a.Ts);
  d["compensator"] = state_space(a.controller, a.Ts);
  return d;
}

ordered_json gains_object(const tuning::Problem& p, const std::vector<double>& g) {
  ordered_json j = ordered_json::object();
  for (std::size_t i = 0; i < p.gains().size(); ++i) j[std::string(p.gains()[i].name)] = g[i];
  return j;
}

// gains.json's numbers: controller, gains, cost, metrics, status, evaluations, initial.
py::object tune(const std::optional<std::string>& config, const std::optional<std::string>& controller,
                const std::optional<py::dict>& set, bool robust, std::optional<unsigned long long> seed, long threads,
                const std::optional<std::string>& cost) {
  std::vector<std::string> sets = cli::controller_sets(controller, std::nullopt, cli::cost_sets(cost, set_list(set)));
  if (seed) sets.push_back(fmt::format("tuning.seed={}", *seed));
  if (threads) sets.push_back(fmt::format("tuning.threads={}", threads));
  const Config c = load_config(existing_file("config", config), sets);
  const tuning::Problem problem(c, c.scenario.controller, robust);
  bool raised = false;
  const tuning::TuneResult r = interruptible([&](const std::atomic<bool>& stop) { return tuning::tune(problem, &stop); }, raised);
  const ordered_json j = {
      {"controller", to_string(problem.controller())},
      {"gains", gains_object(problem, r.gains)},
      {"cost", r.best.cost},
      {"merit", r.best.merit},
      {"feasible", r.best.feasible},
      {"metrics", metrics_object(r.best.metrics)},
      {"evaluations", r.evaluations()},
      {"algorithm", r.algorithm},
      {"starts", r.starts},
      {"best_start", r.best_start},
      {"seed", c.tuning.seed},
      {"robust", problem.robust()},
      {"status", to_string(r.status)},
      {"message", r.message},
      {"initial", {{"gains", gains_object(problem, problem.initial_gains())}, {"cost", r.initial.cost},
                   {"metrics", metrics_object(r.initial.metrics)}}}};
  return raise_with(raised, to_python(j));
}

// identified.json's object, as the CLI writes it, but for its provenance.
py::object identify(const std::string& log_path, const std::optional<std::string>& config,
                    const std::optional<py::dict>& set, const std::optional<std::string>& free,
                    const std::optional<std::string>& fix, long segment, const std::string& loss, double loss_scale,
                    int max_iterations) {
  namespace id = identification;
  const Config c = load_config(existing_file("config", config), set_list(set));
  id::IdentifyOptions options;
  if (free) options.free = id::parse_free_list(*free, "free", {}, true);
  if (fix) options.free = id::parse_free_list(*fix, "fix", options.free, false);
  options.segment_samples = segment;
  if (loss != "none" && loss != "huber" && loss != "cauchy")
    throw InputError("loss must be none, huber or cauchy, got '" + loss + "'");
  options.loss = loss == "huber" ? id::Loss::Huber : loss == "cauchy" ? id::Loss::Cauchy : id::Loss::None;
  options.loss_scale = loss_scale;
  options.max_iterations = max_iterations;
  options.validate(c.scenario.nominal[0]);
  existing_file("log", log_path);
  const id::ExperimentLog log = id::read_log(log_path);
  bool raised = false;
  const id::IdentifyResult r = interruptible(
      [&](const std::atomic<bool>& stop) {
        options.should_stop = [&stop] { return stop.load(); };
        return id::identify(log, c.scenario.nominal[0], options);
      },
      raised);
  options.should_stop = nullptr;  // it read the call's own flag
  ordered_json j = report::identified_json(log, options, r, {}, ordered_json::object());
  j.erase("provenance");
  if (raised) j["interrupted"] = true;
  return raise_with(raised, to_python(j));
}

ordered_json summary_object(const robustness::Summary& s) {
  return {{"mean", report::json_number(s.mean)}, {"min", report::json_number(s.min)},
          {"p5", report::json_number(s.p5)},     {"p25", report::json_number(s.p25)},
          {"p50", report::json_number(s.p50)},   {"p75", report::json_number(s.p75)},
          {"p95", report::json_number(s.p95)},   {"max", report::json_number(s.max)}};
}

ordered_json outcome_object(const robustness::Outcome& o) {
  return {{"status", to_string(o.status)}, {"cost", o.cost}, {"spec_margin", o.margin},
          {"meets_spec", o.meets_spec()}, {"metrics", metrics_object(o.metrics)}};
}

// summary.json's numbers per controller: nominal, Monte Carlo, worst cases, margins.
py::object robustness(const std::optional<std::string>& config, const std::optional<py::dict>& set,
                      const std::string& controllers, const std::vector<std::string>& gains,
                      std::optional<long> samples, std::optional<unsigned long long> seed, long threads) {
  std::vector<std::string> sets = set_list(set);
  if (samples) sets.push_back(fmt::format("robustness.samples={}", *samples));
  if (seed) sets.push_back(fmt::format("uncertainty.seed={}", *seed));
  if (threads) sets.push_back(fmt::format("robustness.threads={}", threads));
  const Config c = load_config(existing_file("config", config), sets);
  const std::vector<robustness::Candidate> candidates = report::robustness_candidates(c, controllers, gains);
  bool raised = false;
  const robustness::Analysis a =
      interruptible([&](const std::atomic<bool>& stop) { return robustness::analyse(candidates, c, &stop); }, raised);
  ordered_json per = ordered_json::object();
  for (std::size_t k = 0; k < a.labels.size(); ++k) {
    ordered_json metrics = ordered_json::object();
    for (std::size_t m = 0; m < kMetricInfo.size(); ++m)
      metrics[std::string(kMetricInfo[m].name)] = summary_object(a.metric_summary[k][m]);
    ordered_json margins = ordered_json::object();
    for (std::size_t j = 0; j < a.varied.size(); ++j) {
      const robustness::Margin& m = a.margins[k][j];
      margins[a.varied[j].name] =
          m.computed ? ordered_json{{"lower", m.lower}, {"upper", m.upper}, {"lower_open", m.lower_open},
                                    {"upper_open", m.upper_open}, {"fails_at_nominal", m.fails_at_nominal}}
                     : ordered_json(nullptr);
    }
    per[a.labels[k]] = {
        {"nominal", outcome_object(a.nominal[k])},
        {"monte_carlo", {{"samples", a.samples.size()}, {"cost", summary_object(a.cost_summary[k])},
                         {"metrics", metrics}, {"spec_probability", a.spec_probability[k]},
                         {"divergence_rate", a.divergence_rate[k]}}},
        {"worst_case", {{"cost", outcome_object(a.worst_cost[k].outcome)},
                        {"margin", outcome_object(a.worst_margin[k].outcome)}}},
        {"margins", margins}};
  }
  const ordered_json j = {{"status", a.interrupted ? "interrupted" : "ok"}, {"candidates", a.labels},
                          {"seed", c.uncertainty.seed}, {"samples", a.samples.size()}, {"controllers", per}};
  return raise_with(raised, to_python(j));
}

}  // namespace
}  // namespace fjtune::python

PYBIND11_MODULE(fjtune, m) {
  using namespace fjtune::python;
  using py::arg;
  m.doc() = "fjtune: simulate, tune, identify and assess a flexible joint driven by a BLDC motor. Each function "
            "reads the configuration as the fjtune command does (defaults, then the TOML file `config`, then the "
            "`set` overrides {key: value}) and returns the numbers the command writes. SI units throughout. "
            "Ctrl-C stops tune, identify and robustness within about a second: they raise KeyboardInterrupt, "
            "whose `result` attribute holds what finished (status 'interrupted').";
  g_main_thread = std::this_thread::get_id();  // the import's thread: Python's main thread
  m.attr("__version__") = fjtune::kVersion;
  m.attr("git_describe") = fjtune::kGitDescribe;
  py::register_exception<fjtune::InputError>(m, "InputError", PyExc_ValueError);

  py::class_<Simulation>(m, "Simulation", "The result of simulate()")
      .def_readonly("controller", &Simulation::controller)
      .def_readonly("status", &Simulation::status, "ok, diverged or failed")
      .def_readonly("message", &Simulation::message, "why it diverged or failed; empty when ok")
      .def_readonly("t_stop", &Simulation::t_stop, "time of the last sample simulated, s")
      .def_readonly("samples", &Simulation::samples)
      .def_readonly("metrics", &Simulation::metrics, "metric name -> value, as metrics.json")
      .def_readonly("trajectory", &Simulation::trajectory,
                    "column -> numpy array: trajectory.csv's columns, then the measured q_m, theta_m, Omega_m, I_m "
                    "(the three-phase drive: and ia, ib, ic, Te, sector)")
      .def_readonly("drive", &Simulation::drive,
                    "the three-phase drive's metrics (plant.bldc.enabled, docs/model.md 11.7) as metrics.json's "
                    "\"drive\", else None")
      .def("__repr__", [](const Simulation& s) {
        return fmt::format("<fjtune.Simulation {} {}, {} samples>", s.controller, s.status, s.samples);
      });

  m.def("simulate", &simulate, "One closed-loop run (fjtune simulate), kept in memory.", arg("config") = py::none(),
        arg("controller") = py::none(), arg("set") = py::none(), arg("gains") = py::none(), arg("log_every") = 1,
        arg("experiment") = false);
  m.def("analyze", &analyze,
        "The loop linearised at the hold (fjtune analyze): margins.json's numbers (stable, phase_margin_deg, "
        "crossover_hz, gain_margin, Ms, ...) and the linear model as state spaces {A, B, C, D, dt}: 'loop' "
        "L(z) = -C(z) P(z) broken at the torque command (closed loop 1/(1 + L): python-control's "
        "control.ss(**r['loop']) and control.margin give the same margins), 'plant' P(z) from the torque "
        "command to the measurements, 'compensator' C(z). `at`: the hold's link angle in rad (default: "
        "the trajectory's end).",
        arg("config") = py::none(), arg("controller") = py::none(), arg("set") = py::none(), arg("gains") = py::none(),
        arg("at") = py::none());
  m.def("tune", &tune,
        "Tune the gains by optimisation (fjtune tune); returns gains.json's numbers as a dict. cost: 'motor' or "
        "'link' (fjtune tune --cost), applied before set.",
        arg("config") = py::none(), arg("controller") = py::none(), arg("set") = py::none(), arg("robust") = false,
        arg("seed") = py::none(), arg("threads") = 0, arg("cost") = py::none());
  m.def("identify", &identify,
        "Identify plant parameters from an experiment log (fjtune identify); returns identified.json's numbers.",
        arg("log"), arg("config") = py::none(), arg("set") = py::none(), arg("free") = py::none(),
        arg("fix") = py::none(), arg("segment") = 500, arg("loss") = "none", arg("loss_scale") = 3.0,
        arg("max_iterations") = 200);
  m.def("robustness", &robustness,
        "Sweeps, Monte Carlo, worst case and margins (fjtune robustness); returns summary.json's numbers.",
        arg("config") = py::none(), arg("set") = py::none(), arg("controllers") = "pi,smc",
        arg("gains") = std::vector<std::string>{}, arg("samples") = py::none(), arg("seed") = py::none(),
        arg("threads") = 0);
}
