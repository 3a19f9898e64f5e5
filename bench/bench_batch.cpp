// Batched lockstep simulation (issue 13): Monte Carlo runs per second on one core, the scalar
// simulate() against simulate_many() in the same run (every lane bit-identical to simulate()),
// with B = 16, 8, 4 and 1 lanes. The draws are the default [uncertainty] set's, the runs the
// default 2 s at 10 kHz, half PI and half SMC, each with the envelope's thinned log (every 100th
// sample) as the robustness Monte Carlo keeps it. Goal: >= 3,000 runs/s per core.
// The same for the 2-link arm of configs/arm2.toml (its default uncertainty set's draws, both
// joints perturbed). The label names the instruction set the batched loop dispatched to.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "fjtune/batch.hpp"
#include "fjtune/config.hpp"
#include "fjtune/uncertainty.hpp"

namespace {

using namespace fjtune;

std::vector<Scenario> draws(long n) {
  const Config config;
  std::vector<Scenario> out;
  for (long i = 0; i < n; ++i) {
    Scenario s = config.scenario;
    s.controller = i % 2 == 0 ? kind_of<CascadePi>() : kind_of<SlidingMode>();
    perturb_plant(s.plant, s.nominal, 1, sample_deltas(config.uncertainty, i / 2));
    out.push_back(s);
  }
  return out;
}

std::vector<Scenario> arm_draws(long n) {
  const Config config = load_config(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml");
  std::vector<Scenario> out;
  for (long i = 0; i < n; ++i) {
    Scenario s = config.scenario;
    s.controller = i % 2 == 0 ? kind_of<CascadePi>() : kind_of<SlidingMode>();
    perturb_plant(s.plant, s.nominal, 2, sample_deltas(config.uncertainty, i / 2, 2));
    out.push_back(s);
  }
  return out;
}

constexpr long kRuns = 256;

void BM_MonteCarloScalarOneCore(benchmark::State& state) {
  const std::vector<Scenario> sc = draws(kRuns);
  for (auto _ : state)
    for (const Scenario& s : sc) benchmark::DoNotOptimize(simulate(s, {100}).metrics);
  state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(kRuns), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_MonteCarloBatchedOneCore(benchmark::State& state) {
  const std::vector<Scenario> sc = draws(kRuns);
  BatchOptions o;
  o.lanes = static_cast<int>(state.range(0));
  o.log_every = 100;
  o.threads = 1;
  for (auto _ : state) benchmark::DoNotOptimize(simulate_many(sc, o));
  state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(kRuns), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(batch_target());
}

void BM_ArmMonteCarloScalarOneCore(benchmark::State& state) {
  const std::vector<Scenario> sc = arm_draws(kRuns / 4);
  for (auto _ : state)
    for (const Scenario& s : sc) benchmark::DoNotOptimize(simulate(s, {100}).metrics);
  state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(kRuns / 4), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ArmMonteCarloBatchedOneCore(benchmark::State& state) {
  const std::vector<Scenario> sc = arm_draws(kRuns / 4);
  BatchOptions o;
  o.lanes = static_cast<int>(state.range(0));
  o.log_every = 100;
  o.threads = 1;
  for (auto _ : state) benchmark::DoNotOptimize(simulate_many(sc, o));
  state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(kRuns / 4), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(batch_target());
}

}  // namespace

BENCHMARK(BM_MonteCarloScalarOneCore)->Unit(benchmark::kMillisecond)->UseRealTime();
// Arg: lanes B.
BENCHMARK(BM_MonteCarloBatchedOneCore)->Arg(16)->Arg(8)->Arg(4)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ArmMonteCarloScalarOneCore)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ArmMonteCarloBatchedOneCore)->Arg(16)->Arg(8)->Unit(benchmark::kMillisecond)->UseRealTime();
