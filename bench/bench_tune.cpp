// Speed of tuning: the default tuning of each controller (goal: under 10 s on 2 cores), and robust
// tuning over the 2^4 corners (plus centre) of four parameters (goal: under 60 s; issue 13: under
// 10 s with the plants in one lockstep batch), with tuning.batch = off (one by one, the reference),
// exact (batched, the chains in lockstep: the same gains bit for bit; "fast" is the same); and a
// nominal PI tuning with 4 or 16 starts, off and exact (what the lockstep chains make of a larger
// multi-start population: one round's points fill a batch).
#include <benchmark/benchmark.h>

#include "fjtune/config.hpp"
#include "fjtune/tuning/tuner.hpp"

using namespace fjtune;

namespace {

// `stability_check`: tuning.constraints.stable (the default); off, the search of before issue 14.
void BM_TuneDefault(benchmark::State& state, ControllerKind kind, bool stability_check) {
  Config c;
  c.tuning.loop.stable = stability_check;
  for (auto _ : state) {
    const tuning::TuneResult r = tuning::tune(tuning::Problem(c, kind, false));
    state.counters["evaluations"] = static_cast<double>(r.evaluations());
    state.counters["cost"] = r.best.cost;
  }
}

void BM_TuneRobustFourCorners(benchmark::State& state, ControllerKind kind, const char* batch) {
  Config c;
  c.tuning.batch = batch;
  c.uncertainty.set = ScenarioSet::Corners;
  c.uncertainty.params = {};
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    for (const char* name : {"Jm", "m1", "K", "R"})
      if (kParamInfo[i].name == name) c.uncertainty.params[i].range = 0.3;
  for (auto _ : state) {
    const tuning::Problem p(c, kind, true);
    const tuning::TuneResult r = tuning::tune(p);
    state.counters["scenarios"] = static_cast<double>(p.scenarios().size());
    state.counters["evaluations"] = static_cast<double>(r.evaluations());
    state.counters["worst_cost"] = r.best.cost;
  }
}

void BM_TuneStarts(benchmark::State& state, long starts, const char* batch) {
  Config c;
  c.tuning.starts = starts;
  c.tuning.batch = batch;
  for (auto _ : state) {
    const tuning::TuneResult r = tuning::tune(tuning::Problem(c, kind_of<CascadePi>(), false));
    state.counters["evaluations"] = static_cast<double>(r.evaluations());
    state.counters["cost"] = r.best.cost;
  }
}

}  // namespace

BENCHMARK_CAPTURE(BM_TuneStarts, pi_4_off, 4L, "off")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneStarts, pi_4_exact, 4L, "exact")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneStarts, pi_16_off, 16L, "off")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneStarts, pi_16_exact, 16L, "exact")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneDefault, pi, kind_of<CascadePi>(), true)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneDefault, pi_no_stability_check, kind_of<CascadePi>(), false)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneDefault, smc, kind_of<SlidingMode>(), true)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneRobustFourCorners, pi_batch_off, kind_of<CascadePi>(), "off")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneRobustFourCorners, pi_batch_exact, kind_of<CascadePi>(), "exact")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneRobustFourCorners, smc_batch_off, kind_of<SlidingMode>(), "off")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_TuneRobustFourCorners, smc_batch_exact, kind_of<SlidingMode>(), "exact")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
