// Robustness speed (issue 5's goals: 1,000 Monte Carlo draws of both controllers in under 5 s on
// the 2-core machine, at least 400 closed-loop 2 s runs per second; the whole default analysis in
// under 60 s). The draws run as the analysis runs them: evaluate() with the envelope's thinned log.
#include <benchmark/benchmark.h>

#include "fjtune/batch.hpp"
#include "fjtune/config.hpp"
#include "fjtune/parallel.hpp"
#include "fjtune/robustness/robustness.hpp"

namespace {

using namespace fjtune;

std::vector<robustness::Candidate> both(const Config& c) {
  robustness::Candidate pi{"pi", c.scenario}, smc{"smc", c.scenario};
  pi.scenario.controller = kind_of<CascadePi>();
  smc.scenario.controller = kind_of<SlidingMode>();
  return {pi, smc};
}

void BM_MonteCarlo1000BothControllers(benchmark::State& state) {
  const Config config;
  const std::vector<robustness::Candidate> cands = both(config);
  const long N = 1000;
  std::vector<Deltas> draws;
  for (long i = 0; i < N; ++i) draws.push_back(sample_deltas(config.uncertainty, i));
  std::vector<robustness::Outcome> out(2 * N);
  for (auto _ : state) {
    parallel_for(2 * N, 0, [&](long job) {
      SimResult run;
      out[job] = robustness::evaluate(cands[job % 2], draws[job / 2], config, 100, &run);
    });
  }
  state.counters["runs_per_s"] = benchmark::Counter(2.0 * N, benchmark::Counter::kIsIterationInvariantRate);
}

// The Monte Carlo alone as `fjtune robustness --analyses montecarlo` runs it (1,000 draws of both
// controllers, the linearised loop of every draw included), with robustness.batch = off and exact
// (include/fjtune/batch.hpp; the same bits).
void BM_MonteCarloAnalysis(benchmark::State& state, const char* batch) {
  Config config;
  config.robustness.batch = batch;
  const std::vector<robustness::Candidate> cands = both(config);
  robustness::Analyses which{false, true, false, false};
  for (auto _ : state) {
    std::atomic<long> sims{0};
    const robustness::Analysis a = robustness::analyse(cands, config, nullptr, &sims, which);
    benchmark::DoNotOptimize(a.cost_summary);
    state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(sims.load()), benchmark::Counter::kIsRate);
  }
}

// Issue 27's goal: the Monte Carlo as `FJTUNE_THREADS=1 fjtune robustness --controllers pi
// --analyses montecarlo` runs it (each draw's run, outcome, envelope rows and linearised loop with
// its margins and Ms), on one thread, within 1.5x of its own batched simulations without any
// analysis (the baseline: the same draws' runs by simulate_many, the envelope's thinned log), i.e.
// >= 3,000 draws/s per core where the batch reaches its 4,000 or so. Compare draws_per_s of the two.
constexpr long kDraws = 2048;

void BM_MonteCarloPiOneThread(benchmark::State& state) {
  Config config;
  config.robustness.threads = 1;
  config.robustness.samples = kDraws;
  robustness::Candidate pi{"pi", config.scenario};
  pi.scenario.controller = kind_of<CascadePi>();
  robustness::Analyses which{false, true, false, false};
  for (auto _ : state) {
    const robustness::Analysis a = robustness::analyse({pi}, config, nullptr, nullptr, which);
    benchmark::DoNotOptimize(a.cost_summary);
  }
  state.counters["draws_per_s"] = benchmark::Counter(static_cast<double>(kDraws), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_MonteCarloPiBaselineBatchedRunsOneThread(benchmark::State& state) {
  const Config config;
  std::vector<Scenario> draws;
  for (long i = 0; i < kDraws; ++i) {
    Scenario s = config.scenario;
    s.controller = kind_of<CascadePi>();
    perturb_plant(s.plant, s.nominal, 1, sample_deltas(config.uncertainty, i));
    draws.push_back(s);
  }
  BatchOptions bo;
  bo.threads = 1;
  bo.log_every = std::max(1L, draws.front().sample_count() / (config.robustness.envelope_points - 1));
  for (auto _ : state) benchmark::DoNotOptimize(simulate_many(draws, bo).back().metrics.itae_theta);
  state.counters["draws_per_s"] = benchmark::Counter(static_cast<double>(kDraws), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_DefaultAnalysis(benchmark::State& state) {
  const Config config;
  const std::vector<robustness::Candidate> cands = both(config);
  for (auto _ : state) {
    std::atomic<long> sims{0};
    const robustness::Analysis a = robustness::analyse(cands, config, nullptr, &sims);
    benchmark::DoNotOptimize(a.cost_summary);
    state.counters["simulations"] = static_cast<double>(sims.load());
  }
}

}  // namespace

BENCHMARK(BM_MonteCarlo1000BothControllers)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_MonteCarloAnalysis, batch_off, "off")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_MonteCarloAnalysis, batch_exact, "exact")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_MonteCarloPiOneThread)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_MonteCarloPiBaselineBatchedRunsOneThread)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_DefaultAnalysis)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
