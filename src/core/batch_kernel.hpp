#pragma once
// Between batch.cpp (grouping, per-lane set-up, results) and batch_kernel.cpp (the lockstep loop,
// compiled once per Highway target and dispatched at run time). Internal to fjtune_core.
//
// A job is one batch: `lanes` scenarios (a multiple of kLaneAlign; the padding lanes repeat lane
// 0 and are dropped) that share the chain length, the controller, Ts, the sample count, n_sub,
// the trajectories and the sensor options. Every per-lane input of joint j is a column of `in`
// ([(field * joints + j) * lanes + lane]), every per-lane output a column of `out` likewise (the
// run's end, kSamples and kDiverged, at joint 0).
#include <array>
#include <string>
#include <type_traits>
#include <vector>

#include "fjtune/sensors.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/trajectory.hpp"

namespace fjtune::batch_detail {

inline constexpr int kLaneAlign = 8;  // the widest vector: 8 doubles (AVX-512)
inline constexpr int kMaxBatchJoints = kMaxJoints;  // every chain length: 1 … 6 joints

// Per-lane inputs, each computed as the scalar loop computes it (see batch.cpp).
enum In : int {
  // the true plant (rk4_step's derivative): K, N, Ds, m1 g l1, b1, J1, Kt, f, eta N, Jm, R, KE, L
  kPK, kPN, kPDs, kPm1gl1, kPb1, kPJ1, kPKt, kPf, kPetaN, kPJm, kPR, kPKE, kPL,
  // the nominal model's terms of the SMC family's load estimate (ArmPlant::gravity): N, m1 g l1
  kNN, kNm1gl1,
  // the initial state (equilibrium at qi)
  kX0q, kX0w, kX0th, kX0Om, kX0I,
  // the arm's links (plant.hpp's ArmPlant::links, its parameter-only terms as it rounds them):
  // M_jj = J_j + a_j² Σ_{k>j} m_k, g s_j, and h_il = a_i s_l (field kAh + i at joint l, i < l);
  // the nominal model's (Σ_{k>j} m_k g) a_j of ArmPlant::gravity (the load estimate)
  kAM, kAgs, kAh, kNbga = kAh + kMaxBatchJoints - 1,
  kInCount
};

// Per-lane outputs: MetricsAccumulator's sums, then the run's end.
enum Out : int {
  kIae, kIse, kItae, kItaeTheta, kCopper, kMaxAbsE, kFinalE, kOvershoot, kSettling, kPeakI, kSumI2, kPeakV,
  kHoldSum, kHoldSum2, kHoldCount, kTv, kCount,
  kSamples,   // samples taken
  kDiverged,  // 1: stopped on divergence after its last sample
  kOutCount
};

struct Job {
  int lanes = 0;
  int joints = 1;      // 1 … kMaxBatchJoints
  // The scenario of lane 0, whose controller settings, nominal model, drive, current loop and
  // link-speed estimate every lane shares (batch.cpp's groups), and every lane's scenario, whose
  // controllers' gains the lanes' laws gather (the lanes run the laws' own step()).
  const Scenario* scenario = nullptr;
  std::vector<const Scenario*> lane_scenario;  // [lane]
  long n = 0;          // samples after t = 0
  double Ts = 0.0;
  int n_sub = 1;
  std::array<const Trajectory*, kMaxBatchJoints> trajectory{};  // per joint
  // The metrics' (shared), per joint.
  std::array<double, kMaxBatchJoints> qf{}, direction{}, band{}, hold_from{};
  SensorOptions sensors;
  long log_every = 0;
  int real_lanes = 0;      // lanes < real_lanes are logged
  std::vector<double> in, out;
  std::vector<std::vector<LogRow>>* logs = nullptr;  // [lane], when log_every > 0

  std::size_t column(int f, int j) const {
    return (static_cast<std::size_t>(f) * static_cast<std::size_t>(joints) + static_cast<std::size_t>(j)) *
           static_cast<std::size_t>(lanes);
  }
  double* in_col(int f, int j = 0) { return in.data() + column(f, j); }
  const double* in_col(int f, int j = 0) const { return in.data() + column(f, j); }
  double* out_col(int f, int j = 0) { return out.data() + column(f, j); }
  const double* out_col(int f, int j = 0) const { return out.data() + column(f, j); }
};

// Runs a job of NJ joints on the best target this machine supports: defined in batch_kernel_<NJ>.cpp
// (one explicit specialisation each, so a chain length without its TU is a link error).
template <int NJ>
void run_job_joints(Job& job);
#define FJTUNE_KERNEL_DECLARATION(NJ) template <> void run_job_joints<NJ>(Job& job);
FJTUNE_CHAIN_LENGTHS(FJTUNE_KERNEL_DECLARATION)
#undef FJTUNE_KERNEL_DECLARATION
static_assert(kMaxBatchJoints == kMaxJoints);
inline void run_job(Job& job) {
  with_chain_length<kMaxBatchJoints>(job.joints, [&](auto nj) { run_job_joints<nj()>(job); });
}
// That target's name (Highway's: "AVX3", "AVX2", "SSE4", "EMU128", …).
std::string dispatched_target();
// The targets compiled in and supported here, best first; dispatching to one of them only ("":
// all again). See batch.hpp's batch_targets().
std::vector<std::string> available_targets();
bool restrict_targets(const std::string& target);

}  // namespace fjtune::batch_detail
