// Batched lockstep simulation: see include/fjtune/batch.hpp. This file groups the scenarios,
// fills each lane's inputs exactly as the scalar loop's objects compute their members (loop.hpp's
// run_loop, controllers.hpp's constructors, MetricsAccumulator's), runs the batches and turns the
// lanes' outputs into SimResults; the loop itself is batch_kernel.cpp.
#include "fjtune/batch.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>

#include "fjtune/parallel.hpp"
#include "simulate_joints.hpp"

#ifdef FJTUNE_HAVE_HWY
#include "batch_kernel.hpp"
#endif

namespace fjtune {

bool batch_available() {
#ifdef FJTUNE_HAVE_HWY
  return true;
#else
  return false;
#endif
}

std::string batch_target() {
#ifdef FJTUNE_HAVE_HWY
  return batch_detail::dispatched_target();
#else
  return "none";
#endif
}

std::vector<std::string> batch_targets() {
#ifdef FJTUNE_HAVE_HWY
  return batch_detail::available_targets();
#else
  return {};
#endif
}

bool dispatch_batch_to(const std::string& target) {
#ifdef FJTUNE_HAVE_HWY
  return batch_detail::restrict_targets(target);
#else
  return target.empty();
#endif
}

namespace {
// The plant parameters the lane loop models (batch_kernel.cpp's derivative and controllers); a
// parameter added to FJTUNE_JOINT_PARAMETERS later is batched only at its default value, in the
// plant and in the nominal model, until the lane loop models it.
bool modelled_parameter(std::string_view name) {
  for (std::string_view p : {"R", "L", "Jm", "m1", "l1", "J1", "N", "eta", "f", "Kt", "KE", "K", "Ds", "b1", "a"})
    if (p == name) return true;
  return false;
}
}  // namespace

bool batchable(const Scenario& s) {
  if (!batch_available() || s.joints < 1 || s.joints > kMaxJoints ||
      s.simulation.integrator != IntegratorKind::Rk4 || s.disturbance.active() || s.bldc.enabled)
    return false;
  // The lane loop's current sensor is ideal but for its noise (docs/model.md section 9's gain, offset
  // and delay run one by one).
  if (!s.sensors.ideal_current()) return false;
  // A link-side law's arm form (docs/model.md 12.9) runs in the scalar loop only.
  if (s.joints > 1 && visit_controller(s.controller, [](auto tag) { return kUsesLink<typename decltype(tag)::type>; }))
    return false;
  for (int j = 0; j < s.joints; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    for (const ParamInfo& p : kParamInfo)
      if (!modelled_parameter(p.name) && (s.plant[jj].*p.member != p.default_value || s.nominal[jj].*p.member != p.default_value))
        return false;
  }
  return true;
}

namespace {

bool same_trajectory(const TrajectorySpec& a, const TrajectorySpec& b, int joints) {
  if (a.type != b.type || a.tf != b.tf || a.waypoint_shape != b.waypoint_shape || a.waypoints.size() != b.waypoints.size())
    return false;
  for (std::size_t j = 0; j < static_cast<std::size_t>(joints); ++j)
    if (a.qi[j] != b.qi[j] || a.qf[j] != b.qf[j]) return false;
  for (std::size_t i = 0; i < a.waypoints.size(); ++i)
    if (a.waypoints[i].q != b.waypoints[i].q || a.waypoints[i].move != b.waypoints[i].move ||
        a.waypoints[i].hold != b.waypoints[i].hold)
      return false;
  return true;
}

bool same_sensors(const SensorOptions& a, const SensorOptions& b) {
  return a.motor_counts == b.motor_counts && a.link_counts == b.link_counts && a.speed == b.speed &&
         a.speed_filter_hz == b.speed_filter_hz && a.current_noise_std == b.current_noise_std &&
         a.speed_noise_std == b.speed_noise_std && a.seed == b.seed && a.link_speed_hz == b.link_speed_hz;
}

// g without its tunable gains (the law's kGains, zeroed): its flags and other settings.
template <class C>
typename C::Gains structure_of(typename C::Gains g) {
  for (const auto& field : C::kGains) g.*(field.member) = 0.0;
  return g;
}

// The same controller in every joint but for its gains: the law's settings (flags, options),
// nominal model, drive and current loop. The lanes of a batch share these; each lane's law has its
// own gains (the kernel gathers each law's per_lane() members, and checks that its shared() ones
// agree).
bool same_controller(const Scenario& a, const Scenario& b) {
  if (!(a.drive == b.drive) || !(a.current_loop == b.current_loop)) return false;  // same_group compares the kind
  for (int j = 0; j < a.joints; ++j)
    if (!(a.nominal[static_cast<std::size_t>(j)] == b.nominal[static_cast<std::size_t>(j)])) return false;
  return visit_controller(a.controller, [&](auto tag) {
    using C = typename decltype(tag)::type;
    for (int j = 0; j < a.joints; ++j)
      if (!(structure_of<C>(a.gains_of<C>(j)) == structure_of<C>(b.gains_of<C>(j)))) return false;
    return true;
  });
}

// Scenarios that can share a batch: the same chain length, sampling grid, controller (with its
// settings and nominal model), trajectories and sensors; the gains, true plants and initial states
// differ.
bool same_group(const Scenario& a, const Scenario& b) {
  return a.joints == b.joints && a.controller == b.controller && a.simulation.Ts == b.simulation.Ts && a.sample_count() == b.sample_count() &&
         a.simulation.n_sub == b.simulation.n_sub && same_trajectory(a.trajectory, b.trajectory, a.joints) &&
         same_sensors(a.sensors, b.sensors) && same_controller(a, b);
}

#ifdef FJTUNE_HAVE_HWY
using batch_detail::Job;

// Lane `lane`'s inputs from its scenario, as the scalar loop's objects compute them.
void fill_lane(Job& job, int lane, const Scenario& sc) {
  using namespace batch_detail;
  const int NJ = job.joints;
  for (int j = 0; j < NJ; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    auto set = [&](int f, double v) { job.in_col(f, j)[lane] = v; };
    const PlantParams<double>& p = sc.plant[jj];
    const PlantParams<double>& nom = sc.nominal[jj];
    set(kPK, p.K), set(kPN, p.N), set(kPDs, p.Ds), set(kPm1gl1, p.m1 * kGravity * p.l1), set(kPb1, p.b1), set(kPJ1, p.J1);
    set(kPKt, p.Kt), set(kPf, p.f), set(kPetaN, p.eta * p.N), set(kPJm, p.Jm), set(kPR, p.R), set(kPKE, p.KE), set(kPL, p.L);
    set(kNN, nom.N), set(kNm1gl1, nom.m1 * kGravity * nom.l1);
  }
  // The arm's parameter-only link terms, as ArmPlant<NJ>::links and ::gravity round them.
  if (NJ > 1) {
    double mass = 0.0, s[kMaxBatchJoints] = {};
    for (int i = NJ - 1; i >= 0; --i) {
      const PlantParams<double>& pi = sc.plant[static_cast<std::size_t>(i)];
      job.in_col(kAM, i)[lane] = pi.J1 + pi.a * pi.a * mass;
      s[i] = pi.m1 * pi.l1 + pi.a * mass;
      mass = mass + pi.m1;
    }
    for (int i = 0; i < NJ; ++i) job.in_col(kAgs, i)[lane] = kGravity * s[i];
    for (int i = 0; i < NJ; ++i)
      for (int l = i + 1; l < NJ; ++l) job.in_col(kAh + i, l)[lane] = sc.plant[static_cast<std::size_t>(i)].a * s[l];
    double beyond = 0.0;
    for (int i = NJ - 1; i >= 0; --i) {
      const PlantParams<double>& ni = sc.nominal[static_cast<std::size_t>(i)];
      job.in_col(kNbga, i)[lane] = beyond * kGravity * ni.a;
      beyond = beyond + ni.m1;
    }
  }
  // The initial state: the equilibrium at qi.
  with_chain_length(NJ, [&](auto nj) {
    const auto x0 = initial_state<nj()>(sc);
    for (int j = 0; j < nj(); ++j)
      for (int s = 0; s < kSignalsPerJoint; ++s)
        job.in_col(kX0q + s, j)[lane] = x0[static_cast<std::size_t>(ArmPlant<nj()>::index(s, j))];
  });
}

// MetricsAccumulator::result() from a lane's sums.
Metrics lane_metrics(const Job& job, int lane, int j, double span) {
  using namespace batch_detail;
  auto out = [&](int f) { return job.out_col(f, j)[lane]; };
  Metrics m;
  m.iae_q = out(kIae), m.ise_q = out(kIse), m.itae_q = out(kItae), m.itae_theta = out(kItaeTheta);
  m.copper_energy = out(kCopper), m.max_abs_e_q = out(kMaxAbsE), m.final_e_q = out(kFinalE);
  m.settling_time = out(kSettling), m.peak_current = out(kPeakI), m.peak_voltage = out(kPeakV), m.tv_voltage = out(kTv);
  m.overshoot = span > 0 ? std::max(0.0, out(kOvershoot)) / span : 0.0;
  const double count = out(kCount);
  m.rms_current = count > 0 ? std::sqrt(out(kSumI2) / count) : 0.0;
  const double hold_count = out(kHoldCount);
  if (hold_count > 1) {
    const double mean = out(kHoldSum) / hold_count;
    m.residual_vibration = std::sqrt(std::max(0.0, out(kHoldSum2) / hold_count - mean * mean));
  }
  return m;
}

// One batch: scenarios[idx[0..count)] into results.
void run_batch(std::span<const Scenario> scenarios, const std::vector<std::size_t>& idx, std::size_t begin, std::size_t count,
               const BatchOptions& options, std::vector<SimResult>& results) {
  using namespace batch_detail;
  const Scenario& first = scenarios[idx[begin]];
  Job job;
  job.lanes = static_cast<int>((count + kLaneAlign - 1) / kLaneAlign * kLaneAlign);
  job.real_lanes = static_cast<int>(count);
  job.scenario = &first;
  job.n = first.sample_count();
  job.Ts = first.simulation.Ts;
  job.n_sub = first.simulation.n_sub;
  job.joints = first.joints;
  std::vector<Trajectory> trajectories;
  std::array<double, kMaxBatchJoints> span{};
  for (int j = 0; j < job.joints; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    const TrajectorySpec t = first.trajectory.joint(j);
    trajectories.emplace_back(t);
    const double qi = t.qi[0], qf = t.final_angle();
    span[jj] = std::abs(qf - qi);
    job.qf[jj] = qf;
    job.direction[jj] = qf > qi ? 1.0 : (qf < qi ? -1.0 : 0.0);
    job.band[jj] = span[jj] > 0 ? 0.02 * span[jj] : 0.02;
    job.hold_from[jj] = t.motion_end() - 0.5 * job.Ts;
  }
  for (int j = 0; j < job.joints; ++j) job.trajectory[static_cast<std::size_t>(j)] = &trajectories[static_cast<std::size_t>(j)];
  job.sensors = first.sensors;
  job.log_every = options.log_every;
  const std::size_t columns = static_cast<std::size_t>(job.joints) * static_cast<std::size_t>(job.lanes);
  job.in.assign(static_cast<std::size_t>(kInCount) * columns, 0.0);
  job.out.assign(static_cast<std::size_t>(kOutCount) * columns, 0.0);
  for (int lane = 0; lane < job.lanes; ++lane) {
    const Scenario& sc = scenarios[idx[begin + static_cast<std::size_t>(lane < job.real_lanes ? lane : 0)]];
    fill_lane(job, lane, sc);
    job.lane_scenario.push_back(&sc);
  }
  std::vector<std::vector<LogRow>> logs(static_cast<std::size_t>(job.lanes));
  if (options.log_every > 0) {
    for (std::size_t l = 0; l < count; ++l)
      logs[l].reserve(static_cast<std::size_t>(job.joints) * static_cast<std::size_t>(job.n / options.log_every + 1));
    job.logs = &logs;
  }
  run_job(job);

  for (std::size_t l = 0; l < count; ++l) {
    const Scenario& sc = scenarios[idx[begin + l]];
    SimResult& r = results[idx[begin + l]];
    r.joints = job.joints;
    visit_controller(sc.controller, [&](auto tag) {
      using C = typename decltype(tag)::type;
      for (const ChannelSpec& c : C::kChannels) r.channels.push_back(c);
    });
    const int lane = static_cast<int>(l);
    r.samples = static_cast<long>(job.out_col(kSamples)[l]);
    r.t_stop = static_cast<double>(r.samples - 1) * job.Ts;
    if (job.out_col(kDiverged)[l] != 0.0) {
      // As run_loop says it, with the integrator's cause when RK4's step was the reason.
      const double td = static_cast<double>(r.samples - 1) * job.Ts;
      r.status = RunStatus::Diverged;
      r.message = "diverged between t = " + std::to_string(td) + " s and " + std::to_string(td + job.Ts) +
                  " s (a state is not finite or |q| > 100 rad)";
      const std::string why = with_chain_length(job.joints, [&](auto nj) { return rk4_divergence_cause<nj()>(sc); });
      if (!why.empty()) r.message += ": " + why;
    }
    for (int j = 0; j < job.joints; ++j) r.joint_metrics.push_back(lane_metrics(job, lane, j, span[static_cast<std::size_t>(j)]));
    r.metrics = aggregate_joints(r.joint_metrics);
    if (options.log_every > 0) r.log = std::move(logs[l]);
  }
}

#endif
}  // namespace

std::vector<SimResult> simulate_many(std::span<const Scenario> scenarios, const BatchOptions& options) {
  for (const Scenario& s : scenarios) validate(s);
  std::vector<SimResult> results(scenarios.size());
  const std::size_t B = static_cast<std::size_t>(std::clamp(options.lanes, 1, kMaxBatchLanes));
  // Jobs: a batch (a group's lanes [begin, begin + count) of `order`) or one scalar run.
  struct Work {
    std::size_t begin, count;
    bool batch;
  };
  std::vector<std::size_t> order;  // scenario indices, each group's contiguous
  std::vector<Work> work;
  std::vector<std::size_t> scalar;
  std::vector<std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    if (!batchable(scenarios[i])) {
      scalar.push_back(i);
      continue;
    }
    auto g = std::find_if(groups.begin(), groups.end(), [&](const auto& grp) { return same_group(scenarios[grp.front()], scenarios[i]); });
    if (g == groups.end()) groups.push_back({i});
    else g->push_back(i);
  }
  for (const auto& grp : groups)
    for (std::size_t b = 0; b < grp.size(); b += B) {
      work.push_back({order.size(), std::min(B, grp.size() - b), true});
      order.insert(order.end(), grp.begin() + static_cast<std::ptrdiff_t>(b),
                   grp.begin() + static_cast<std::ptrdiff_t>(std::min(grp.size(), b + B)));
    }
  for (std::size_t i : scalar) work.push_back({i, 1, false});
  const RunOptions scalar_options{options.log_every};
  parallel_for(static_cast<long>(work.size()), options.threads, [&](long w) {
    const Work& job = work[static_cast<std::size_t>(w)];
    if (options.stop && options.stop->load()) return;
    if (!job.batch) {
      results[job.begin] = simulate(scenarios[job.begin], scalar_options);
      return;
    }
#ifdef FJTUNE_HAVE_HWY
    run_batch(scenarios, order, job.begin, job.count, options, results);
#endif
  });
  return results;
}

}  // namespace fjtune
