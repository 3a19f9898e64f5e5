// Scenario validation: every rule a run needs, each naming its key.
#include "fjtune/scenario.hpp"

#include <fmt/format.h>

#include <cmath>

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
  void finite(const std::string& key, double v) const {
    if (!std::isfinite(v)) fail(key, "finite", v);
  }
  void positive(const std::string& key, double v) const {
    finite(key, v);
    if (!(v > 0)) fail(key, "> 0", v);
  }
  void non_negative(const std::string& key, double v) const {
    finite(key, v);
    if (!(v >= 0)) fail(key, ">= 0", v);
  }

 private:
  std::string prefix(const std::string& key) const { return where_ ? where_(key) : ""; }
  const std::function<std::string(const std::string&)>& where_;
};

void check_params(const Checker& c, const std::string& section, const PlantParams<double>& p,
                  bool nominal) {
  auto key = [&](const char* name) { return section + "." + name; };
  c.positive(key("R"), p.R);
  c.positive(key("L"), p.L);
  c.positive(key("Jm"), p.Jm);
  c.non_negative(key("m1"), p.m1);
  c.non_negative(key("l1"), p.l1);
  c.positive(key("J1"), p.J1);
  c.positive("plant.N", p.N);
  c.positive(key("eta"), p.eta);
  if (p.eta > 1) c.fail(key("eta"), "<= 1 (an efficiency)", p.eta);
  c.non_negative(key("f"), p.f);
  // The controllers divide by the nominal torque constant; a true Kt of 0 (no motor torque)
  // is a legitimate experiment.
  if (nominal) c.positive(key("Kt"), p.Kt); else c.non_negative(key("Kt"), p.Kt);
  c.non_negative(key("KE"), p.KE);
  c.positive(key("K"), p.K);
  c.non_negative(key("Ds"), p.Ds);
  c.non_negative(key("b1"), p.b1);
}

}  // namespace

long Scenario::sample_count() const { return std::lround(simulation.t_end / simulation.Ts); }

void validate(const Scenario& s, const std::function<std::string(const std::string&)>& where) {
  const Checker c(where);
  check_params(c, "plant", s.plant, false);
  check_params(c, "nominal", s.nominal, true);
  if (s.nominal.N != s.plant.N) c.fail("nominal.N", "is shared with plant.N and cannot differ");

  c.positive("drive.Vdc", s.drive.Vdc);
  c.positive("drive.Imax", s.drive.Imax);

  const SimulationOptions& sim = s.simulation;
  c.positive("simulation.Ts", sim.Ts);
  c.positive("simulation.t_end", sim.t_end);
  if (sim.Ts > sim.t_end) c.fail("simulation.Ts", "<= simulation.t_end", sim.Ts);
  if (sim.t_end / sim.Ts > 2e9) c.fail("simulation.t_end", "<= 2e9 samples of simulation.Ts", sim.t_end);
  if (sim.n_sub < 1) c.fail("simulation.n_sub", ">= 1", sim.n_sub);

  const TrajectorySpec& tr = s.trajectory;
  c.finite("trajectory.qi", tr.qi);
  c.finite("trajectory.qf", tr.qf);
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

  c.non_negative("controller.pi.kp_theta", s.pi.kp_theta);
  c.non_negative("controller.pi.kp_omega", s.pi.kp_omega);
  c.non_negative("controller.pi.ki_omega", s.pi.ki_omega);
  c.non_negative("controller.smc.K1", s.smc.K1);
  c.non_negative("controller.smc.Ks", s.smc.Ks);
  c.non_negative("controller.smc.phi", s.smc.phi);

  const SensorOptions& se = s.sensors;
  c.non_negative("sensors.motor_counts", se.motor_counts);
  c.non_negative("sensors.link_counts", se.link_counts);
  c.positive("sensors.speed_filter_hz", se.speed_filter_hz);
  c.non_negative("sensors.current_noise_std", se.current_noise_std);
  c.non_negative("sensors.speed_noise_std", se.speed_noise_std);
  c.non_negative("experiment.prbs_amplitude", s.experiment.prbs_amplitude);
  c.positive("experiment.prbs_period", s.experiment.prbs_period);
}

double& gain(Scenario& s, const GainInfo& g) {
  if (g.name == "kp_theta") return s.pi.kp_theta;
  if (g.name == "kp_omega") return s.pi.kp_omega;
  if (g.name == "ki_omega") return s.pi.ki_omega;
  if (g.name == "K1") return s.smc.K1;
  if (g.name == "Ks") return s.smc.Ks;
  return s.smc.phi;
}

double gain(const Scenario& s, const GainInfo& g) { return gain(const_cast<Scenario&>(s), g); }

std::vector<GainInfo> gains_of(ControllerKind c) {
  std::vector<GainInfo> out;
  for (const GainInfo& g : kGainInfo)
    if (g.controller == c) out.push_back(g);
  return out;
}

std::string to_string(IntegratorKind k) { return k == IntegratorKind::Cvode ? "cvode" : "rk4"; }
std::string to_string(ControllerKind k) { return k == ControllerKind::Smc ? "smc" : "pi"; }
std::string to_string(SpeedSensing s) {
  return s == SpeedSensing::EncoderDifference ? "encoder_difference" : "ideal";
}

}  // namespace fjtune
