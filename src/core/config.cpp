// TOML configuration: one schema of keys drives reading, checking, writing and documenting.
#include "fjtune/config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <toml++/toml.h>

#include "fjtune/error.hpp"

namespace fjtune {
namespace {

// JointReal / JointBoolean: one value per joint (docs/model.md section 8): a scalar for every joint,
// or an array of plant.joints values, base outwards.
enum class FieldType { Real, OptionalReal, Integer, Boolean, Choice, Waypoints, Bounds, JointReal, JointBoolean, OptionalArray };

struct Field {
  std::string key;  // dotted, e.g. "plant.Jm"
  FieldType type;
  std::string unit;
  std::string meaning;
  std::function<double&(Config&)> real = nullptr;
  std::function<std::optional<double>&(Config&)> optional_real = nullptr;
  std::function<void(Config&, long long)> set_integer = nullptr;
  std::function<long long(const Config&)> get_integer = nullptr;
  std::pair<long long, long long> integer_range = {0, 0};
  std::function<bool&(Config&)> boolean = nullptr;
  std::vector<std::string> choices = {};
  std::function<void(Config&, int)> set_choice = nullptr;   // index into choices
  std::function<int(const Config&)> get_choice = nullptr;
  std::function<GainBounds&(Config&)> bounds = nullptr;
  std::function<double&(Config&, int)> joint_real = nullptr;
  std::function<bool&(Config&, int)> joint_boolean = nullptr;
  // OptionalArray: exactly array_size reals, or unset ("none").
  std::size_t array_size = 0;
  std::function<void(Config&, const std::optional<std::vector<double>>&)> set_array = nullptr;
  std::function<std::optional<std::vector<double>>(const Config&)> get_array = nullptr;
};

Field joint_real(std::string key, std::string unit, std::string meaning, std::function<double&(Config&, int)> ref) {
  Field f{std::move(key), FieldType::JointReal, std::move(unit), std::move(meaning)};
  f.joint_real = std::move(ref);
  return f;
}
Field joint_boolean(std::string key, std::string meaning, std::function<bool&(Config&, int)> ref) {
  Field f{std::move(key), FieldType::JointBoolean, "", std::move(meaning)};
  f.joint_boolean = std::move(ref);
  return f;
}

Field real(std::string key, std::string unit, std::string meaning, std::function<double&(Config&)> ref) {
  return {std::move(key), FieldType::Real, std::move(unit), std::move(meaning), std::move(ref)};
}
Field boolean(std::string key, std::string meaning, std::function<bool&(Config&)> ref) {
  Field f{std::move(key), FieldType::Boolean, "", std::move(meaning)};
  f.boolean = std::move(ref);
  return f;
}
Field integer(std::string key, std::string meaning, std::pair<long long, long long> range,
              std::function<void(Config&, long long)> set, std::function<long long(const Config&)> get) {
  Field f{std::move(key), FieldType::Integer, "", std::move(meaning)};
  f.integer_range = range;
  f.set_integer = std::move(set);
  f.get_integer = std::move(get);
  return f;
}
Field choice(std::string key, std::string meaning, std::vector<std::string> choices,
             std::function<void(Config&, int)> set, std::function<int(const Config&)> get) {
  Field f{std::move(key), FieldType::Choice, "", std::move(meaning)};
  f.choices = std::move(choices);
  f.set_choice = std::move(set);
  f.get_choice = std::move(get);
  return f;
}
// A choice held as a string (the algorithm names).
Field string_choice(std::string key, std::string meaning, std::vector<std::string> choices,
                    std::function<std::string&(Config&)> ref) {
  auto names = choices;
  return choice(std::move(key), std::move(meaning), std::move(choices),
                [ref, names](Config& c, int i) { ref(c) = names[static_cast<std::size_t>(i)]; },
                [ref, names](const Config& c) {
                  const std::string& v = ref(const_cast<Config&>(c));
                  return static_cast<int>(std::find(names.begin(), names.end(), v) - names.begin());
                });
}

constexpr long long kMaxSeed = std::numeric_limits<long long>::max();

std::string metric_unit(const MetricInfo& m) { return std::string(m.unit); }
std::string weight_unit(const MetricInfo& m) {
  if (m.unit == "1") return "1";
  const std::string u(m.unit);
  return u.find(' ') == std::string::npos ? "1/" + u : "1/(" + u + ")";
}

void add_tuning_fields(std::vector<Field>& v) {
  v.push_back(string_choice("tuning.global_algorithm", "NLopt global stage (none: local only, from the config's gains)",
                            {"GN_CRS2_LM", "GN_DIRECT_L", "GN_ISRES", "GN_MLSL_LDS", "none"},
                            [](Config& c) -> std::string& { return c.tuning.global_algorithm; }));
  v.push_back(string_choice("tuning.local_algorithm", "NLopt local polish (none: global only)",
                            {"LN_BOBYQA", "LN_SBPLX", "LN_NELDERMEAD", "LN_COBYLA", "none"},
                            [](Config& c) -> std::string& { return c.tuning.local_algorithm; }));
  v.push_back(integer("tuning.starts", "independent global + local chains, run in parallel", {1, 256},
                      [](Config& c, long long n) { c.tuning.starts = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.tuning.starts); }));
  v.push_back(integer("tuning.global_evaluations", "simulations per start in the global stage", {0, 100000000},
                      [](Config& c, long long n) { c.tuning.global_evaluations = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.tuning.global_evaluations); }));
  v.push_back(integer("tuning.local_evaluations", "simulations per start in the local stage", {0, 100000000},
                      [](Config& c, long long n) { c.tuning.local_evaluations = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.tuning.local_evaluations); }));
  v.push_back(real("tuning.time_limit", "s", "wall-clock limit of the whole search", [](Config& c) -> double& { return c.tuning.time_limit; }));
  v.push_back(real("tuning.xtol_rel", "1", "local stage: relative tolerance on the scaled gains", [](Config& c) -> double& { return c.tuning.xtol_rel; }));
  v.push_back(real("tuning.ftol_rel", "1", "local stage: relative tolerance on the cost", [](Config& c) -> double& { return c.tuning.ftol_rel; }));
  v.push_back(real("tuning.penalty_weight", "cost", "penalty per unit of relative constraint violation (algorithms without constraints)", [](Config& c) -> double& { return c.tuning.penalty_weight; }));
  v.push_back(real("tuning.bound_margin", "1", "tune --design bound: Ks = bound_margin x the matched-uncertainty bound (> 1 for a margin)", [](Config& c) -> double& { return c.tuning.bound_margin; }));
  v.push_back(integer("tuning.seed", "seed of the stochastic algorithms (--seed overrides)", {0, kMaxSeed},
                      [](Config& c, long long n) { c.tuning.seed = static_cast<std::uint64_t>(n); },
                      [](const Config& c) { return static_cast<long long>(c.tuning.seed); }));
  v.push_back(integer("tuning.threads", "worker threads (0: every core); results do not depend on it", {0, 1024},
                      [](Config& c, long long n) { c.tuning.threads = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.tuning.threads); }));
  v.push_back(string_choice("tuning.batch",
                            "the starts' chains in lockstep, each round's runs (every start's candidate; tune --robust: and its "
                            "plants) in one batch, bit-identical to one by one: exact; fast (the same, kept for older "
                            "configs); off (one by one, each chain on its own)",
                            {"exact", "fast", "off"}, [](Config& c) -> std::string& { return c.tuning.batch; }));
  v.push_back(string_choice("tuning.bldc",
                            "with plant.bldc.enabled: search on the three-phase plant (three_phase) or on its DC-equivalent "
                            "(dc_equivalent, about 20 times faster); tune scores the result on the three-phase plant either way",
                            {"three_phase", "dc_equivalent"}, [](Config& c) -> std::string& { return c.tuning.bldc; }));
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    const MetricInfo& m = kMetricInfo[i];
    v.push_back(real("tuning.cost." + std::string(m.name), weight_unit(m), "weight of this metric in the cost",
                     [i](Config& c) -> double& { return c.tuning.weights[i]; }));
  }
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    const MetricInfo& m = kMetricInfo[i];
    Field f{"tuning.constraints." + std::string(m.name), FieldType::OptionalReal, metric_unit(m),
            "upper bound: " + std::string(m.name) + " <= value (unset: none)"};
    f.optional_real = [i](Config& c) -> std::optional<double>& { return c.tuning.constraints[i]; };
    v.push_back(f);
  }
  v.push_back(boolean("tuning.constraints.stable", "the linearised loop at the hold must be stable (docs/model.md section 10)",
                      [](Config& c) -> bool& { return c.tuning.loop.stable; }));
  {
    Field pm{"tuning.constraints.phase_margin_deg", FieldType::OptionalReal, "deg",
             "lower bound: phase margin of the linearised loop >= value (unset: none)"};
    pm.optional_real = [](Config& c) -> std::optional<double>& { return c.tuning.loop.phase_margin_deg; };
    v.push_back(pm);
    Field gm{"tuning.constraints.gain_margin", FieldType::OptionalReal, "1",
             "lower bound: gain margin of the linearised loop >= value (unset: none)"};
    gm.optional_real = [](Config& c) -> std::optional<double>& { return c.tuning.loop.gain_margin; };
    v.push_back(gm);
    Field ms{"tuning.constraints.Ms", FieldType::OptionalReal, "1",
             "upper bound: sensitivity peak max |1/(1+L)| <= value (0 or \"none\": no bound)"};
    ms.optional_real = [](Config& c) -> std::optional<double>& { return c.tuning.loop.Ms; };
    v.push_back(ms);
  }
  for (std::size_t i = 0; i < bound_gains().size(); ++i) {
    const GainInfo& g = bound_gains()[i];

    Field f{"tuning.bounds." + std::string(g.name), FieldType::Bounds, std::string(g.unit),
            "search box [lo, hi] (log scale if lo > 0), or one number to fix the gain"};
    f.bounds = [i](Config& c) -> GainBounds& { return c.tuning.bounds[i]; };
    v.push_back(f);
  }
}

void add_robustness_fields(std::vector<Field>& v) {
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    const MetricInfo& m = kMetricInfo[i];
    Field f{"spec." + std::string(m.name), FieldType::OptionalReal, metric_unit(m),
            "acceptable if " + std::string(m.name) + " <= value (\"none\": no bound)"};
    f.optional_real = [i](Config& c) -> std::optional<double>& { return c.robustness.spec[i]; };
    v.push_back(f);
  }
  v.push_back(boolean("spec.stable", "acceptable only if the linearised loop at the hold is stable (docs/model.md section 10)",
                      [](Config& c) -> bool& { return c.robustness.stable; }));
  v.push_back(integer("robustness.samples", "Monte Carlo draws (seeded by uncertainty.seed)", {1, 10000000},
                      [](Config& c, long long n) { c.robustness.samples = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.robustness.samples); }));
  v.push_back(integer("robustness.sweep_points", "points per one-at-a-time sweep, across the range", {3, 1001},
                      [](Config& c, long long n) { c.robustness.sweep_points = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.robustness.sweep_points); }));
  v.push_back(real("robustness.margin_limit", "1", "margins are searched up to this relative error either way",
                   [](Config& c) -> double& { return c.robustness.margin_limit; }));
  v.push_back(integer("robustness.worst_evaluations", "simulations per worst-case search (global stage)", {10, 1000000},
                      [](Config& c, long long n) { c.robustness.worst_evaluations = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.robustness.worst_evaluations); }));
  v.push_back(integer("robustness.envelope_points", "time points of the Monte Carlo envelopes", {2, 100000},
                      [](Config& c, long long n) { c.robustness.envelope_points = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.robustness.envelope_points); }));
  v.push_back(integer("robustness.threads", "worker threads (0: every core); results do not depend on it", {0, 1024},
                      [](Config& c, long long n) { c.robustness.threads = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.robustness.threads); }));
  v.push_back(string_choice("robustness.batch",
                            "Monte Carlo, sweep and margin-search runs advanced in lockstep batches, bit-identical to one by one: exact; "
                            "fast (the same, kept for older configs); off (one by one)",
                            {"exact", "fast", "off"}, [](Config& c) -> std::string& { return c.robustness.batch; }));
}

void add_uncertainty_fields(std::vector<Field>& v) {
  v.push_back(choice("uncertainty.set", "scenario set: corners (2^k corners + centre) or samples (seeded draws)",
                     {"corners", "samples"},
                     [](Config& c, int i) { c.uncertainty.set = static_cast<ScenarioSet>(i); },
                     [](const Config& c) { return static_cast<int>(c.uncertainty.set); }));
  v.push_back(integer("uncertainty.samples", "draws in the samples set", {1, 100000000},
                      [](Config& c, long long n) { c.uncertainty.samples = static_cast<long>(n); },
                      [](const Config& c) { return static_cast<long long>(c.uncertainty.samples); }));
  v.push_back(integer("uncertainty.seed", "seed of the draws", {0, kMaxSeed},
                      [](Config& c, long long n) { c.uncertainty.seed = static_cast<std::uint64_t>(n); },
                      [](const Config& c) { return static_cast<long long>(c.uncertainty.seed); }));
  v.push_back(choice("uncertainty.aggregate", "robust cost over the set: mean, worst or cvar", {"mean", "worst", "cvar"},
                     [](Config& c, int i) { c.uncertainty.aggregate = static_cast<Aggregate>(i); },
                     [](const Config& c) { return static_cast<int>(c.uncertainty.aggregate); }));
  v.push_back(real("uncertainty.cvar_alpha", "1", "CVaR: the worst fraction of scenarios averaged", [](Config& c) -> double& { return c.uncertainty.cvar_alpha; }));
  v.push_back(boolean("uncertainty.Kt_follows_KE", "Kt's error is KE's (one constant in SI units)", [](Config& c) -> bool& { return c.uncertainty.Kt_follows_KE; }));
  for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
    if (kParamInfo[i].has(kShared) || kParamInfo[i].has(kArmOnly)) continue;
    const std::string p(kParamInfo[i].name);
    v.push_back(real("uncertainty." + p + ".range", "1", "relative error range of " + p + " (0: not varied)",
                     [i](Config& c) -> double& { return c.uncertainty.params[i].range; }));
    v.push_back(choice("uncertainty." + p + ".distribution", "distribution of " + p + "'s error", {"uniform", "normal", "lognormal"},
                       [i](Config& c, int k) { c.uncertainty.params[i].distribution = static_cast<Distribution>(k); },
                       [i](const Config& c) { return static_cast<int>(c.uncertainty.params[i].distribution); }));
  }
}

// Each table's fields together, tables in the order of their first field, fields in the order
// they were added: to_toml writes each table's header once (a TOML table defined twice is
// invalid) and the reference lists a table in one place, whatever order the fields are added in.
std::vector<Field> grouped_by_table(const std::vector<Field>& fields) {
  const auto table = [](const Field& f) { return f.key.substr(0, f.key.rfind('.')); };
  std::vector<Field> out;
  std::vector<bool> taken(fields.size(), false);
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (taken[i]) continue;
    const std::string t = table(fields[i]);
    for (std::size_t j = i; j < fields.size(); ++j)
      if (!taken[j] && table(fields[j]) == t) out.push_back(fields[j]), taken[j] = true;
  }
  return out;
}

const std::vector<Field>& schema() {
  static const std::vector<Field> fields = [] {
    std::vector<Field> v;
    v.push_back(integer("plant.joints", "joints of the arm, base outwards (1: the single joint; shared by plant and nominal)",
                        {1, kMaxJoints}, [](Config& c, long long n) { c.scenario.joints = static_cast<int>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.joints); }));
    for (const char* section : {"plant", "nominal"}) {
      const bool is_plant = std::string(section) == "plant";
      for (const ParamInfo& info : kParamInfo) {
        if (!is_plant && info.has(kShared)) continue;  // shared: plant's key only
        auto member = info.member;
        v.push_back(joint_real(std::string(section) + "." + std::string(info.name), std::string(info.unit),
                             info.has(kShared) ? std::string(info.meaning) : std::string(is_plant ? "true " : "nominal ") + std::string(info.meaning),
                             is_plant ? std::function<double&(Config&, int)>([member](Config& c, int j) -> double& { return c.scenario.plant[static_cast<std::size_t>(j)].*member; })
                                      : std::function<double&(Config&, int)>([member](Config& c, int j) -> double& { return c.scenario.nominal[static_cast<std::size_t>(j)].*member; })));
      }
      if (!is_plant) continue;
      // The three-phase drive (docs/model.md section 11): off by default, and then none of these is read.
      v.push_back(boolean("plant.bldc.enabled", "true plant: the three-phase BLDC drive of docs/model.md section 11 (one joint, RK4)",
                          [](Config& c) -> bool& { return c.scenario.bldc.enabled; }));
      v.push_back(integer("plant.bldc.p", "pole pairs", {1, 1000}, [](Config& c, long long n) { c.scenario.bldc.p = static_cast<int>(n); },
                          [](const Config& c) { return static_cast<long long>(c.scenario.bldc.p); }));
      const auto optional = [&v](std::string key, std::string unit, std::string meaning, std::optional<double> BldcMachine::*member) {
        Field f{std::move(key), FieldType::OptionalReal, std::move(unit), std::move(meaning)};
        f.optional_real = [member](Config& c) -> std::optional<double>& { return c.scenario.bldc.*member; };
        v.push_back(f);
      };
      optional("plant.bldc.Rph", "ohm", "phase resistance (unset: plant.R / 2)", &BldcMachine::Rph);
      v.push_back(real("plant.bldc.M", "H", "mutual inductance between phases (usually <= 0)", [](Config& c) -> double& { return c.scenario.bldc.M; }));
      optional("plant.bldc.Ls", "H", "phase self inductance (unset: plant.L / 2 + M)", &BldcMachine::Ls);
      optional("plant.bldc.ke_ph", "V s/rad", "phase back-EMF constant, flat-top value (unset: plant.KE / 2)", &BldcMachine::ke_ph);
      optional("plant.bldc.kt_ph", "N m/A", "phase torque constant (unset: plant.Kt / 2)", &BldcMachine::kt_ph);
      v.push_back(choice("plant.bldc.emf_shape", "back-EMF shape", {"trapezoidal", "sinusoidal"},
                         [](Config& c, int i) { c.scenario.bldc.emf_shape = static_cast<EmfShape>(i); },
                         [](const Config& c) { return static_cast<int>(c.scenario.bldc.emf_shape); }));
      v.push_back(real("plant.bldc.flat_width", "rad", "flat-top width of the trapezoid, electrical, in [0, pi]", [](Config& c) -> double& { return c.scenario.bldc.flat_width; }));
      v.push_back(real("plant.bldc.hall_offset", "rad", "Hall mounting error, electrical (> 0: the Halls read ahead)", [](Config& c) -> double& { return c.scenario.bldc.hall_offset; }));
    }
    v.push_back(real("drive.Vdc", "V", "voltage limit, |V| <= Vdc", [](Config& c) -> double& { return c.scenario.drive.Vdc; }));
    v.push_back(real("drive.Imax", "A", "current limit; torque command limited to Kt_nom Imax", [](Config& c) -> double& { return c.scenario.drive.Imax; }));
    v.push_back(choice("drive.current_control", "three-phase drive: averaged (section 4's current PI, duty-averaged) or hysteresis", {"averaged", "hysteresis"},
                       [](Config& c, int i) { c.scenario.inverter.current_control = static_cast<CurrentControl>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.inverter.current_control); }));
    v.push_back(choice("drive.current_sensing", "three-phase drive: the measured current, the active pair's or the rectified phases'", {"pair", "rectified"},
                       [](Config& c, int i) { c.scenario.inverter.current_sensing = static_cast<CurrentSensing>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.inverter.current_sensing); }));
    v.push_back(real("drive.band", "A", "three-phase drive: hysteresis band, full width", [](Config& c) -> double& { return c.scenario.inverter.band; }));
    v.push_back(integer("drive.n_fast", "three-phase drive: fine steps per control sample (h = Ts / n_fast)", {1, 100000},
                        [](Config& c, long long n) { c.scenario.inverter.n_fast = static_cast<int>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.inverter.n_fast); }));
    v.push_back(integer("drive.dead_steps", "three-phase drive: dead time after each comparator change, fine steps (hysteresis)", {0, 100000},
                        [](Config& c, long long n) { c.scenario.inverter.dead_steps = static_cast<int>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.inverter.dead_steps); }));
    v.push_back(choice("drive.commutation", "three-phase drive: the outgoing phase freewheels through a diode, or ideal hand-over", {"diode", "ideal"},
                       [](Config& c, int i) { c.scenario.inverter.commutation = static_cast<Commutation>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.inverter.commutation); }));

    v.push_back(choice("trajectory.type", "reference shape (septic: zero jerk at both ends, docs/model.md section 12.1)", {"cubic", "quintic", "waypoints", "septic"},
                       [](Config& c, int i) { c.scenario.trajectory.type = static_cast<TrajectoryType>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.trajectory.type); }));
    v.push_back(joint_real("trajectory.qi", "rad", "initial link angle (start at rest in equilibrium)", [](Config& c, int j) -> double& { return c.scenario.trajectory.qi[static_cast<std::size_t>(j)]; }));
    v.push_back(joint_real("trajectory.qf", "rad", "final link angle (cubic, quintic, septic)", [](Config& c, int j) -> double& { return c.scenario.trajectory.qf[static_cast<std::size_t>(j)]; }));
    v.push_back(real("trajectory.tf", "s", "duration of the move (cubic, quintic, septic)", [](Config& c) -> double& { return c.scenario.trajectory.tf; }));
    v.push_back(choice("trajectory.waypoint_shape", "shape of each waypoint move", {"cubic", "quintic", "septic"},
                       [](Config& c, int i) { c.scenario.trajectory.waypoint_shape = static_cast<MoveShape>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.trajectory.waypoint_shape); }));
    {
      Field f{"trajectory.waypoints", FieldType::Waypoints, "rad, s, s",
              "moves from qi: [{ q = angle, move = duration, hold = time held after }, ...] (waypoints)"};
      v.push_back(f);
    }

    v.push_back(real("simulation.Ts", "s", "control sample period", [](Config& c) -> double& { return c.scenario.simulation.Ts; }));
    v.push_back(real("simulation.t_end", "s", "simulated time", [](Config& c) -> double& { return c.scenario.simulation.t_end; }));
    v.push_back(choice("simulation.integrator", "plant integrator: rk4 (fast) or cvode (reference)", {"rk4", "cvode"},
                       [](Config& c, int i) { c.scenario.simulation.integrator = static_cast<IntegratorKind>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.simulation.integrator); }));
    v.push_back(integer("simulation.n_sub", "RK4 substeps per sample", {1, 1000000},
                        [](Config& c, long long n) { c.scenario.simulation.n_sub = static_cast<int>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.simulation.n_sub); }));
    v.push_back(real("current_loop.bandwidth_hz", "Hz", "current-loop bandwidth fc (Kp = L_nom wc, Ki = R_nom wc)", [](Config& c) -> double& { return c.scenario.current_loop.bandwidth_hz; }));

    v.push_back(choice("controller.type", "position controller (--controller overrides)", controller_names(),
                       [](Config& c, int i) { c.scenario.controller = {static_cast<std::size_t>(i)}; },
                       [](const Config& c) { return static_cast<int>(c.scenario.controller.index); }));
    for_each_controller([&](auto tag) {
      using C = typename decltype(tag)::type;
      const std::string section = "controller." + std::string(C::kName) + ".";
      for (const auto& g : C::kGains) {
        auto member = g.member;
        v.push_back(joint_real(section + std::string(g.name), std::string(g.unit), std::string(g.meaning),
                               [member](Config& c, int j) -> double& { return c.scenario.gains_of<C>(j).*member; }));
      }
      for (const auto& flag : C::kFlags) {
        auto member = flag.member;
        v.push_back(joint_boolean(section + std::string(flag.name), std::string(flag.meaning),
                                  [member](Config& c, int j) -> bool& { return c.scenario.gains_of<C>(j).*member; }));
      }
    });
    // The sfb's design point and explicit gains (docs/model.md sections 12.5, 12.10); one joint.
    {
      Field f{"controller.sfb.design_q", FieldType::OptionalReal, "rad",
              "linearisation point of the LQR design (unset: the target trajectory.qf)"};
      f.optional_real = [](Config& c) -> std::optional<double>& { return c.scenario.gains_of<StateFeedback>(0).design_q; };
      v.push_back(f);
      Field k{"controller.sfb.k", FieldType::OptionalArray, "N m/rad, N m s/rad, N m/rad, N m s/rad, N m/(rad s)",
              "explicit gains [k_q, k_w, k_theta, k_Omega, k_z] (link rad, link rad/s, motor rad, motor rad/s, link rad s); "
              "unset: from the LQR"};
      k.array_size = 5;
      k.set_array = [](Config& c, const std::optional<std::vector<double>>& a) {
        auto& g = c.scenario.gains_of<StateFeedback>(0);
        if (!a) return g.k.reset();
        g.k = std::array<double, 5>{(*a)[0], (*a)[1], (*a)[2], (*a)[3], (*a)[4]};
      };
      k.get_array = [](const Config& c) -> std::optional<std::vector<double>> {
        const auto& g = c.scenario.gains_of<StateFeedback>(0);
        if (!g.k) return std::nullopt;
        return std::vector<double>(g.k->begin(), g.k->end());
      };
      v.push_back(k);
    }

    v.push_back(real("sensors.motor_counts", "counts/rev", "motor encoder counts per motor revolution (0: ideal)", [](Config& c) -> double& { return c.scenario.sensors.motor_counts; }));
    v.push_back(real("sensors.link_counts", "counts/rev", "link encoder counts per link revolution (0: ideal)", [](Config& c) -> double& { return c.scenario.sensors.link_counts; }));
    v.push_back(choice("sensors.speed", "motor speed measurement: ideal, or encoder_difference (filtered)", {"ideal", "encoder_difference"},
                       [](Config& c, int i) { c.scenario.sensors.speed = static_cast<SpeedSensing>(i); },
                       [](const Config& c) { return static_cast<int>(c.scenario.sensors.speed); }));
    v.push_back(real("sensors.speed_filter_hz", "Hz", "first-order filter cut-off of the encoder-difference speed", [](Config& c) -> double& { return c.scenario.sensors.speed_filter_hz; }));
    v.push_back(real("sensors.current_noise_std", "A", "Gaussian current-measurement noise, standard deviation", [](Config& c) -> double& { return c.scenario.sensors.current_noise_std; }));
    v.push_back(real("sensors.speed_noise_std", "rad/s", "Gaussian speed-measurement noise, standard deviation", [](Config& c) -> double& { return c.scenario.sensors.speed_noise_std; }));
    v.push_back(integer("sensors.seed", "seed of the measurement noise", {0, kMaxSeed},
                        [](Config& c, long long n) { c.scenario.sensors.seed = static_cast<std::uint64_t>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.sensors.seed); }));
    v.push_back(real("sensors.current_gain", "1", "current sensor gain: I_m = gain I(t - delay Ts) + offset", [](Config& c) -> double& { return c.scenario.sensors.current_gain; }));
    v.push_back(real("sensors.current_offset", "A", "current sensor offset", [](Config& c) -> double& { return c.scenario.sensors.current_offset; }));
    v.push_back(real("sensors.link_speed_hz", "Hz", "cut-off of the link-speed estimate w_m (low-pass on the difference of q_m; link-side laws, docs/model.md 12.2)", [](Config& c) -> double& { return c.scenario.sensors.link_speed_hz; }));
    v.push_back(integer("sensors.current_delay", "current sensor delay, whole samples", {0, SensorOptions::kMaxCurrentDelay},
                        [](Config& c, long long n) { c.scenario.sensors.current_delay = static_cast<int>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.sensors.current_delay); }));
    v.push_back(real("experiment.prbs_amplitude", "A", "PRBS dither on I* in simulate --experiment", [](Config& c) -> double& { return c.scenario.experiment.prbs_amplitude; }));
    v.push_back(real("experiment.prbs_period", "s", "duration of one PRBS bit", [](Config& c) -> double& { return c.scenario.experiment.prbs_period; }));
    v.push_back(integer("experiment.seed", "seed of the PRBS bits", {0, kMaxSeed},
                        [](Config& c, long long n) { c.scenario.experiment.seed = static_cast<std::uint64_t>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.experiment.seed); }));
    v.push_back(boolean("experiment.log_q", "write the link angle q in experiment.csv (a link encoder is fitted)", [](Config& c) -> bool& { return c.scenario.experiment.log_q; }));
    v.push_back(real("disturbance.step_time", "s", "load-torque step on the link: when it starts", [](Config& c) -> double& { return c.scenario.disturbance.step_time; }));
    v.push_back(real("disturbance.step_amplitude", "N m", "load-torque step on the link, +q direction (0: none)", [](Config& c) -> double& { return c.scenario.disturbance.step_amplitude; }));
    v.push_back(real("disturbance.sine_amplitude", "N m", "sinusoidal load torque on the link, +q direction (0: none)", [](Config& c) -> double& { return c.scenario.disturbance.sine_amplitude; }));
    v.push_back(real("disturbance.sine_frequency", "Hz", "frequency of the sinusoidal load torque", [](Config& c) -> double& { return c.scenario.disturbance.sine_frequency; }));
    v.push_back(real("disturbance.sine_start", "s", "when the sinusoid starts, with phase 0", [](Config& c) -> double& { return c.scenario.disturbance.sine_start; }));
    v.push_back(integer("disturbance.joint", "the joint whose link takes the disturbance (1 … plant.joints)", {1, kMaxJoints},
                        [](Config& c, long long n) { c.scenario.disturbance.joint = static_cast<int>(n); },
                        [](const Config& c) { return static_cast<long long>(c.scenario.disturbance.joint); }));
    add_tuning_fields(v);
    add_uncertainty_fields(v);
    add_robustness_fields(v);
    return grouped_by_table(v);
  }();
  return fields;
}

const Field* find_field(const std::string& key) {
  for (const Field& f : schema())
    if (f.key == key) return &f;
  return nullptr;
}

// True when some key of the schema lies under `prefix` (a section such as "controller.pi").
bool is_section(const std::string& prefix) {
  for (const Field& f : schema())
    if (f.key.size() > prefix.size() && f.key.compare(0, prefix.size(), prefix) == 0 && f.key[prefix.size()] == '.')
      return true;
  return false;
}

// A key for a message: at most 80 characters of it (a key nested 15,000 deep is not echoed).
std::string shown_key(const std::string& key) {
  return key.size() <= 80 ? key : fmt::format("{}... ({} characters)", key.substr(0, 80), key.size());
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string suggestion(const std::string& key) {
  if (key == "nominal.N") return " (N is known exactly and shared: set plant.N)";
  const Field* best = nullptr;
  std::size_t best_d = 4;
  for (const Field& f : schema()) {
    const std::size_t d = edit_distance(key, f.key);
    if (d < best_d) best_d = d, best = &f;
  }
  return best ? fmt::format(" (did you mean {}?)", best->key) : std::string();
}

std::string format_real(double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep it a TOML float
  return s;
}

// Where each key came from: a line of the file, or a --set argument.
class Origins {
 public:
  explicit Origins(std::string file) : file_(std::move(file)) {}
  void from_file(const std::string& key, const toml::source_region& region) {
    // Tables made by --set have no place in the file.
    if (region.begin.line > 0) origin_[key] = fmt::format("{}:{}: ", file_, region.begin.line);
  }
  void from_set(const std::string& key, const std::string& argument) {
    origin_[key] = fmt::format("--set {}: ", argument);
  }
  std::string operator()(const std::string& key) const {
    // A waypoint's own key "trajectory.waypoints[2].q" has its list's origin.
    auto it = origin_.find(key.substr(0, key.find('[')));
    if (it == origin_.end()) it = origin_.find(key);
    return it == origin_.end() ? std::string() : it->second;
  }

 private:
  std::string file_;
  std::map<std::string, std::string> origin_;
};

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date or time";
  }
}

std::vector<Waypoint> read_waypoints(const toml::node& node, const std::string& where) {
  const toml::array* list = node.as_array();
  if (!list) throw InputError(fmt::format("{}trajectory.waypoints must be an array of tables {{ q, move, hold }}, got {}", where, type_name(node)));
  std::vector<Waypoint> out;
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string key = fmt::format("trajectory.waypoints[{}]", i);
    const toml::table* t = (*list)[i].as_table();
    if (!t) throw InputError(fmt::format("{}{} must be a table {{ q = rad, move = s, hold = s }}, got {}", where, key, type_name((*list)[i])));
    Waypoint wp;
    bool has_q = false, has_move = false;
    for (const auto& [name, value] : *t) {
      const std::string n(name.str());
      const std::optional<double> x = value.value<double>();
      if (!x || value.is_boolean()) throw InputError(fmt::format("{}{}.{} must be a number, got {}", where, key, n, type_name(value)));
      if (n == "q") wp.q = *x, has_q = true;
      else if (n == "move") wp.move = *x, has_move = true;
      else if (n == "hold") wp.hold = *x;
      else throw InputError(fmt::format("{}{}: unknown key {} (a waypoint has q, move, hold)", where, key, n));
    }
    if (!has_q || !has_move) throw InputError(fmt::format("{}{} needs q (rad) and move (s)", where, key));
    out.push_back(wp);
  }
  return out;
}

GainBounds read_bounds(const Field& f, const toml::node& node, const std::string& where) {
  if (node.is_number()) {
    const double v = *node.value<double>();
    return {v, v, true};
  }
  const toml::array* a = node.as_array();
  if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number())
    throw InputError(fmt::format("{}{} must be [lo, hi] or one number (fixed), got {}", where, f.key, type_name(node)));
  return {*(*a)[0].value<double>(), *(*a)[1].value<double>(), false};
}

void apply(Config& c, const Field& f, const toml::node& node, const std::string& where) {
  switch (f.type) {
    case FieldType::Real:
    case FieldType::OptionalReal: {
      if (f.type == FieldType::OptionalReal && node.is_string() && *node.value<std::string>() == "none") {
        f.optional_real(c).reset();
        break;
      }
      if (!node.is_number()) throw InputError(fmt::format("{}{} must be a number ({}), got {}", where, f.key, f.unit, type_name(node)));
      const double v = *node.value<double>();
      if (f.type == FieldType::OptionalReal) {
        f.optional_real(c) = v;
        break;
      }
      f.real(c) = v;
      break;
    }
    case FieldType::JointReal:
    case FieldType::JointBoolean: {
      const bool is_real = f.type == FieldType::JointReal;
      const int n = c.scenario.joints;
      auto set = [&](const toml::node& item, int j, const std::string& key) {
        if (is_real) {
          if (!item.is_number()) throw InputError(fmt::format("{}{} must be a number ({}), got {}", where, key, f.unit, type_name(item)));
          f.joint_real(c, j) = *item.value<double>();
        } else {
          if (!item.is_boolean()) throw InputError(fmt::format("{}{} must be true or false, got {}", where, key, type_name(item)));
          f.joint_boolean(c, j) = *item.value<bool>();
        }
      };
      if (const toml::array* a = node.as_array()) {
        if (static_cast<int>(a->size()) != n)
          throw InputError(fmt::format("{}{} must have plant.joints = {} value{} (one per joint, base outwards), got {}",
                                       where, f.key, n, n == 1 ? "" : "s", a->size()));
        for (int j = 0; j < n; ++j) set((*a)[static_cast<std::size_t>(j)], j, fmt::format("{}[{}]", f.key, j + 1));
      } else {
        for (int j = 0; j < kMaxJoints; ++j) set(node, j, f.key);
      }
      // The shared parameter (the gear ratio) is the nominal model's too.
      const std::size_t shared = param_with(kShared);
      if (f.key == "plant." + std::string(kParamInfo[shared].name))
        for (int j = 0; j < kMaxJoints; ++j)
          param(c.scenario.nominal[static_cast<std::size_t>(j)], shared) = param(c.scenario.plant[static_cast<std::size_t>(j)], shared);
      break;
    }
    case FieldType::Integer: {
      if (!node.is_integer()) throw InputError(fmt::format("{}{} must be an integer, got {}", where, f.key, type_name(node)));
      const long long v = *node.value<long long>();
      const auto [lo, hi] = f.integer_range;
      if (v < lo || v > hi) throw InputError(fmt::format("{}{} must be in [{}, {}], got {}", where, f.key, lo, hi, v));
      f.set_integer(c, v);
      break;
    }
    case FieldType::Boolean:
      if (!node.is_boolean()) throw InputError(fmt::format("{}{} must be true or false, got {}", where, f.key, type_name(node)));
      f.boolean(c) = *node.value<bool>();
      break;
    case FieldType::Choice: {
      const std::optional<std::string> v = node.is_string() ? node.value<std::string>() : std::nullopt;
      const auto it = v ? std::find(f.choices.begin(), f.choices.end(), *v) : f.choices.end();
      if (it == f.choices.end())
        throw InputError(fmt::format("{}{} must be one of {}, got {}", where, f.key, fmt::join(f.choices, ", "),
                                     v ? "\"" + *v + "\"" : type_name(node)));
      f.set_choice(c, static_cast<int>(it - f.choices.begin()));
      break;
    }
    case FieldType::Waypoints:
      c.scenario.trajectory.waypoints = read_waypoints(node, where);
      break;
    case FieldType::Bounds:
      f.bounds(c) = read_bounds(f, node, where);
      break;
    case FieldType::OptionalArray: {
      if (node.is_string() && *node.value<std::string>() == "none") {
        f.set_array(c, std::nullopt);
        break;
      }
      const toml::array* a = node.as_array();
      if (!a || a->size() != f.array_size)
        throw InputError(fmt::format("{}{} must be an array of {} numbers ({}), got {}", where, f.key, f.array_size, f.unit,
                                     a ? fmt::format("an array of {}", a->size()) : type_name(node)));
      std::vector<double> values;
      for (std::size_t i = 0; i < a->size(); ++i) {
        if (!(*a)[i].is_number())
          throw InputError(fmt::format("{}{}[{}] must be a number, got {}", where, f.key, i + 1, type_name((*a)[i])));
        values.push_back(*(*a)[i].value<double>());
      }
      f.set_array(c, values);
      break;
    }
  }
}

void apply_table(Config& s, const toml::table& table, const std::string& prefix, Origins& origins,
                 const std::map<std::string, std::string>& set_arguments) {
  for (const auto& [name, node] : table) {
    const std::string key = prefix.empty() ? std::string(name.str()) : prefix + "." + std::string(name.str());
    const Field* f = find_field(key);
    if (auto it = set_arguments.find(key); it != set_arguments.end()) origins.from_set(key, it->second);
    else origins.from_file(key, node.source());
    // Only the schema's sections are descended into: the depth is the schema's, whatever the input.
    if (!f && node.is_table() && is_section(key)) {
      apply_table(s, *node.as_table(), key, origins, set_arguments);
      continue;
    }
    if (!f)
      throw InputError(fmt::format("{}unknown key {}{}", origins(key), shown_key(key),
                                   key.size() <= 80 ? suggestion(key) : std::string()));
    apply(s, *f, node, origins(key));
  }
}

// Parses "KEY=VALUE": VALUE as a TOML value, or, when it is not one, as a bare string
// (so `--set simulation.integrator=cvode` needs no quotes).
std::pair<std::string, std::unique_ptr<toml::node>> parse_set(const std::string& argument) {
  const auto eq = argument.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(fmt::format("--set {}: expected KEY=VALUE", argument));
  std::string key = argument.substr(0, eq);
  const std::string text = argument.substr(eq + 1);
  key.erase(key.find_last_not_of(" \t") + 1);
  if (!find_field(key))  // before building a table as deep as the key (and before TOML parses VALUE)
    throw InputError(fmt::format("--set {}: unknown key {}{}", shown_key(argument), shown_key(key),
                                 key.size() <= 80 ? suggestion(key) : std::string()));
  try {
    toml::table t = toml::parse("v = " + text);
    if (t.size() == 1 && t.contains("v")) {
      std::unique_ptr<toml::node> node;
      t["v"].visit([&](auto& n) { node = std::make_unique<std::remove_cvref_t<decltype(n)>>(n); });
      return {key, std::move(node)};
    }
  } catch (const toml::parse_error&) {
  }
  const bool bare = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  if (!bare) throw InputError(fmt::format("--set {}: {} is not a TOML value", argument, text));
  return {key, std::make_unique<toml::value<std::string>>(text)};
}

void insert_at(toml::table& root, const std::string& key, std::unique_ptr<toml::node> node,
               const std::string& argument) {
  toml::table* t = &root;
  std::size_t start = 0;
  for (std::size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
    const std::string part = key.substr(start, dot - start);
    toml::node* child = t->get(part);
    if (!child) child = &t->insert_or_assign(part, toml::table{}).first->second;
    if (!child->is_table())
      throw InputError(fmt::format("--set {}: {} is a value, not a table", argument, key.substr(0, dot)));
    t = child->as_table();
  }
  node->visit([&](auto& n) { t->insert_or_assign(key.substr(start), std::move(n)); });
}

toml::table parse_text(const std::string& text, const std::string& name) {
  try {
    return toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", name, e.source().begin.line,
                                 e.source().begin.column, e.description()));
  }
}

toml::table parse_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot read the file", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_text(buffer.str(), path);
}

// The key's value as TOML; nullopt for an unset optional (not written).
std::optional<std::string> value_text(const Config& c, const Field& f) {
  Config copy = c;
  switch (f.type) {
    case FieldType::Real: return format_real(f.real(copy));
    case FieldType::OptionalReal: {
      const std::optional<double> v = f.optional_real(copy);
      if (!v) {  // explicit "none" where the default holds a value, so that the file reads back the same
        static Config defaults;
        return f.optional_real(defaults) ? std::optional<std::string>("\"none\"") : std::nullopt;
      }
      return format_real(*v);
    }
    case FieldType::Integer: return fmt::format("{}", f.get_integer(c));
    case FieldType::Boolean: return f.boolean(copy) ? "true" : "false";
    case FieldType::Choice: return fmt::format("\"{}\"", f.choices[static_cast<std::size_t>(f.get_choice(c))]);
    case FieldType::Waypoints: {
      std::vector<std::string> items;
      for (const Waypoint& w : c.scenario.trajectory.waypoints)
        items.push_back(fmt::format("{{ q = {}, move = {}, hold = {} }}", format_real(w.q), format_real(w.move), format_real(w.hold)));
      return fmt::format("[{}]", fmt::join(items, ", "));
    }
    case FieldType::Bounds: {
      // Unset: the box the config's controller searches (its own default, where it has the gain).
      GainBounds b = f.bounds(copy);
      if (b.is_default)
        for (const GainInfo& g : gains_of(c.scenario.controller))
          if ("tuning.bounds." + std::string(g.name) == f.key) b = c.tuning.effective_bounds(g);
      if (b.fixed) return format_real(b.lo);
      return fmt::format("[{}, {}]", format_real(b.lo), format_real(b.hi));
    }
    case FieldType::OptionalArray: {
      const std::optional<std::vector<double>> a = f.get_array(c);
      if (!a) return std::nullopt;  // the default is unset
      std::vector<std::string> items;
      for (double x : *a) items.push_back(format_real(x));
      return fmt::format("[{}]", fmt::join(items, ", "));
    }
    case FieldType::JointReal:
    case FieldType::JointBoolean: {
      // One value when every joint has it, else one per joint.
      std::vector<std::string> items;
      for (int j = 0; j < c.scenario.joints; ++j)
        items.push_back(f.type == FieldType::JointReal ? format_real(f.joint_real(copy, j))
                                                       : (f.joint_boolean(copy, j) ? "true" : "false"));
      if (std::all_of(items.begin(), items.end(), [&](const std::string& i) { return i == items.front(); })) return items.front();
      return fmt::format("[{}]", fmt::join(items, ", "));
    }
  }
  return "";
}

std::string type_text(const Field& f) {
  switch (f.type) {
    case FieldType::Real: return "real";
    case FieldType::OptionalReal: return "real (optional)";
    case FieldType::Bounds: return "[lo, hi] or real";
    case FieldType::OptionalArray: return fmt::format("array of {} reals (optional)", f.array_size);
    case FieldType::Integer: return "integer";
    case FieldType::Boolean: return "boolean";
    case FieldType::Choice: return fmt::format("{}", fmt::join(f.choices, " | "));
    case FieldType::Waypoints: return "array of tables";
    // Per-joint keys (plant.*, nominal.*, controller.*, trajectory.qi/qf) also take an array of
    // plant.joints values; the reference (docs/config.md) says so once.
    case FieldType::JointReal: return "real";
    case FieldType::JointBoolean: return "boolean";
  }
  return "";
}

// A bound on a metric (tuning constraint or robustness spec) that a run can meet: finite, not
// negative (every metric is >= 0), > 0 but for the overshoot (0 is a run without overshoot), and
// not below 1e-12 (no simulation in double precision meets it: the whole budget would be spent).
std::optional<std::string> bound_rule(std::size_t metric, double bound) {
  if (!std::isfinite(bound)) return fmt::format("must be finite, got {}", bound);
  const bool zero_ok = kMetricInfo[metric].name == "overshoot";
  if (bound < 0 || (bound == 0 && !zero_ok))
    return fmt::format("must be {} 0 (the metric is >= 0: no run can meet it), got {}", zero_ok ? ">=" : ">", bound);
  if (bound > 0 && bound < 1e-12)
    return fmt::format("must be 0 or >= 1e-12 (no simulation meets a bound of {}: the budget would be spent)", bound);
  return std::nullopt;
}

// Values the model accepts but that mean nothing, or that the user wrote and the run would ignore.
void validate_meaningful(const Scenario& sc, const Origins& where) {
  auto fail = [&](const std::string& key, const std::string& rule) {
    throw InputError(fmt::format("{}{} {}", where(key), key, rule));
  };
  // The simulator stops a run whose |q| exceeds 100 rad as diverged: a reference beyond 90 rad
  // (about 14 turns) would be reported as a divergence, or as nonsense when far beyond it.
  constexpr double kMaxAngle = 90.0;
  auto angle = [&](const std::string& key, double q) {
    if (!(std::abs(q) <= kMaxAngle))
      fail(key, fmt::format("must be within ±{:g} rad (the simulator stops runs beyond |q| = 100 rad as diverged), got {}",
                            kMaxAngle, q));
  };
  const TrajectorySpec& t = sc.trajectory;
  auto joint_key = [&](const char* key, int j) { return sc.joints == 1 ? std::string(key) : fmt::format("{}[{}]", key, j + 1); };
  for (int j = 0; j < sc.joints; ++j) angle(joint_key("trajectory.qi", j), t.qi[static_cast<std::size_t>(j)]);
  if (t.type == TrajectoryType::Waypoints) {
    for (std::size_t i = 0; i < t.waypoints.size(); ++i) angle(fmt::format("trajectory.waypoints[{}].q", i), t.waypoints[i].q);
  } else {
    for (int j = 0; j < sc.joints; ++j) angle(joint_key("trajectory.qf", j), t.qf[static_cast<std::size_t>(j)]);
    if (!t.waypoints.empty())
      fail("trajectory.waypoints", fmt::format("are set but trajectory.type is \"{}\", which ignores them: set trajectory.type "
                                               "= \"waypoints\" or remove them", to_string(t.type)));
  }
  // Noise beyond the current limit measures nothing but noise.
  if (!(sc.sensors.current_noise_std <= sc.drive.Imax))
    fail("sensors.current_noise_std", fmt::format("must be <= drive.Imax = {} A (noise beyond the current limit), got {}",
                                                  sc.drive.Imax, sc.sensors.current_noise_std));
}

// eta is at most 1: an uncertainty range that would draw it above 1 is the range's fault, not the
// nominal value's (the draws would otherwise be refused as "plant.eta must be <= 1").
void validate_efficiency_range(const Config& c, const Origins& where) {
  const std::size_t i = param_index("eta");
  if (i >= kParamInfo.size()) return;
  const ParamUncertainty& p = c.uncertainty.params[i];
  if (!(p.range > 0)) return;
  const std::string key = "uncertainty.eta.range";
  double eta = 0.0;  // the highest of the joints'
  for (int j = 0; j < c.scenario.joints; ++j) eta = std::max(eta, c.scenario.nominal[static_cast<std::size_t>(j)].*kParamInfo[i].member);
  if (p.distribution == Distribution::LogNormal)
    throw InputError(fmt::format("{}{} with a lognormal error is unbounded above, but eta <= 1: use a uniform or normal "
                                 "error", where(key), key));
  if (eta * (1 + p.range) > 1)
    throw InputError(fmt::format("{}{} = {} draws eta up to nominal.eta × (1 + range) = {:.4g}, above 1 (an efficiency): "
                                 "use a range <= {:.4g}", where(key), key, p.range, eta * (1 + p.range), 1 / eta - 1));
}

void validate_robustness(const RobustnessSpec& r, const Origins& where) {
  auto fail = [&](const std::string& key, const std::string& rule) {
    throw InputError(fmt::format("{}{} {}", where(key), key, rule));
  };
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i)
    if (r.spec[i])
      if (const auto rule = bound_rule(i, *r.spec[i])) fail("spec." + std::string(kMetricInfo[i].name), *rule);
  if (!(r.margin_limit > 0 && r.margin_limit < 1))
    fail("robustness.margin_limit", fmt::format("must be in (0, 1) (a relative error; 1 would zero a parameter), got {}", r.margin_limit));
}

void validate_tuning(const TuningSpec& t, const Origins& where) {
  auto fail = [&](const std::string& key, const std::string& rule) {
    throw InputError(fmt::format("{}{} {}", where(key), key, rule));
  };
  bool any_weight = false;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    const std::string key = "tuning.cost." + std::string(kMetricInfo[i].name);
    if (!std::isfinite(t.weights[i]) || t.weights[i] < 0) fail(key, fmt::format("must be a finite weight >= 0, got {}", t.weights[i]));
    any_weight = any_weight || t.weights[i] > 0;
    if (t.constraints[i])
      if (const auto rule = bound_rule(i, *t.constraints[i])) fail("tuning.constraints." + std::string(kMetricInfo[i].name), *rule);
  }
  if (!any_weight) fail("tuning.cost", "needs at least one weight > 0");
  if (t.loop.phase_margin_deg && !(*t.loop.phase_margin_deg > 0 && *t.loop.phase_margin_deg < 180))
    fail("tuning.constraints.phase_margin_deg", fmt::format("must be in (0, 180) deg, got {}", *t.loop.phase_margin_deg));
  if (t.loop.gain_margin && !(*t.loop.gain_margin > 1 && std::isfinite(*t.loop.gain_margin)))
    fail("tuning.constraints.gain_margin", fmt::format("must be a finite number > 1, got {}", *t.loop.gain_margin));
  if (t.loop.Ms && *t.loop.Ms != 0 && !(*t.loop.Ms >= 1 && std::isfinite(*t.loop.Ms)))
    fail("tuning.constraints.Ms", fmt::format("must be 0 or \"none\" (no bound) or a finite number >= 1 (Ms is never below 1 "
                                              "at high frequency), got {}", *t.loop.Ms));
  for (std::size_t i = 0; i < bound_gains().size(); ++i) {
    const GainBounds& b = t.bounds[i];
    const std::string key = "tuning.bounds." + std::string(bound_gains()[i].name);
    if (!std::isfinite(b.lo) || !std::isfinite(b.hi) || b.lo < 0)
      fail(key, fmt::format("must be finite and >= 0, got [{}, {}]", b.lo, b.hi));
    if (!b.fixed && !(b.lo < b.hi)) fail(key, fmt::format("must have lo < hi, got [{}, {}]", b.lo, b.hi));
  }
  if (!(t.time_limit > 0)) fail("tuning.time_limit", fmt::format("must be > 0, got {}", t.time_limit));
  if (!(t.xtol_rel >= 0)) fail("tuning.xtol_rel", fmt::format("must be >= 0, got {}", t.xtol_rel));
  if (!(t.ftol_rel >= 0)) fail("tuning.ftol_rel", fmt::format("must be >= 0, got {}", t.ftol_rel));
  if (!(t.penalty_weight > 0)) fail("tuning.penalty_weight", fmt::format("must be > 0, got {}", t.penalty_weight));
  if (!(t.bound_margin > 0) || !std::isfinite(t.bound_margin))
    fail("tuning.bound_margin", fmt::format("must be finite and > 0, got {}", t.bound_margin));
  if (t.global_algorithm == "none" && t.local_algorithm == "none")
    fail("tuning.local_algorithm", "cannot be \"none\" when tuning.global_algorithm is \"none\" too");
  if (t.global_algorithm != "none" && t.global_evaluations < 1)
    fail("tuning.global_evaluations", "must be >= 1 when there is a global stage");
  if (t.local_algorithm != "none" && t.local_evaluations < 1)
    fail("tuning.local_evaluations", "must be >= 1 when there is a local stage");
}

void validate_uncertainty(const UncertaintySpec& u, const Origins& where) {
  auto fail = [&](const std::string& key, const std::string& rule) {
    throw InputError(fmt::format("{}{} {}", where(key), key, rule));
  };
  for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
    if (kParamInfo[i].has(kShared) || kParamInfo[i].has(kArmOnly)) continue;
    const ParamUncertainty& p = u.params[i];
    const std::string key = "uncertainty." + std::string(kParamInfo[i].name) + ".range";
    if (!std::isfinite(p.range) || p.range < 0) fail(key, fmt::format("must be >= 0, got {}", p.range));
    if (p.distribution != Distribution::LogNormal && p.range >= 1)
      fail(key, fmt::format("must be < 1 for a {} error (the parameter must stay positive), got {}",
                            to_string(p.distribution), p.range));
  }
  if (!(u.cvar_alpha > 0 && u.cvar_alpha <= 1)) fail("uncertainty.cvar_alpha", fmt::format("must be in (0, 1], got {}", u.cvar_alpha));
  if (u.set == ScenarioSet::Corners && u.varied().size() > 12)
    fail("uncertainty.set", fmt::format("\"corners\" takes at most 12 varied parameters (2^12 corners), got {}", u.varied().size()));
}

}  // namespace

std::array<double, kMetricInfo.size()> TuningSpec::default_weights() {
  std::array<double, kMetricInfo.size()> w{};
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    if (kMetricInfo[i].name == "itae_theta") w[i] = 1.0;
    if (kMetricInfo[i].name == "tv_voltage") w[i] = 1e-6;
  }
  return w;
}

std::optional<std::array<double, kMetricInfo.size()>> TuningSpec::named_weights(std::string_view name) {
  if (name == "motor") return default_weights();
  if (name != "link") return std::nullopt;
  std::array<double, kMetricInfo.size()> w{};
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    if (kMetricInfo[i].name == "itae_q") w[i] = 1.0;
    if (kMetricInfo[i].name == "tv_voltage") w[i] = 1e-6;
  }
  return w;
}

std::array<std::optional<double>, kMetricInfo.size()> RobustnessSpec::default_spec() {
  std::array<std::optional<double>, kMetricInfo.size()> s{};
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    const std::string_view n = kMetricInfo[i].name;
    if (n == "max_abs_e_q") s[i] = 0.08;
    if (n == "itae_theta") s[i] = 5e-4;
    if (n == "peak_current") s[i] = 8.0;
    if (n == "tv_voltage") s[i] = 500.0;
  }
  return s;
}

std::vector<GainBounds> TuningSpec::default_bounds() {
  std::vector<GainBounds> b;
  for (const GainInfo& g : bound_gains()) b.push_back({g.default_lo, g.default_hi, false, true});
  return b;
}

GainBounds TuningSpec::effective_bounds(const GainInfo& g) const {
  const GainBounds& b = bounds[bound_index(g.name)];
  return b.is_default ? GainBounds{g.default_lo, g.default_hi, false, true} : b;
}

Config load_from(toml::table root, const std::optional<std::string>& path, const std::vector<std::string>& sets);

Config load_config(const std::optional<std::string>& path, const std::vector<std::string>& sets) {
  return load_from(path ? parse_file(*path) : toml::table{}, path, sets);
}

Config load_config_text(const std::string& text, const std::string& name, const std::vector<std::string>& sets) {
  return load_from(parse_text(text, name), name, sets);
}

Config load_from(toml::table root, const std::optional<std::string>& path, const std::vector<std::string>& sets) {
  std::map<std::string, std::string> set_arguments;
  for (const std::string& argument : sets) {
    auto [key, node] = parse_set(argument);
    insert_at(root, key, std::move(node), argument);
    set_arguments[key] = argument;
  }
  Config c;
  Origins origins(path.value_or("(defaults)"));
  // plant.joints first: the per-joint arrays are checked against it, wherever it stands.
  if (const toml::table* plant = root["plant"].as_table()) {
    if (const toml::node* joints = plant->get("joints")) {
      toml::table only;
      only.insert("joints", *joints);
      toml::table wrapper;
      wrapper.insert("plant", std::move(only));
      apply_table(c, wrapper, "", origins, set_arguments);
    }
  }
  apply_table(c, root, "", origins, set_arguments);
  validate(c.scenario, std::cref(origins));
  validate_meaningful(c.scenario, origins);
  validate_tuning(c.tuning, origins);
  validate_uncertainty(c.uncertainty, origins);
  validate_efficiency_range(c, origins);
  validate_robustness(c.robustness, origins);
  return c;
}

Scenario load_scenario(const std::optional<std::string>& path, const std::vector<std::string>& sets) {
  return load_config(path, sets).scenario;
}

std::string to_toml(const Config& c, const std::vector<std::string>& header, bool with_comments) {
  std::string out;
  for (const std::string& line : header) out += "# " + line + "\n";
  std::string section;
  for (const Field& f : schema()) {
    const auto dot = f.key.rfind('.');
    const std::string table = f.key.substr(0, dot);
    if (table != section) {
      out += fmt::format("{}[{}]\n", out.empty() ? "" : "\n", table);
      section = table;
    }
    const std::optional<std::string> value = value_text(c, f);
    if (!value && !with_comments) continue;
    // An unset optional key is shown commented out, so that the file lists every key.
    const std::string line = value ? fmt::format("{} = {}", f.key.substr(dot + 1), *value)
                                   : fmt::format("# {} = (unset)", f.key.substr(dot + 1));
    if (with_comments) {
      const std::string unit = f.unit.empty() || f.unit == "1" ? "" : "[" + f.unit + "] ";
      out += fmt::format("{:<28} # {}{}\n", line, unit, f.meaning);
    } else {
      out += line + "\n";
    }
  }
  return out;
}

std::string to_toml(const Scenario& s, const std::vector<std::string>& header, bool with_comments) {
  Config c;
  c.scenario = s;
  return to_toml(c, header, with_comments);
}

std::vector<KeyDoc> config_keys() {
  std::vector<KeyDoc> out;
  const Config defaults;
  for (const Field& f : schema())
    out.push_back({f.key, type_text(f), f.unit, value_text(defaults, f).value_or("(none)"), f.meaning});
  return out;
}

}  // namespace fjtune
