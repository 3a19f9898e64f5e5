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
#include "fjtune/report/tune.hpp"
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
std::string toml_value(const py::handle& v_in, const std::string& key) {
  // NumPy's scalars (numpy.int64, numpy.float64, numpy.bool_) and arrays (a per-joint value) as the
  // Python numbers and lists their tolist() gives.
  py::object v = py::reinterpret_borrow<py::object>(v_in);
  if (!py::isinstance<py::str>(v) && py::hasattr(v, "tolist") && py::hasattr(v, "dtype")) v = v.attr("tolist")();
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
    if (!py::isinstance<py::str>(k))
      throw InputError(fmt::format("set: the keys are configuration keys as strings (\"plant.K\"), got {}",
                                   py::str(py::type::handle_of(k).attr("__name__")).cast<std::string>()));
    const std::string key = py::str(k).cast<std::string>();
    if (key.find('=') != std::string::npos)
      throw InputError(fmt::format("set[\"{}\"]: a key has no '=' (give {{\"plant.K\": 40}}, not {{\"plant.K=40\": ...}})", key));
    sets.push_back(key + "=" + toml_value(v, key));
  }
  return sets;
}

// The result of simulate(): status, message, t_stop, samples, metrics, trajectory.
struct Simulation {
  std::string controller, status, message;
  double t_stop = 0.0;
  long samples = 0;
  py::dict metrics;     // name -> value (metrics.json's "metrics"; None where not finite)
  py::dict trajectory;  // column -> numpy array (trajectory.csv's columns, and the measured ones)
  py::object drive = py::none();  // the three-phase drive's metrics (metrics.json's "drive"), or None
  py::object joints = py::none();  // an arm's per-joint metrics (metrics.json's "joints"), or None
  py::dict margins;                // the linearised loop at the hold (metrics.json's "margins")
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

// A path argument: a str or an os.PathLike (pathlib.Path), as the CLI's file arguments; None: not given.
std::optional<std::string> path_argument(const char* argument, const py::object& v) {
  if (v.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::hasattr(v, "__fspath__")) {
    const py::object p = py::module_::import("os").attr("fspath")(v);
    if (py::isinstance<py::str>(p)) return p.cast<std::string>();
  }
  throw InputError(fmt::format("{}: expected a path (a str or a pathlib.Path), got {}", argument,
                               py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>()));
}

// A list of names given as "pi,smc" or as ["pi", "smc"].
std::string name_list(const char* argument, const py::object& v) {
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string out;
    for (const py::handle& e : v) {
      if (!py::isinstance<py::str>(e))
        throw InputError(fmt::format("{}: expected names (str), got {}", argument,
                                     py::str(py::type::handle_of(e).attr("__name__")).cast<std::string>()));
      out += (out.empty() ? "" : ",") + e.cast<std::string>();
    }
    return out;
  }
  throw InputError(fmt::format("{}: expected \"pi,smc\" or [\"pi\", \"smc\"], got {}", argument,
                               py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>()));
}

Simulation simulate(const std::optional<std::string>& config, const std::optional<std::string>& controller,
                    const std::optional<py::dict>& set, const std::optional<std::string>& gains, long log_every,
                    bool experiment) {
  if (log_every < 1) throw InputError(fmt::format("log_every must be >= 1, got {}", log_every));
  existing_file("gains", gains);
  const Scenario sc = load_scenario(existing_file("config", config), cli::controller_sets(controller, gains, set_list(set)));
  cli::check_simulation_memory(sc, log_every);  // as the CLI: refused before the run, not a bad_alloc after
  SimResult r;
  {
    const py::gil_scoped_release unlocked;
    r = fjtune::simulate(sc, {log_every, experiment});
  }
  const ordered_json j = report::metrics_json(sc, r);
  Simulation s{j["controller"].get<std::string>(), j["status"].get<std::string>(), j["message"].get<std::string>(),
               r.t_stop, r.samples, {}, {}, py::none(), py::none(), {}};
  s.metrics = py::dict(to_python(j["metrics"]));
  s.trajectory = trajectory_arrays(r);
  if (j.contains("drive")) s.drive = to_python(j["drive"]);
  if (j.contains("joints")) s.joints = to_python(j["joints"]);
  {
    ordered_json margins;
    {
      const py::gil_scoped_release unlocked;
      margins = report::margins_json(analysis::margins_of(analysis::analyze_loop(sc)));
    }
    s.margins = py::dict(to_python(margins));
  }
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
    analysis::check_hold_angle(*at, fmt::format("at={}", *at));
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

// gains.json's numbers: controller, gains, cost, metrics, status, evaluations, initial.
py::object tune(const std::optional<std::string>& config, const std::optional<std::string>& controller,
                const std::optional<py::dict>& set, bool robust, std::optional<unsigned long long> seed, long threads,
                const std::optional<std::string>& cost) {
  std::vector<std::string> sets = cli::controller_sets(controller, std::nullopt, cli::cost_sets(cost, set_list(set)));
  if (seed) sets.push_back(fmt::format("tuning.seed={}", *seed));
  if (threads) sets.push_back(fmt::format("tuning.threads={}", threads));
  const Config c = load_config(existing_file("config", config), sets);
  if (robust) cli::check_robust_tuning_memory(c);
  const tuning::Problem problem(c, c.scenario.controller, robust);
  bool raised = false;
  const tuning::TuneResult r = interruptible([&](const std::atomic<bool>& stop) { return tuning::tune(problem, &stop); }, raised);
  ordered_json j;
  {
    const py::gil_scoped_release unlocked;  // its margins linearise the loop
    j = report::tune_json(problem, r, c);
  }
  // Also the search's merit, and the initial gains' cost and metrics beside their assessment.
  j["merit"] = r.best.merit;
  j["initial"]["cost"] = r.initial.cost;
  j["initial"]["metrics"] = j["initial"]["assessment"]["metrics"];
  if (c.scenario.bldc.enabled && r.status != tuning::TuneStatus::Interrupted) {
    ordered_json scores;
    {
      const py::gil_scoped_release unlocked;
      scores = report::three_phase_scores(c, problem.controller(), r.gains).json;
    }
    j["three_phase"] = scores;
  }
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
  cli::check_identify_memory({&log}, options.max_samples);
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
  cli::check_robustness_memory(c, candidates.size());
  bool raised = false;
  const robustness::Analysis a =
      interruptible([&](const std::atomic<bool>& stop) { return robustness::analyse(candidates, c, &stop); }, raised);
  const ordered_json j = report::robustness_summary_json(candidates, a, c);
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
      .def_readonly("margins", &Simulation::margins,
                    "the loop linearised at the hold: metrics.json's \"margins\" (stable, phase_margin_deg, gain_margin, "
                    "Ms, ...)")
      .def_readonly("joints", &Simulation::joints, "an arm's metrics joint by joint (metrics.json's \"joints\"), else None")
      .def_readonly("drive", &Simulation::drive,
                    "the three-phase drive's metrics (plant.bldc.enabled, docs/model.md 11.7) as metrics.json's "
                    "\"drive\", else None")
      .def("__repr__", [](const Simulation& s) {
        return fmt::format("<fjtune.Simulation {} {}, {} samples>", s.controller, s.status, s.samples);
      });

  // The functions take paths as str or os.PathLike, names as "a,b" or a list (path_argument, name_list).
  const auto path = [](const char* argument, const py::object& v) { return path_argument(argument, v); };
  const auto names = [](const char* argument, const py::object& v) -> std::optional<std::string> {
    if (v.is_none()) return std::nullopt;
    return name_list(argument, v);
  };
  m.def(
      "simulate",
      [=](const py::object& config, const std::optional<std::string>& controller, const std::optional<py::dict>& set,
          const py::object& gains, long log_every, bool experiment) {
        return simulate(path("config", config), controller, set, path("gains", gains), log_every, experiment);
      },
      "One closed-loop run (fjtune simulate), kept in memory.\n\n"
      "config: a TOML file (str or pathlib.Path); controller: pi, smc, ismc, sta, ... (default: the config's); "
      "set: {key: value} overrides, applied after the file (numbers, booleans, strings, lists, NumPy scalars and "
      "arrays); gains: a gains.json written by tune; log_every: keep every K-th sample in the trajectory; "
      "experiment: add the identification experiment's PRBS dither.\n\n"
      "Returns a Simulation: status, message, metrics (metrics.json's), margins (the linearised loop at the "
      "hold), joints (an arm's per-joint metrics), drive (the three-phase drive's metrics) and the trajectory "
      "as NumPy arrays.",
      arg("config") = py::none(), arg("controller") = py::none(), arg("set") = py::none(), arg("gains") = py::none(),
      arg("log_every") = 1, arg("experiment") = false);
  m.def(
      "analyze",
      [=](const py::object& config, const std::optional<std::string>& controller, const std::optional<py::dict>& set,
          const py::object& gains, std::optional<double> at) {
        return analyze(path("config", config), controller, set, path("gains", gains), at);
      },
      "The loop linearised at the hold (fjtune analyze): margins.json's numbers (stable, phase_margin_deg, "
      "crossover_hz, gain_margin, Ms, ...) and the linear model as state spaces {A, B, C, D, dt}: 'loop' "
      "L(z) = -C(z) P(z) broken at the torque command (closed loop 1/(1 + L): python-control's "
      "control.ss(**r['loop']) and control.margin give the same margins), 'plant' P(z) from the torque "
      "command to the measurements, 'compensator' C(z). `at`: the hold's link angle in rad (default: "
      "the trajectory's end). Raises ValueError for a law without a linearisation (sta).",
      arg("config") = py::none(), arg("controller") = py::none(), arg("set") = py::none(), arg("gains") = py::none(),
      arg("at") = py::none());
  m.def(
      "tune",
      [=](const py::object& config, const std::optional<std::string>& controller, const std::optional<py::dict>& set,
          bool robust, std::optional<unsigned long long> seed, long threads, const std::optional<std::string>& cost) {
        return tune(path("config", config), controller, set, robust, seed, threads, cost);
      },
      "Tune the gains by optimisation (fjtune tune); returns gains.json's object (but its provenance): gains, "
      "cost, terms, metrics, constraints, margins, loop_constraints, status, initial, nominal, and, robust, "
      "uncertainty; also merit, and three_phase (three_phase.json's scores) on the three-phase drive.\n\n"
      "robust: assess each candidate on the [uncertainty] set (tune --robust); seed: tuning.seed; threads: 0 "
      "for all cores; cost: 'motor' or 'link' (fjtune tune --cost), applied before set. Ctrl-C raises "
      "KeyboardInterrupt with the best gains so far as its `result`.",
      arg("config") = py::none(), arg("controller") = py::none(), arg("set") = py::none(), arg("robust") = false,
      arg("seed") = py::none(), arg("threads") = 0, arg("cost") = py::none());
  m.def(
      "identify",
      [=](const py::object& log, const py::object& config, const std::optional<py::dict>& set, const py::object& free,
          const py::object& fix, long segment, const std::string& loss, double loss_scale, int max_iterations) {
        const std::optional<std::string> log_path = path("log", log);
        if (!log_path) throw fjtune::InputError("log: expected the experiment log's path, got None");
        return identify(*log_path, path("config", config), set, names("free", free), names("fix", fix), segment, loss,
                        loss_scale, max_iterations);
      },
      "Identify plant parameters from an experiment log (fjtune identify); returns identified.json's object (but "
      "its provenance): parameters with standard errors, correlation, residuals, adequacy verdict and advice.\n\n"
      "log: the CSV (str or pathlib.Path); free / fix: the parameters to estimate, \"R,L,KE\" or a list; "
      "segment: samples per multiple-shooting segment; loss: none, huber or cauchy, with loss_scale; "
      "max_iterations: of the solver. Ctrl-C raises KeyboardInterrupt with what was fitted as its `result`.",
      arg("log"), arg("config") = py::none(), arg("set") = py::none(), arg("free") = py::none(), arg("fix") = py::none(),
      arg("segment") = 500, arg("loss") = "none", arg("loss_scale") = 3.0, arg("max_iterations") = 200);
  m.def(
      "robustness",
      [=](const py::object& config, const std::optional<py::dict>& set, const py::object& controllers,
          const std::vector<py::object>& gains, std::optional<long> samples, std::optional<unsigned long long> seed,
          long threads) {
        std::vector<std::string> files;
        for (const py::object& g : gains) {
          const std::optional<std::string> file = path("gains", g);
          if (!file) throw fjtune::InputError("gains: expected a gains.json path (a str or a pathlib.Path), got None");
          files.push_back(*file);
        }
        return robustness(path("config", config), set, name_list("controllers", controllers), files, samples, seed,
                          threads);
      },
      "Sweeps, Monte Carlo, worst case and margins (fjtune robustness); returns summary.json's object (but its "
      "provenance and the replay commands): per candidate the nominal run, monte_carlo (cost and metric "
      "summaries, spec_probability, stable_probability, Ms, win rates), worst_case, margins and sweeps; the box "
      "and the spec.\n\n"
      "controllers: \"pi,smc\" or a list; gains: gains.json files replacing those controllers' gains; samples: "
      "Monte Carlo draws; seed: uncertainty.seed; threads: 0 for all cores. Ctrl-C raises KeyboardInterrupt with "
      "what finished as its `result`.",
      arg("config") = py::none(), arg("set") = py::none(), arg("controllers") = "pi,smc",
      arg("gains") = std::vector<py::object>{}, arg("samples") = py::none(), arg("seed") = py::none(),
      arg("threads") = 0);
}
