// The sampled closed loop: see include/fjtune/simulator.hpp and docs/model.md sections 4-6 and 8.
#include "fjtune/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "fjtune/error.hpp"
#include "simulate_joints.hpp"

namespace fjtune {
Metrics aggregate_joints(const std::vector<Metrics>& joints) {
  if (joints.size() == 1) return joints.front();
  Metrics a;
  for (const Metrics& m : joints) {
    a.iae_q += m.iae_q;
    a.ise_q += m.ise_q;
    a.itae_q += m.itae_q;
    a.itae_theta += m.itae_theta;
    a.tv_voltage += m.tv_voltage;
    a.copper_energy += m.copper_energy;
    a.max_abs_e_q = std::max(a.max_abs_e_q, m.max_abs_e_q);
    a.overshoot = std::max(a.overshoot, m.overshoot);
    a.settling_time = std::max(a.settling_time, m.settling_time);
    a.peak_current = std::max(a.peak_current, m.peak_current);
    a.peak_voltage = std::max(a.peak_voltage, m.peak_voltage);
    a.residual_vibration = std::max(a.residual_vibration, m.residual_vibration);  // the joint that shakes most
    if (std::abs(m.final_e_q) > std::abs(a.final_e_q)) a.final_e_q = m.final_e_q;
    a.rms_current += m.rms_current * m.rms_current;  // every joint has the same samples: pooled
  }
  a.rms_current = std::sqrt(a.rms_current / static_cast<double>(joints.size()));
  return a;
}

SimResult simulate(const Scenario& sc, const RunOptions& options) {
  validate(sc);
  return with_chain_length(sc.joints, [&](auto nj) { return simulate_joints<nj()>(sc, options); });
}

std::string to_string(RunStatus s) {
  switch (s) {
    case RunStatus::Ok: return "ok";
    case RunStatus::Diverged: return "diverged";
    case RunStatus::Failed: return "failed";
  }
  return "?";
}

}  // namespace fjtune
