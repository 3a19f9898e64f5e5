#pragma once
// The sampled closed loop itself (docs/model.md sections 4-6 and 8), as templates over the chain
// length, the controller and the integrator, so that nothing inside is dispatched at run time.
// simulate() (simulator.hpp) instantiates it for every registered controller; simulate_with<C>()
// runs any class that has a controller's shape (PositionControllerType), registered or not.
#include <algorithm>
#include <cmath>
#include <concepts>
#include <utility>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "fjtune/cvode.hpp"
#include "fjtune/error.hpp"
#include "fjtune/random.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune {

// What the loop needs of a position controller (controllers.hpp lists the whole descriptor).
template <class C>
concept PositionControllerType = requires(C c, const C cc, const ControlInput& in, double* out,
                                          const typename C::Gains& g, const PlantParams<double>& nom,
                                          const DriveLimits& d) {
  { make_controller<C>(g, nom, d, 1e-4, JointTarget{}) };
  { c.torque(in) } -> std::convertible_to<double>;
  { cc.output(in, cc.states()) } -> std::convertible_to<double>;
  { cc.advance(in, cc.states()) } -> std::same_as<typename C::template States<double>>;
  requires requires(typename C::template States<double>& x, typename C::template Channels<double>& ch) {
    { cc.step(in, x, ch) } -> std::same_as<double>;
  };
  requires std::tuple_size_v<typename C::template Channels<double>> == C::kChannels.size();
  { g == g } -> std::convertible_to<bool>;  // the batched loop shares one controller among equal lanes
  { C::no_linearisation(g) } -> std::convertible_to<std::string>;
  { c.reset() };
  { cc.channels(out) };
  { C::kName } -> std::convertible_to<std::string_view>;
  { C::kDisplayName } -> std::convertible_to<std::string_view>;
  { C::kUsesLoadEstimate } -> std::convertible_to<bool>;
  { g.deflection_comp } -> std::convertible_to<bool>;
  C::kGains.size();
  C::kFlags.size();
  C::kChannels.size();
};

namespace loop {

template <int NJ>
struct Rk4 {
  const typename ArmPlant<NJ>::template Params<double>& p;
  int n_sub;
  const LinkDisturbance* disturbance = nullptr;  // an active one, or none (docs/model.md's plant)
  FJTUNE_ALWAYS_INLINE bool step(typename ArmPlant<NJ>::template State<double>& x,
                                 const typename ArmPlant<NJ>::template Input<double>& V, double t, double Ts) {
    if (!disturbance) {
      rk4_step<NJ>(x, V, Ts, n_sub, p);
      return true;
    }
    // The step of the disturbance splits its interval in two, each with n_sub substeps.
    const double t1 = t + Ts;
    if (disturbance->splits(t, t1)) {
      disturbed(x, V, t, disturbance->step_time - t);
      disturbed(x, V, disturbance->step_time, t1 - disturbance->step_time);
    } else {
      disturbed(x, V, t, Ts);
    }
    return true;
  }
  void disturbed(typename ArmPlant<NJ>::template State<double>& x, const typename ArmPlant<NJ>::template Input<double>& V,
                 double t0, double h) const {
    using Vec = typename ArmPlant<NJ>::template Vec<double>;
    const LinkDisturbance& d = *disturbance;
    rk4_step_loaded<NJ>(x, V, t0, h, n_sub, p, [&d](double time, double start) {
      Vec tau = Vec::Zero();
      tau[d.joint - 1] = d.torque(time, start);
      return tau;
    });
  }
  static const std::string& error() {
    static const std::string none;
    return none;
  }
  // Why a run diverged, when the cause is the integrator and not the loop: RK4 is stable for a
  // linear mode lambda only while |lambda h| stays inside its stability region (about 2.78 on the
  // real axis, 2.83 on the imaginary one). Checked at the start of the run, on the plant's own
  // (differentiated) Jacobian; empty when the step was small enough there. Defined below, out of
  // the class, and compiled once per chain length (simulate_joints_<NJ>.cpp; extern below).
  std::string divergence_cause(const typename ArmPlant<NJ>::template State<double>& x0, double Ts) const;
};

template <int NJ>
std::string Rk4<NJ>::divergence_cause(const typename ArmPlant<NJ>::template State<double>& x0, double Ts) const {
  constexpr double kRk4Limit = 2.78;
  const auto A = ArmPlant<NJ>::jacobian(x0, p);
  const Eigen::EigenSolver<Eigen::Matrix<double, ArmPlant<NJ>::kStates, ArmPlant<NJ>::kStates>> eig(A, false);
  double fastest = 0.0;
  for (int i = 0; i < eig.eigenvalues().size(); ++i) fastest = std::max(fastest, std::abs(eig.eigenvalues()[i]));
  const double h = Ts / n_sub;
  if (!(fastest * h > kRk4Limit)) return {};
  const long needed = static_cast<long>(std::ceil(fastest * Ts / kRk4Limit * 1.25));
  return fmt::format("RK4 is numerically unstable at this step, not the closed loop: the plant's fastest mode has "
                     "|lambda| = {:.3g} 1/s, and RK4 needs |lambda| h < {} (h = Ts/n_sub = {:.3g} s). Raise "
                     "simulation.n_sub to {} or more, or use simulation.integrator = \"cvode\"",
                     fastest, kRk4Limit, h, needed);
}

// An eigen-decomposition of the plant's Jacobian is most of what Rk4 costs to compile: its
// out-of-class members are compiled once per chain length, in simulate_joints_<NJ>.cpp.
#define FJTUNE_EXTERN_RK4(NJ) extern template struct Rk4<NJ>;
FJTUNE_CHAIN_LENGTHS(FJTUNE_EXTERN_RK4)
#undef FJTUNE_EXTERN_RK4

// ±amplitude, a new seeded random bit every `samples_per_bit` samples.
class Prbs {
 public:
  Prbs(const ExperimentOptions& o, double Ts, bool on, std::uint64_t stream)
      : amplitude_(on ? o.prbs_amplitude : 0.0),
        samples_per_bit_(std::max(1L, std::lround(o.prbs_period / Ts))), rng_(o.seed, stream) {}
  double at(long k) {
    if (amplitude_ == 0.0) return 0.0;
    if (k % samples_per_bit_ == 0) value_ = (rng_.next() >> 63) ? amplitude_ : -amplitude_;
    return value_;
  }

 private:
  double amplitude_;
  long samples_per_bit_;
  Rng rng_;
  double value_ = 0.0;
};

// The dither's random stream of joint j: joint 1 keeps the single joint's, 7 (the sensors' noise
// streams: sensors.hpp's noise_stream).
constexpr std::uint64_t dither_stream(int j) { return j == 0 ? 7 : 7 + 100 * static_cast<std::uint64_t>(j); }

// Scalar tests, not x.allFinite(): a packet read of the just-written state stalls store
// forwarding (see rk4_step).
template <int NJ, class S>
inline bool diverged(const S& x) {
  bool finite = true;
  for (int i = 0; i < ArmPlant<NJ>::kStates; ++i) finite = finite && std::isfinite(x[i]);
  for (int j = 0; j < NJ; ++j) finite = finite && std::abs(x[ArmPlant<NJ>::index(kQ, j)]) <= 100.0;
  return !finite;
}

template <std::size_t... I, class F>
auto make_joint_array(std::index_sequence<I...>, F&& make) {
  return std::array{make(static_cast<int>(I))...};
}

template <int NJ>
auto per_joint(const PerJoint<PlantParams<double>>& all) {
  typename ArmPlant<NJ>::template Params<double> p;
  for (std::size_t j = 0; j < NJ; ++j) p[j] = all[j];
  return p;
}

// The loop itself, compiled once per (chain length, controller, integrator) so that nothing in
// it is dispatched at run time.
template <int NJ, class Controller, class Stepper>
SimResult run_loop(const Scenario& sc, const PerJoint<typename Controller::Gains>& gains, Stepper& stepper,
                   const RunOptions& options) {
  using Plant = ArmPlant<NJ>;
  const auto seq = std::make_index_sequence<NJ>{};
  const double Ts = sc.simulation.Ts;
  const long n = sc.sample_count();
  const auto nom = per_joint<NJ>(sc.nominal);
  const auto truth = per_joint<NJ>(sc.plant);
  auto trajectory = make_joint_array(seq, [&](int j) { return Trajectory(sc.trajectory.joint(j)); });
  auto sensors = make_joint_array(seq, [&](int j) { return Sensors(sc.sensors, Ts, noise_stream(j)); });
  auto current_loop = make_joint_array(seq, [&](int j) {
    return CurrentLoop(sc.current_loop, nom[static_cast<std::size_t>(j)], sc.drive, Ts);
  });
  auto dither = make_joint_array(seq, [&](int j) { return Prbs(sc.experiment, Ts, options.dither, dither_stream(j)); });
  // A link-side law's arm form (docs/model.md 12.9) reads the nominal arm's inverse along every
  // joint's reference (computed below once per sample) and designs on the arm at its targets.
  constexpr ArmReference kArm = NJ > 1 ? kArmReferenceOf<Controller> : ArmReference::None;
  std::array<JointDesignModel, NJ> design{};
  if constexpr (kArm != ArmReference::None) {
    std::array<double, NJ> qf;
    for (int j = 0; j < NJ; ++j) qf[static_cast<std::size_t>(j)] = sc.trajectory.joint(j).final_angle();
    design = arm_design_models<NJ>(nom, qf);
  }
  auto controller = make_joint_array(seq, [&](int j) {
    JointTarget target{sc.trajectory.joint(j).final_angle(), std::nullopt};
    if constexpr (kArm != ArmReference::None) target.arm = design[static_cast<std::size_t>(j)];
    return make_controller<Controller>(gains[static_cast<std::size_t>(j)], nom[static_cast<std::size_t>(j)], sc.drive, Ts, target);
  });
  // The link-speed estimate w_m (docs/model.md section 12.2), for the link-side laws only.
  auto link_speed = make_joint_array(seq, [&](int) { return LinkSpeedEstimate(sc.sensors.link_speed_hz, Ts); });
  auto metrics = make_joint_array(seq, [&](int j) {
    const TrajectorySpec t = sc.trajectory.joint(j);
    return MetricsAccumulator(Ts, truth[static_cast<std::size_t>(j)].N, truth[static_cast<std::size_t>(j)].R, t.qi[0], t.final_angle(),
                              t.motion_end());
  });
  std::array<bool, NJ> deflection_comp;
  for (int j = 0; j < NJ; ++j) deflection_comp[static_cast<std::size_t>(j)] = gains[static_cast<std::size_t>(j)].deflection_comp;
  for (int j = 0; j < NJ; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    controller[jj].reset();
    current_loop[jj].reset();
    sensors[jj].reset();
    link_speed[jj].reset();
  }

  const long log_every = options.log_every;
  SimResult result;
  result.joints = NJ;
  result.link_measurements = kUsesLink<Controller>;
  for (const ChannelSpec& c : Controller::kChannels) result.channels.push_back(c);
  static_assert(Controller::kChannels.size() <= kMaxChannels, "raise kMaxChannels");
  if (log_every > 0) result.log.reserve(static_cast<std::size_t>(NJ * (n / log_every + 1)));
  typename Plant::template Vec<double> qi;
  for (int j = 0; j < NJ; ++j) qi[j] = sc.trajectory.qi[static_cast<std::size_t>(j)];
  typename Plant::template State<double> x = Plant::template equilibrium<double>(truth, qi);
  if constexpr (NJ == 1) {
    if (options.initial_state) x = *options.initial_state;
  }
  // A stepper with a state of its own (the three-phase drive, bldc.hpp) starts from this one.
  if constexpr (requires { stepper.start(x); }) stepper.start(x);
  const bool hooked = options.loop_gain != 1.0 || options.torque_injection != nullptr;
  typename Plant::template Input<double> V;
  std::array<Measurement, NJ> m;
  std::array<double, NJ> T_ref, I_ref, w_m{};
  std::array<MotorReference, NJ> mref;
  std::array<ReferenceSample, NJ> ref;
  std::array<FlatReference, NJ> arm_ref;
  std::array<ControlInput, NJ> in;

  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * Ts;
    for (int j = 0; j < NJ; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      m[jj] = sensors[jj].measure(x[Plant::index(kQ, j)], x[Plant::index(kTheta, j)], x[Plant::index(kOmega, j)],
                                  x[Plant::index(kI, j)]);
    }
    typename Plant::template Vec<double> gravity = Plant::template Vec<double>::Zero();
    if constexpr (Controller::kUsesLoadEstimate) {
      typename Plant::template Vec<double> q_hat;  // rigid-joint estimate of the link angles
      for (int j = 0; j < NJ; ++j) q_hat[j] = m[static_cast<std::size_t>(j)].theta / nom[static_cast<std::size_t>(j)].N;
      gravity = Plant::template gravity<double>(nom, q_hat);
    }
    for (int j = 0; j < NJ; ++j) ref[static_cast<std::size_t>(j)] = trajectory[static_cast<std::size_t>(j)].at(t);
    if constexpr (kArm != ArmReference::None) arm_ref = arm_inverse<NJ>(kArm, nom, ref);
    for (int j = 0; j < NJ; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      mref[jj] = motor_reference(ref[jj].q, ref[jj].w, ref[jj].a, nom[jj], deflection_comp[jj]);
      in[jj] = ControlInput{mref[jj], m[jj], gravity[j], {}, 0.0};
      if constexpr (kUsesLink<Controller>) {
        in[jj].link = ref[jj];
        in[jj].w_m = w_m[jj] = link_speed[jj].update(m[jj].q);
        if constexpr (kArm != ArmReference::None) in[jj].arm = &arm_ref[jj];
      }
    }
    // The composite's arm form: the rigid arm's torque A(q_m) v + c(q_m, w_m) + G(q_m) at every
    // joint's measured angles and slow acceleration v (docs/model.md 12.9).
    if constexpr (kArm == ArmReference::RigidArm) {
      typename Plant::template Vec<double> q_m, w_meas, v, c, G;
      typename Plant::template Mat<double> A;
      for (int j = 0; j < NJ; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        q_m[j] = in[jj].m.q, w_meas[j] = in[jj].w_m;
        v[j] = controller[jj].slow_acceleration(in[jj], controller[jj].states());
      }
      Plant::links(nom, q_m, w_meas, A, c, G);
      const typename Plant::template Vec<double> rigid = A * v + c + G;
      for (int j = 0; j < NJ; ++j) in[static_cast<std::size_t>(j)].arm_rigid = rigid[j];
    }
    for (int j = 0; j < NJ; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      T_ref[jj] = controller[jj].torque(in[jj]);
      if (hooked)
        T_ref[jj] = options.loop_gain * T_ref[jj] + (options.torque_injection ? options.torque_injection(t) : 0.0);
      I_ref[jj] = T_ref[jj] / nom[jj].Kt + dither[jj].at(k);
      V[j] = current_loop[jj].voltage(I_ref[jj], m[jj]);
      // The three-phase drive integrates the sample here: its logged voltage is the sample's mean.
      if constexpr (requires { stepper.sample(0.0, 0.0, false); }) V[j] = stepper.sample(I_ref[jj], V[j], k == n);
      metrics[jj].add({t, ref[jj].q, x[Plant::index(kQ, j)], mref[jj].theta, x[Plant::index(kTheta, j)],
                       x[Plant::index(kI, j)], V[j]},
                      k == n);
    }
    if (log_every > 0 && k % log_every == 0) {
      for (int j = 0; j < NJ; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        LogRow row{t, ref[jj].q, x[Plant::index(kQ, j)], x[Plant::index(kW, j)], mref[jj].theta,
                   x[Plant::index(kTheta, j)], mref[jj].Omega, x[Plant::index(kOmega, j)], I_ref[jj],
                   x[Plant::index(kI, j)], V[j], T_ref[jj], m[jj].q, m[jj].theta, m[jj].Omega, m[jj].I, {}};
        row.w_m = w_m[jj];
        controller[jj].channels(row.channels.data());
        result.log.push_back(row);
      }
      if constexpr (requires { stepper.phase_row(); }) result.phase_log.push_back(stepper.phase_row());
    }
    result.samples = k + 1;
    if (k == n) break;
    if (!stepper.step(x, V, t, Ts)) {
      result.status = RunStatus::Failed;
      result.message = stepper.error();
      break;
    }
    if (diverged<NJ>(x)) {
      result.status = RunStatus::Diverged;
      result.message = "diverged between t = " + std::to_string(t) + " s and " +
                       std::to_string(t + Ts) + " s (a state is not finite or |q| > 100 rad)";
      if constexpr (requires { stepper.divergence_cause(x, Ts); }) {
        const std::string cause = stepper.divergence_cause(Plant::template equilibrium<double>(truth, qi), Ts);
        if (!cause.empty()) result.message += ": " + cause;
      }
      break;
    }
  }
  result.t_stop = static_cast<double>(result.samples - 1) * Ts;
  for (const MetricsAccumulator& a : metrics) result.joint_metrics.push_back(a.result());
  if constexpr (requires { stepper.metrics(); }) {  // docs/model.md 11.7: the phases' copper loss
    result.joint_metrics[0].copper_energy = stepper.copper_energy();
    result.drive = stepper.metrics();
  }
  result.metrics = aggregate_joints(result.joint_metrics);
  return result;
}

template <int NJ, class Controller>
SimResult run_with_integrator(const Scenario& sc, const PerJoint<typename Controller::Gains>& gains,
                              const RunOptions& options) {
  if (sc.simulation.integrator == IntegratorKind::Cvode) {
    ArmCvodeStepper<NJ> stepper(per_joint<NJ>(sc.plant), 1e-10, 1e-12, sc.disturbance);
    return run_loop<NJ, Controller>(sc, gains, stepper, options);
  }
  if constexpr (NJ == 1) {
    if (sc.bldc.enabled) {  // docs/model.md section 11 (validate(): one joint, RK4, n_sub = 1)
      BldcDrive stepper(sc);
      return run_loop<NJ, Controller>(sc, gains, stepper, options);
    }
  }
  const auto truth = per_joint<NJ>(sc.plant);
  Rk4<NJ> stepper{truth, sc.simulation.n_sub, sc.disturbance.active() ? &sc.disturbance : nullptr};
  return run_loop<NJ, Controller>(sc, gains, stepper, options);
}

template <class Controller>
SimResult run_joints(const Scenario& sc, const PerJoint<typename Controller::Gains>& gains, const RunOptions& options) {
  return with_chain_length(sc.joints, [&](auto nj) { return run_with_integrator<nj(), Controller>(sc, gains, options); });
}

}  // namespace loop

// Runs the scenario with controller C and these gains through the one sampled loop, whether or
// not C is registered (a test proves a new controller this way); validate(sc) first. With NJ > 0
// the loop is compiled for that chain length only (sc.joints must be NJ): each length is a loop
// of its own for the compiler, six of them for the default.
template <PositionControllerType C, int NJ = 0>
SimResult simulate_with(const Scenario& sc, const PerJoint<typename C::Gains>& gains, const RunOptions& options = {}) {
  if constexpr (NJ == 0) {
    return loop::run_joints<C>(sc, gains, options);
  } else {
    static_assert(NJ >= 1 && NJ <= kMaxJoints);
    if (sc.joints != NJ)
      throw InputError(fmt::format("simulate_with<{}, {}>: the scenario has plant.joints = {}", C::kName, NJ, sc.joints));
    return loop::run_with_integrator<NJ, C>(sc, gains, options);
  }
}

}  // namespace fjtune


