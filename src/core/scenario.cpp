// Scenario validation: every rule a run needs, each naming its key.
#include "fjtune/scenario.hpp"

#include <numbers>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>

#include <fmt/ranges.h>

#include "fjtune/error.hpp"

namespace fjtune {
namespace {

class Checker {
 public:
  explicit Checker(const std::function<std::string(const std::string&)>& where) : where_(where) {}

  [[noreturn]] void fail(const std::string& key, const std::string& rule, double got) const {
    throw InputError(fmt::format("{}{} must be {}, got {}", prefix(key), key, rule, got));
  }
  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    throw InputError(fmt::format("{}{} {}", prefix(key), key, message));
  }
  // The key is a view, made a string only to fail: passing checks allocate nothing.
  void finite(std::string_view key, double v) const {
    if (!std::isfinite(v)) fail(std::string(key), "finite", v);
  }
  void positive(std::string_view key, double v) const {
    finite(key, v);
    if (!(v > 0)) fail(std::string(key), "> 0", v);
  }
  void non_negative(std::string_view key, double v) const {
    finite(key, v);
    if (!(v >= 0)) fail(std::string(key), ">= 0", v);
  }

 private:
  std::string prefix(const std::string& key) const { return where_ ? where_(key) : ""; }
  const std::function<std::string(const std::string&)>& where_;
};

// "plant.K" for one joint, "plant.K[2]" for joint 2 of an arm (1-based, as in the config).
std::string joint_key(const std::string& section, std::string_view name, int j, int n) {
  return n == 1 ? fmt::format("{}.{}", section, name) : fmt::format("{}.{}[{}]", section, name, j + 1);
}

// Every parameter's rule, from the one table (params.hpp).
void check_params(const Checker& c, const std::string& section, const PlantParams<double>& p, int j, int n) {
  for (const ParamInfo& info : kParamInfo) {
    if (info.has(kShared) && section != "plant") continue;  // checked as plant's
    const double v = p.*info.member;
    const std::string key = info.has(kShared) ? joint_key("plant", info.name, j, n) : joint_key(section, info.name, j, n);
    c.finite(key, v);
    if (!satisfies(info.rule, v)) c.fail(key, std::string(broken_rule(info.rule, v)), v);
  }
  // A gear ratio beyond 1e6 is no gearbox: its products overflow the motor-side angles.
  const std::size_t iN = param_with(kShared);
  if (p.*kParamInfo[iN].member > 1e6) c.fail(joint_key("plant", kParamInfo[iN].name, j, n), "<= 1e6 (a gear ratio)", p.*kParamInfo[iN].member);
  // docs/model.md section 8: link k >= 2 pivots about its joint with its centre of mass at lc.
  if (j >= 1 && p.J1 < p.m1 * p.l1 * p.l1)
    c.fail(joint_key(section, "J1", j, n),
           fmt::format(">= m1 l1^2 = {} (the inertia about the joint of link {}, mass {} kg at {} m)",
                       p.m1 * p.l1 * p.l1, j + 1, p.m1, p.l1),
           p.J1);
}

template <class C>
void check_gains(const Checker& ch, const Scenario& s) {
  for (int j = 0; j < s.joints; ++j)
    for (const auto& g : C::kGains)
      ch.non_negative(s.joints == 1 ? fmt::format("controller.{}.{}", C::kName, g.name)
                                    : fmt::format("controller.{}.{}[{}]", C::kName, g.name, j + 1),
                      s.gains_of<C>(j).*g.member);
}

}  // namespace

Scenario dc_equivalent(const Scenario& s) {
  Scenario dc = s;
  if (!s.bldc.enabled) return dc;
  dc.plant[0] = dc_equivalent(s.bldc, s.plant[0]);
  dc.bldc.enabled = false;
  return dc;
}

long Scenario::sample_count() const { return std::lround(simulation.t_end / simulation.Ts); }

void validate(const Scenario& s, const std::function<std::string(const std::string&)>& where) {
  const Checker c(where);
  if (s.joints < 1 || s.joints > kMaxJoints) c.fail("plant.joints", fmt::format("in [1, {}]", kMaxJoints), s.joints);
  const std::size_t shared = param_with(kShared);
  for (int j = 0; j < s.joints; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    check_params(c, "plant", s.plant[jj], j, s.joints);
    check_params(c, "nominal", s.nominal[jj], j, s.joints);
    if (param(s.nominal[jj], shared) != param(s.plant[jj], shared))
      c.fail(joint_key("nominal", kParamInfo[shared].name, j, s.joints),
             fmt::format("is shared with plant.{} and cannot differ", kParamInfo[shared].name));
  }

  c.positive("drive.Vdc", s.drive.Vdc);
  c.positive("drive.Imax", s.drive.Imax);

  const SimulationOptions& sim = s.simulation;
  c.positive("simulation.Ts", sim.Ts);
  c.positive("simulation.t_end", sim.t_end);
  if (sim.Ts > sim.t_end) c.fail("simulation.Ts", "<= simulation.t_end", sim.Ts);
  if (sim.t_end / sim.Ts > 2e9) c.fail("simulation.t_end", "<= 2e9 samples of simulation.Ts", sim.t_end);
  if (sim.n_sub < 1) c.fail("simulation.n_sub", ">= 1", sim.n_sub);

  const TrajectorySpec& tr = s.trajectory;
  for (int j = 0; j < s.joints; ++j) {
    c.finite(s.joints == 1 ? "trajectory.qi" : fmt::format("trajectory.qi[{}]", j + 1), tr.qi[static_cast<std::size_t>(j)]);
    c.finite(s.joints == 1 ? "trajectory.qf" : fmt::format("trajectory.qf[{}]", j + 1), tr.qf[static_cast<std::size_t>(j)]);
  }
  if (s.joints > 1 && tr.type == TrajectoryType::Waypoints)
    c.fail("trajectory.type", "cannot be \"waypoints\" for an arm (plant.joints > 1): each joint moves on its own cubic or quintic");
  if (s.joints > 1)
    for_each_controller([&](auto tag) {
      using C = typename decltype(tag)::type;
      for (int j = 0; j < s.joints; ++j)
        if (s.gains_of<C>(j).deflection_comp)
          c.fail(fmt::format("controller.{}.deflection_comp", C::kName), "is for one joint only (plant.joints = 1)");
    });
  if (tr.type == TrajectoryType::Waypoints) {
    if (tr.waypoints.empty()) c.fail("trajectory.waypoints", "must hold at least one waypoint when trajectory.type = \"waypoints\"");
    for (std::size_t i = 0; i < tr.waypoints.size(); ++i) {
      const std::string key = fmt::format("trajectory.waypoints[{}]", i);
      c.finite(key + ".q", tr.waypoints[i].q);
      c.positive(key + ".move", tr.waypoints[i].move);
      c.non_negative(key + ".hold", tr.waypoints[i].hold);
    }
    if (tr.motion_end() > sim.t_end)
      c.fail("trajectory.waypoints", fmt::format("must end by simulation.t_end = {} s, but the last move ends at {} s", sim.t_end, tr.motion_end()));
  } else {
    c.positive("trajectory.tf", tr.tf);
    if (tr.tf > sim.t_end) c.fail("trajectory.tf", fmt::format("<= simulation.t_end = {}", sim.t_end), tr.tf);
  }

  c.positive("current_loop.bandwidth_hz", s.current_loop.bandwidth_hz);
  const double nyquist = 0.5 / sim.Ts;
  if (s.current_loop.bandwidth_hz >= nyquist)
    c.fail("current_loop.bandwidth_hz", fmt::format("< the Nyquist frequency 1/(2 Ts) = {} Hz", nyquist), s.current_loop.bandwidth_hz);

  for_each_controller([&](auto tag) { check_gains<typename decltype(tag)::type>(c, s); });
  // The link-side laws (docs/model.md section 12) on an arm: their arm forms (12.9), kArmReference;
  // a law without one (none of the registry's today) is for one joint.
  visit_controller(s.controller, [&](auto tag) {
    using C = typename decltype(tag)::type;
    if (!kRunsOnArm<C> && s.joints > 1)
      c.fail("controller.type", fmt::format("\"{}\" is for one joint only (plant.joints = 1): its arm form (docs/model.md "
                                            "section 12.9) is not implemented", C::kName));
  });
  {
    const StateFeedback::Gains& g = s.gains_of<StateFeedback>();
    if (g.k) {
      for (std::size_t i = 0; i < g.k->size(); ++i) c.finite(fmt::format("controller.sfb.k[{}]", i + 1), (*g.k)[i]);
    } else {
      c.positive("controller.sfb.r", g.r);
    }
    if (g.design_q) c.finite("controller.sfb.design_q", *g.design_q);
    // In an arm the design is at the arm's targets, joint by joint (12.9); these keys are of one joint.
    const bool arm_sfb = s.joints > 1 && s.controller == kind_of<StateFeedback>();
    if (arm_sfb && g.design_q)
      c.fail("controller.sfb.design_q", "is for one joint only (plant.joints = 1): an arm's sfb is designed at trajectory.qf "
                                        "(docs/model.md section 12.9)");
    if (arm_sfb && g.k)
      c.fail("controller.sfb.k", "is for one joint only (plant.joints = 1): an arm's sfb gains come from each joint's LQR "
                                 "(docs/model.md section 12.9)");
  }

  const SensorOptions& se = s.sensors;
  c.non_negative("sensors.motor_counts", se.motor_counts);
  c.non_negative("sensors.link_counts", se.link_counts);
  c.positive("sensors.speed_filter_hz", se.speed_filter_hz);
  c.positive("sensors.link_speed_hz", se.link_speed_hz);
  c.non_negative("sensors.current_noise_std", se.current_noise_std);
  c.non_negative("sensors.speed_noise_std", se.speed_noise_std);
  c.positive("sensors.current_gain", se.current_gain);
  c.finite("sensors.current_offset", se.current_offset);
  if (se.current_delay < 0 || se.current_delay > SensorOptions::kMaxCurrentDelay)
    c.fail("sensors.current_delay", fmt::format("in [0, {}] samples", SensorOptions::kMaxCurrentDelay), se.current_delay);
  c.non_negative("experiment.prbs_amplitude", s.experiment.prbs_amplitude);
  c.positive("experiment.prbs_period", s.experiment.prbs_period);

  const LinkDisturbance& d = s.disturbance;
  c.non_negative("disturbance.step_time", d.step_time);
  c.finite("disturbance.step_amplitude", d.step_amplitude);
  c.finite("disturbance.sine_amplitude", d.sine_amplitude);
  c.non_negative("disturbance.sine_frequency", d.sine_frequency);
  c.non_negative("disturbance.sine_start", d.sine_start);
  if (d.joint < 1 || d.joint > s.joints) c.fail("disturbance.joint", fmt::format("in [1, plant.joints = {}]", s.joints), d.joint);
  if (d.sine_frequency >= nyquist)
    c.fail("disturbance.sine_frequency", fmt::format("< the Nyquist frequency 1/(2 Ts) = {} Hz", nyquist), d.sine_frequency);
  if (d.step_amplitude != 0.0 && d.step_time > sim.t_end)
    c.fail("disturbance.step_time", fmt::format("<= simulation.t_end = {} s (a later step never acts)", sim.t_end), d.step_time);
  if (d.sine_amplitude != 0.0 && d.sine_start > sim.t_end)
    c.fail("disturbance.sine_start", fmt::format("<= simulation.t_end = {} s (a later sinusoid never acts)", sim.t_end), d.sine_start);

  // docs/model.md section 11: the three-phase drive; none of its keys matters when it is off.
  if (s.bldc.enabled) {
    const BldcMachine& b = s.bldc;
    const InverterOptions& in = s.inverter;
    if (s.joints != 1) c.fail("plant.bldc.enabled", "is for one joint only (plant.joints = 1)");
    if (sim.integrator != IntegratorKind::Rk4)
      c.fail("simulation.integrator", "must be \"rk4\" with plant.bldc.enabled (the drive switches on a fine grid of drive.n_fast steps)");
    if (sim.n_sub != 1)
      c.fail("simulation.n_sub", "must be 1 with plant.bldc.enabled (the step is Ts / drive.n_fast)", sim.n_sub);
    if (d.active()) c.fail("disturbance", "is not modelled with plant.bldc.enabled (a load torque on the three-phase plant is not implemented)");
    if (b.p < 1) c.fail("plant.bldc.p", ">= 1", b.p);
    if (b.Rph) c.positive("plant.bldc.Rph", *b.Rph);
    if (b.ke_ph) c.positive("plant.bldc.ke_ph", *b.ke_ph);
    if (b.kt_ph) c.positive("plant.bldc.kt_ph", *b.kt_ph);
    c.finite("plant.bldc.M", b.M);
    const BldcResolved r = resolve(b, s.plant[0]);
    if (!(r.Lp > 0))
      c.fail(b.Ls ? "plant.bldc.Ls" : "plant.bldc.M", fmt::format("must leave Ls - M > 0 (Ls = {}, M = {})", r.Lp + b.M, b.M));
    if (!(b.flat_width >= 0 && b.flat_width <= std::numbers::pi)) c.fail("plant.bldc.flat_width", "in [0, pi]", b.flat_width);
    c.finite("plant.bldc.hall_offset", b.hall_offset);
    c.positive("drive.band", in.band);
    if (in.n_fast < 1) c.fail("drive.n_fast", ">= 1", in.n_fast);
    if (in.dead_steps < 0) c.fail("drive.dead_steps", ">= 0", in.dead_steps);
    if (in.dead_steps > 0 && in.current_control == CurrentControl::Averaged)
      c.fail("drive.dead_steps", "must be 0 with drive.current_control = \"averaged\" (the averaged inverter has no dead time)", in.dead_steps);
  }
}

const std::vector<GainInfo>& all_gains() {
  static const std::vector<GainInfo> gains = [] {
    std::vector<GainInfo> v;
    for_each_controller([&](auto tag) {
      using C = typename decltype(tag)::type;
      const typename C::Gains defaults{};
      for (std::size_t i = 0; i < C::kGains.size(); ++i) {
        const auto& g = C::kGains[i];
        const double d = defaults.*g.member;
        v.push_back({kind_of<C>(), i, g.name, g.unit, g.meaning, d, g.lo, g.hi});
      }
    });
    return v;
  }();
  return gains;
}

std::vector<GainInfo> gains_of(ControllerKind c) {
  std::vector<GainInfo> out;
  for (const GainInfo& g : all_gains())
    if (g.controller == c) out.push_back(g);
  return out;
}

const std::vector<GainInfo>& bound_gains() {
  static const std::vector<GainInfo> unique = [] {
    std::vector<GainInfo> v;
    for (const GainInfo& g : all_gains())
      if (std::none_of(v.begin(), v.end(), [&](const GainInfo& u) { return u.name == g.name; })) v.push_back(g);
    return v;
  }();
  return unique;
}

std::size_t bound_index(std::string_view name) {
  const auto& b = bound_gains();
  for (std::size_t i = 0; i < b.size(); ++i)
    if (b[i].name == name) return i;
  return b.size();
}

double& gain(Scenario& s, const GainInfo& g, int j) {
  return visit_controller(g.controller, [&](auto tag) -> double& {
    using C = typename decltype(tag)::type;
    return s.gains_of<C>(j).*C::kGains[g.index].member;
  });
}

double gain(const Scenario& s, const GainInfo& g, int j) { return gain(const_cast<Scenario&>(s), g, j); }

std::vector<std::string> controller_names() {
  std::vector<std::string> names;
  for_each_controller([&](auto tag) { names.emplace_back(decltype(tag)::type::kName); });
  return names;
}

ControllerKind controller_kind(std::string_view name, std::string_view where) {
  std::optional<ControllerKind> found;
  for_each_controller([&](auto tag) {
    using C = typename decltype(tag)::type;
    if (C::kName == name) found = kind_of<C>();
  });
  if (!found)
    throw InputError(fmt::format("{}unknown controller '{}' (one of {})", where, name, fmt::join(controller_names(), ", ")));
  return *found;
}

std::string display_name(ControllerKind k) {
  return visit_controller(k, [](auto tag) { return std::string(decltype(tag)::type::kDisplayName); });
}

std::string to_string(IntegratorKind k) { return k == IntegratorKind::Cvode ? "cvode" : "rk4"; }
std::string to_string(ControllerKind k) {
  return visit_controller(k, [](auto tag) { return std::string(decltype(tag)::type::kName); });
}
std::string to_string(SpeedSensing s) {
  return s == SpeedSensing::EncoderDifference ? "encoder_difference" : "ideal";
}

}  // namespace fjtune
