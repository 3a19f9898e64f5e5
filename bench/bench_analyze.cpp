// Speed of the linear analysis (docs/model.md section 10): the whole analysis as fjtune analyze runs
// it (goal: well under 1 s), the coarser Monte Carlo form, and the stability-only check that
// tuning runs on every candidate (its overhead on a tuning run: BM_TuneDefault, pi vs
// pi_no_stability_check, goal under 10 %), against one 2 s simulation.
#include <benchmark/benchmark.h>

#include "fjtune/analysis.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

Scenario with(ControllerKind c) {
  Scenario s;
  s.controller = c;
  return s;
}

void BM_AnalyzeLoop(benchmark::State& state, ControllerKind c) {
  const Scenario s = with(c);
  for (auto _ : state) benchmark::DoNotOptimize(analysis::analyze_loop(s).Ms);
}

void BM_AnalyzeLoopMonteCarloGrid(benchmark::State& state, ControllerKind c) {
  const Scenario s = with(c);
  const analysis::AnalysisOptions o = robustness::monte_carlo_grid();
  for (auto _ : state) benchmark::DoNotOptimize(analysis::analyze_loop(s, o).Ms);
}

void BM_StabilityOnly(benchmark::State& state, ControllerKind c) {
  const Scenario s = with(c);
  analysis::AnalysisOptions o;
  o.frequency_response = false;
  for (auto _ : state) benchmark::DoNotOptimize(analysis::analyze_loop(s, o).stable);
}

void BM_OneSimulation(benchmark::State& state, ControllerKind c) {
  const Scenario s = with(c);
  for (auto _ : state) benchmark::DoNotOptimize(simulate(s).metrics.itae_theta);
}

}  // namespace

BENCHMARK_CAPTURE(BM_AnalyzeLoop, pi, kind_of<CascadePi>())->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AnalyzeLoop, smc, kind_of<SlidingMode>())->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AnalyzeLoopMonteCarloGrid, pi, kind_of<CascadePi>())->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StabilityOnly, pi, kind_of<CascadePi>())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_StabilityOnly, smc, kind_of<SlidingMode>())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_OneSimulation, pi, kind_of<CascadePi>())->Unit(benchmark::kMillisecond);
