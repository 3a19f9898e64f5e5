// Identification speed (issue 4's goal: a 3 s log at 10 kHz, 30,000 rows, seven free parameters,
// identified in under 5 s on the 2-core machine). The log is configs/experiment.toml's noisy,
// quantised experiment; reading it from CSV is timed separately.
#include <benchmark/benchmark.h>

#include <sstream>

#include "fjtune/config.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/simulator.hpp"

namespace {

using namespace fjtune;

const std::string& experiment_csv() {
  static const std::string csv = [] {
    const Scenario sc = load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml");
    return report::experiment_csv(simulate(sc, {1, true}));
  }();
  return csv;
}

void BM_ReadLog30k(benchmark::State& state) {
  for (auto _ : state) {
    std::istringstream in(experiment_csv());
    benchmark::DoNotOptimize(identification::read_log(in, "experiment.csv"));
  }
  state.counters["rows"] = 30001;
}

void BM_Identify30kSevenFree(benchmark::State& state) {
  std::istringstream in(experiment_csv());
  const identification::ExperimentLog log = identification::read_log(in, "experiment.csv");
  const PlantParams<double> nominal;  // the datasheet; the true plant is 20-40 % off
  identification::IdentifyOptions options;
  for (auto _ : state) {
    const identification::IdentifyResult r = identification::identify(log, nominal, options);
    state.counters["iterations"] = r.solver.iterations;
    state.counters["converged"] = r.solver.converged;
  }
}

// Issue 10's goal: 30,000 rows with 8-10 free parameters in under 10 s. Eight: the default seven
// and the link inertia J1 (eta fixed: with it free, eta, K, J1 and m1 scale together unseen; Kt
// apart from KE would add the scaling of Kt, Jm, f, K, J1 and m1).
void BM_Identify30kEightFree(benchmark::State& state) {
  std::istringstream in(experiment_csv());
  const identification::ExperimentLog log = identification::read_log(in, "experiment.csv");
  const PlantParams<double> nominal;
  identification::IdentifyOptions options;
  options.free = identification::parse_free_list("R,L,KE,Jm,f,K,m1,J1", "--free", {}, true);
  for (auto _ : state) {
    const identification::IdentifyResult r = identification::identify(log, nominal, options);
    state.counters["iterations"] = r.solver.iterations;
    state.counters["converged"] = r.solver.converged;
    state.counters["free"] = static_cast<double>(r.free_index.size());
  }
}

}  // namespace

BENCHMARK(BM_ReadLog30k)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Identify30kSevenFree)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Identify30kEightFree)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
