#pragma once
// The sampled closed loop of docs/model.md section 4: at each t_k = k Ts, k = 0 … n, measure,
// evaluate the references, compute T* and V_k, hold V_k over [t_k, t_k+1) while the plant is
// integrated (RK4 with n_sub substeps, or CVODE restarted at every sample). An arm (docs/model.md
// section 8) runs one such loop per joint on the coupled plant, in lockstep. Metrics are
// accumulated on the fly; the per-sample log is optional. The loop does not allocate.
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fjtune/metrics.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/scenario.hpp"

namespace fjtune {

enum class RunStatus { Ok, Diverged, Failed };
std::string to_string(RunStatus s);

inline constexpr int kMaxChannels = 2;  // extra log channels a controller may declare

// One logged sample of one joint (all true states except where said; references motor side
// are what the controller tracked).
struct LogRow {
  double t, q_ref, q, w, theta_ref, theta, Omega_ref, Omega, I_ref, I, V, T_ref;
  double q_m, theta_m, Omega_m, I_m;         // what the sensors measured
  std::array<double, kMaxChannels> channels;  // the controller's extra channels (SimResult::channels)
  double w_m = 0.0;  // the link-speed estimate, rad/s (link-side laws only, docs/model.md 12.2; else 0)
};

struct RunOptions {
  long log_every = 0;  // keep every K-th sample in SimResult::log; 0 keeps none
  bool dither = false; // add the scenario's PRBS dither to I* (an identification experiment)
  // Hooks of the linear-analysis cross-checks (docs/model.md section 10); the defaults change nothing.
  const State* initial_state = nullptr;  // start here instead of at rest in equilibrium at qi
  double loop_gain = 1.0;                // the current loop gets loop_gain T* + torque_injection(t)
  std::function<double(double)> torque_injection{};  // N·m added to T* at t_k (LogRow::T_ref has both)
};

struct SimResult {
  RunStatus status = RunStatus::Ok;
  std::string message;       // why it diverged or failed; empty when ok
  double t_stop = 0.0;       // time of the last sample simulated, s
  long samples = 0;          // samples taken (n + 1 when ok)
  int joints = 1;
  Metrics metrics;           // over the samples taken; an arm's aggregate (docs/model.md section 8)
  std::vector<Metrics> joint_metrics;  // each joint's (one entry for a single joint)
  // Logged samples, `joints` rows each (joint 1 first): row k * joints + j.
  std::vector<LogRow> log;
  std::vector<ChannelSpec> channels;   // names of LogRow::channels (e.g. the SMC's surface S)
  bool link_measurements = false;      // a link-side law ran: the log's q_m and w_m are its inputs (docs/model.md 12.10)
  // The three-phase drive's (docs/model.md 11.7; plant.bldc.enabled): its metrics, and the log's
  // phase columns, one per row of `log`.
  std::optional<DriveMetrics> drive;
  std::vector<PhaseSample> phase_log;
};

// An arm's scalar metrics from its joints' (docs/model.md section 8): sums, maxima, the pooled rms
// current, the largest final error (signed). One joint: that joint's metrics, unchanged.
Metrics aggregate_joints(const std::vector<Metrics>& joints);

// Runs the scenario; never throws for a run that fails (the status says so), only for a
// scenario that does not validate.
SimResult simulate(const Scenario& scenario, const RunOptions& options = {});

// Classic RK4 over one hold interval [t, t + Ts) with n_sub equal substeps at constant V.
// The stage sums are written per component on purpose: with Eigen's packet code a 5-vector
// that the derivative has just written scalar by scalar is re-read as 2-wide packets, which
// stalls store forwarding and costs about 20 % of the whole simulation.
template <int NJ, class P>
FJTUNE_ALWAYS_INLINE void rk4_step(typename ArmPlant<NJ>::template State<double>& x,
                                   const typename ArmPlant<NJ>::template Input<double>& u, double Ts,
                                   int n_sub, const P& p) {
  using Plant = ArmPlant<NJ>;
  using S = typename Plant::template State<double>;
  constexpr int n = Plant::kStates;
  const double h = Ts / n_sub;
  S stage;
  for (int s = 0; s < n_sub; ++s) {
    const S k1 = Plant::template derivative<double>(x, u, p);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + 0.5 * h * k1[i];
    const S k2 = Plant::template derivative<double>(stage, u, p);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + 0.5 * h * k2[i];
    const S k3 = Plant::template derivative<double>(stage, u, p);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + h * k3[i];
    const S k4 = Plant::template derivative<double>(stage, u, p);
    for (int i = 0; i < n; ++i) x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
}

// The same over [t, t + Ts) with a time-varying torque on the links: link_torque(time, t)
// returns the Vec of link torques (N m) at `time`, within the interval that starts at t.
template <int NJ, class P, class LinkTorque>
inline void rk4_step_loaded(typename ArmPlant<NJ>::template State<double>& x,
                            const typename ArmPlant<NJ>::template Input<double>& u, double t, double Ts, int n_sub,
                            const P& p, const LinkTorque& link_torque) {
  using Plant = ArmPlant<NJ>;
  using S = typename Plant::template State<double>;
  using V = typename Plant::template Vec<double>;
  constexpr int n = Plant::kStates;
  const double h = Ts / n_sub;
  S stage;
  for (int s = 0; s < n_sub; ++s) {
    const double ts = t + s * h;
    const V d0 = link_torque(ts, t), d1 = link_torque(ts + 0.5 * h, t), d2 = link_torque(ts + h, t);
    const S k1 = Plant::template derivative<double>(x, u, p, d0);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + 0.5 * h * k1[i];
    const S k2 = Plant::template derivative<double>(stage, u, p, d1);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + 0.5 * h * k2[i];
    const S k3 = Plant::template derivative<double>(stage, u, p, d1);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + h * k3[i];
    const S k4 = Plant::template derivative<double>(stage, u, p, d2);
    for (int i = 0; i < n; ++i) x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
}

// The single joint's step at voltage V.
FJTUNE_ALWAYS_INLINE void rk4_step(State& x, double V, double Ts, int n_sub, const PlantParams<double>& p) {
  rk4_step<1>(x, Input{V}, Ts, n_sub, OneJoint<double>{p});
}

}  // namespace fjtune
