// Parameter uncertainty sets: see include/fjtune/uncertainty.hpp.
#include "fjtune/uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include <fmt/format.h>

#include "fjtune/random.hpp"

namespace fjtune {
Deltas tied(Deltas d, const UncertaintySpec& spec) {
  if (spec.Kt_follows_KE)
    for (JointDeltas& j : d.joint) j[param_with(kTiedToKE)] = j[param_index("KE")];
  return d;
}

std::array<ParamUncertainty, kParamInfo.size()> UncertaintySpec::default_params() {
  std::array<ParamUncertainty, kParamInfo.size()> p{};
  for (const auto& [name, range] : std::initializer_list<std::pair<std::string_view, double>>{
           {"R", 0.2}, {"L", 0.2}, {"KE", 0.1}, {"Jm", 0.3}, {"f", 0.5}, {"m1", 0.5}, {"J1", 0.3}, {"K", 0.3}})
    p[param_index(name)].range = range;
  return p;
}

std::vector<std::size_t> UncertaintySpec::varied() const {
  std::vector<std::size_t> v;
  for (std::size_t i = 0; i < params.size(); ++i)
    if (params[i].range > 0 && !(Kt_follows_KE && kParamInfo[i].has(kTiedToKE))) v.push_back(i);
  return v;
}

std::vector<UncertainParam> UncertaintySpec::coordinates(int joints) const {
  std::vector<UncertainParam> c;
  for (std::size_t i : varied())
    for (int j = 0; j < joints; ++j)
      c.push_back({i, j, joints == 1 ? std::string(kParamInfo[i].name) : fmt::format("{}_{}", kParamInfo[i].name, j + 1)});
  return c;
}

Deltas sample_deltas(const UncertaintySpec& spec, long index, int joints) {
  Rng rng(spec.seed, static_cast<std::uint64_t>(index) + 1);
  Deltas d{};
  // Joint by joint from one stream: joint 1 draws what the single joint draws, each further
  // joint the next values (independent of the others').
  // The parameters added after the original ones (friction, docs/model.md section 9) draw after every
  // joint's original ones, so that adding them left every earlier draw alone.
  const auto draw = [&](int j, std::size_t i) {
    // Every parameter consumes its draws, varied or not, so that varying one more parameter
    // leaves the others' draws alone.
    const double u = rng.uniform();
    const double z = rng.gaussian();
    const ParamUncertainty& p = spec.params[i];
    if (p.range <= 0) return;
    double& x = d.joint[static_cast<std::size_t>(j)][i];
    switch (p.distribution) {
      case Distribution::Uniform: x = p.range * (2.0 * u - 1.0); break;
      case Distribution::Normal: x = std::clamp(z * p.range / 3.0, -p.range, p.range); break;
      case Distribution::LogNormal: x = std::exp(z * std::log1p(p.range) / 3.0) - 1.0; break;
    }
  };
  for (int j = 0; j < joints; ++j)
    for (std::size_t i = 0; i < kOriginalParamCount; ++i) draw(j, i);
  for (int j = 0; j < joints; ++j)
    for (std::size_t i = kOriginalParamCount; i < spec.params.size(); ++i) draw(j, i);
  d = tied(d, spec);
  return d;
}

std::vector<Deltas> scenario_deltas(const UncertaintySpec& spec, int joints) {
  std::vector<Deltas> out;
  if (spec.set == ScenarioSet::Samples) {
    for (long i = 0; i < spec.samples; ++i) out.push_back(sample_deltas(spec, i, joints));
    return out;
  }
  const std::vector<UncertainParam> v = spec.coordinates(joints);
  out.push_back(Deltas{});  // the centre
  for (unsigned long mask = 0; mask < (1ul << v.size()); ++mask) {
    Deltas d{};
    for (std::size_t j = 0; j < v.size(); ++j) {
      const ParamUncertainty& p = spec.params[v[j].param];
      const bool high = (mask >> j) & 1ul;
      d[v[j]] = p.distribution == Distribution::LogNormal ? (high ? p.range : 1.0 / (1.0 + p.range) - 1.0)
                                                          : (high ? p.range : -p.range);
    }
    d = tied(d, spec);
    out.push_back(d);
  }
  return out;
}

PlantParams<double> perturbed(const PlantParams<double>& nominal, const JointDeltas& deltas) {
  PlantParams<double> p = nominal;
  for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
    if (kParamInfo[i].has(kShared)) continue;
    p.*kParamInfo[i].member = nominal.*kParamInfo[i].member * (1.0 + deltas[i]);
  }
  return p;
}

void perturb_plant(std::array<PlantParams<double>, kMaxJoints>& plant,
                   const std::array<PlantParams<double>, kMaxJoints>& nominal, int joints, const Deltas& d) {
  const std::size_t iJ = param_index("J1");
  for (std::size_t j = 0; j < static_cast<std::size_t>(joints); ++j) {
    plant[j] = perturbed(nominal[j], d.joint[j]);
    plant[j].N = nominal[j].N;
    // Link k >= 2 pivots about its joint (J1 >= m1 l1², docs/model.md section 8): its J1 error is that
    // of its inertia about its centre of mass, so that a heavier link stays a physical one.
    if (j >= 1) {
      const PlantParams<double>& n = nominal[j];
      PlantParams<double>& p = plant[j];
      p.J1 = p.m1 * p.l1 * p.l1 + (n.J1 - n.m1 * n.l1 * n.l1) * (1.0 + d.joint[j][iJ]);
    }
  }
}

double aggregate(const std::vector<double>& costs, Aggregate how, double alpha) {
  if (costs.empty()) return 0.0;
  switch (how) {
    case Aggregate::Mean: return std::accumulate(costs.begin(), costs.end(), 0.0) / static_cast<double>(costs.size());
    case Aggregate::Worst: return *std::max_element(costs.begin(), costs.end());
    case Aggregate::Cvar: {
      std::vector<double> sorted = costs;
      std::sort(sorted.begin(), sorted.end(), std::greater<>());
      const auto k = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(alpha * static_cast<double>(sorted.size()))));
      return std::accumulate(sorted.begin(), sorted.begin() + static_cast<long>(k), 0.0) / static_cast<double>(k);
    }
  }
  return 0.0;
}

std::string to_string(Distribution d) {
  switch (d) {
    case Distribution::Uniform: return "uniform";
    case Distribution::Normal: return "normal";
    case Distribution::LogNormal: return "lognormal";
  }
  return "?";
}
std::string to_string(ScenarioSet s) { return s == ScenarioSet::Corners ? "corners" : "samples"; }
std::string to_string(Aggregate a) {
  switch (a) {
    case Aggregate::Mean: return "mean";
    case Aggregate::Worst: return "worst";
    case Aggregate::Cvar: return "cvar";
  }
  return "?";
}

}  // namespace fjtune
