#pragma once
// Parameter uncertainty (MODEL.md section 3): true = nominal × (1 + delta), per parameter.
// One description serves robust tuning and the robustness report: for each parameter a relative
// range and a distribution, and the set of scenarios drawn from it.
//   uniform:   delta ~ U(-range, range)
//   normal:    delta ~ N(0, (range/3)²), clipped to ±range
//   lognormal: 1 + delta = exp(s z), z ~ N(0, 1), s = ln(1 + range) / 3 (always positive)
// The set is the box's 2^k corners plus its centre (k = number of varied parameters), or N
// seeded draws; draw i depends only on the seed and i, whatever the thread count.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fjtune/params.hpp"

namespace fjtune {

enum class Distribution { Uniform, Normal, LogNormal };
enum class ScenarioSet { Corners, Samples };
enum class Aggregate { Mean, Worst, Cvar };

struct ParamUncertainty {
  double range = 0.0;  // relative half-width, 1 (0: not varied)
  Distribution distribution = Distribution::Uniform;
};

using Deltas = std::array<double, kParamInfo.size()>;  // relative errors, in kParamInfo's order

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
};

// Deltas with Kt's error set to KE's when the spec ties them (the sets below are tied already).
Deltas tied(Deltas d, const UncertaintySpec& spec);

// The scenario set: corners plus centre, or the draws 0 … samples-1.
std::vector<Deltas> scenario_deltas(const UncertaintySpec& spec);
// Draw `index` of the random set; depends only on spec.seed and index.
Deltas sample_deltas(const UncertaintySpec& spec, long index);
// true = nominal × (1 + delta), parameter by parameter (N untouched).
PlantParams<double> perturbed(const PlantParams<double>& nominal, const Deltas& deltas);

// Combines per-scenario costs: mean, worst (max) or CVaR (mean of the ceil(alpha n) largest).
double aggregate(const std::vector<double>& costs, Aggregate how, double alpha);

std::string to_string(Distribution d);
std::string to_string(ScenarioSet s);
std::string to_string(Aggregate a);

}  // namespace fjtune
