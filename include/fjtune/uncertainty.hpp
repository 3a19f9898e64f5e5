#pragma once
// Parameter uncertainty (docs/model.md section 3): true = nominal × (1 + delta), per parameter.
// One description serves robust tuning and the robustness report: for each parameter a relative
// range and a distribution, and the set of scenarios drawn from it.
//   uniform:   delta ~ U(-range, range)
//   normal:    delta ~ N(0, (range/3)²), clipped to ±range
//   lognormal: 1 + delta = exp(s z), z ~ N(0, 1), s = ln(1 + range) / 3 (always positive)
// The set is the box's 2^k corners plus its centre (k = number of varied parameters), or N
// seeded draws; draw i depends only on the seed and i, whatever the thread count.
//
// An arm (docs/model.md section 8): every varied parameter is varied on every joint, each joint drawn
// independently (joint 1's draws are the single joint's, the next joints' follow from the same
// seeded stream); a varied parameter of one joint is one coordinate of the box, named with the
// joint's suffix (K_1, K_2). N (kShared) is known exactly and never perturbed; Kt follows KE joint
// by joint.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fjtune/params.hpp"
#include "fjtune/plant.hpp"

namespace fjtune {

enum class Distribution { Uniform, Normal, LogNormal };
enum class ScenarioSet { Corners, Samples };
enum class Aggregate { Mean, Worst, Cvar };

struct ParamUncertainty {
  double range = 0.0;  // relative half-width, 1 (0: not varied)
  Distribution distribution = Distribution::Uniform;
};

using JointDeltas = std::array<double, kParamInfo.size()>;  // one joint's relative errors, kParamInfo's order

// A varied parameter of one joint: one coordinate of the uncertainty box.
struct UncertainParam {
  std::size_t param = 0;  // into kParamInfo
  int joint = 0;          // 0-based
  std::string name;       // "K" for a single joint, "K_2" for joint 2 of an arm
  bool operator==(const UncertainParam&) const = default;
};

// The relative errors of every joint's parameters. d[i] is the single joint's (joint 1's) error
// of parameter i; d[u] a coordinate's, d.joint[j] joint j's (0-based).
struct Deltas {
  std::array<JointDeltas, kMaxJoints> joint{};
  double& operator[](std::size_t i) { return joint[0][i]; }
  const double& operator[](std::size_t i) const { return joint[0][i]; }
  double& operator[](const UncertainParam& u) { return joint[static_cast<std::size_t>(u.joint)][u.param]; }
  const double& operator[](const UncertainParam& u) const { return joint[static_cast<std::size_t>(u.joint)][u.param]; }
  bool operator==(const Deltas&) const = default;
};

struct UncertaintySpec {
  ScenarioSet set = ScenarioSet::Samples;
  long samples = 16;             // draws in the "samples" set
  std::uint64_t seed = 1;        // seed of the draws
  Aggregate aggregate = Aggregate::Worst;  // how robust tuning combines the scenarios
  double cvar_alpha = 0.25;      // CVaR: mean of the worst alpha fraction
  bool Kt_follows_KE = true;     // Kt's error is KE's (one physical constant in SI)
  std::array<ParamUncertainty, kParamInfo.size()> params = default_params();

  // The documented default set: electrical (R, L, KE), motor (Jm, f) and link (m1, J1, K).
  static std::array<ParamUncertainty, kParamInfo.size()> default_params();
  std::vector<std::size_t> varied() const;  // indices of parameters with range > 0
  // The coordinates of an arm of `joints` joints: varied() on every joint, parameter by
  // parameter (K_1, K_2, …); for one joint, varied() with unsuffixed names.
  std::vector<UncertainParam> coordinates(int joints = 1) const;
};

// Deltas with each joint's Kt error set to its KE's when the spec ties them (the sets below are
// tied already).
Deltas tied(Deltas d, const UncertaintySpec& spec);

// The scenario set of an arm of `joints` joints: corners of every coordinate plus centre, or the
// draws 0 … samples-1.
std::vector<Deltas> scenario_deltas(const UncertaintySpec& spec, int joints = 1);
// Draw `index` of the random set; depends only on spec.seed and index (joint 1's is the single
// joint's draw `index`, whatever `joints`).
Deltas sample_deltas(const UncertaintySpec& spec, long index, int joints = 1);
// true = nominal × (1 + delta), parameter by parameter (N untouched).
PlantParams<double> perturbed(const PlantParams<double>& nominal, const JointDeltas& deltas);
// Joints 0 … joints-1 of `plant` set to nominal × (1 + d.joint[j]), N the nominal's.
void perturb_plant(std::array<PlantParams<double>, kMaxJoints>& plant,
                   const std::array<PlantParams<double>, kMaxJoints>& nominal, int joints, const Deltas& d);

// Combines per-scenario costs: mean, worst (max) or CVaR (mean of the ceil(alpha n) largest).
double aggregate(const std::vector<double>& costs, Aggregate how, double alpha);

std::string to_string(Distribution d);
std::string to_string(ScenarioSet s);
std::string to_string(Aggregate a);

}  // namespace fjtune
