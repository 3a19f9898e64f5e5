// The study's analysis (see fjtune/study/comparison.hpp).
#include "fjtune/study/comparison.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "fjtune/analysis.hpp"

namespace fjtune::study {

Design design_on(const std::string& label, const Config& config, ControllerKind c, const PlantParams<double>& design,
                 const PlantParams<double>& truth, const std::atomic<bool>* stop, const tuning::TuneResult* already_tuned) {
  Config d = config;
  d.scenario.plant[0] = d.scenario.nominal[0] = design;
  d.scenario.plant[0].N = d.scenario.nominal[0].N = config.scenario.plant[0].N;
  Design out{label, already_tuned ? *already_tuned : tuning::tune(tuning::Problem(d, c, false), stop), {}};
  Config check = d;
  check.scenario.plant[0] = truth;
  out.on_truth = tuning::Problem(check, c, false).assess(out.tuned.gains);
  return out;
}

Winner winner(const Row& r) {
  if (r.pi == r.smc) return Winner::Tie;
  return (r.higher_is_better ? r.pi > r.smc : r.pi < r.smc) ? Winner::Pi : Winner::Smc;
}

const char* winner_name(Winner w) { return w == Winner::Pi ? "pi" : w == Winner::Smc ? "smc" : "tie"; }

double worse_end_cost(const robustness::Sweep& sw, std::size_t c) {
  return std::max(sw.outcomes[c].front().cost, sw.outcomes[c].back().cost);
}

std::vector<Row> comparison_rows(const robustness::Analysis& a, std::size_t pi, std::size_t smc, const std::string& pair) {
  std::vector<Row> rows;
  rows.push_back({pair + ", nominal plant", "cost", a.nominal[pi].cost, a.nominal[smc].cost});
  rows.push_back({pair + ", Monte Carlo", "median cost", a.cost_summary[pi].p50, a.cost_summary[smc].p50});
  rows.push_back({pair + ", Monte Carlo", "95 % cost", a.cost_summary[pi].p95, a.cost_summary[smc].p95});
  rows.push_back({pair + ", Monte Carlo", "P(spec met)", a.spec_probability[pi], a.spec_probability[smc], true});
  rows.push_back({pair + ", worst case in the box", "cost", a.worst_cost[pi].outcome.cost, a.worst_cost[smc].outcome.cost});
  // The linearised loop at the hold (docs/model.md section 10): an unstable loop counts as infinitely
  // sensitive, so a controller whose gains are unstable at the hold never wins these rows.
  const auto Ms_of = [](const analysis::Margins& m) {
    return m.available && m.stable ? m.Ms : std::numeric_limits<double>::infinity();
  };
  if (a.nominal[pi].loop.available && a.nominal[smc].loop.available) {
    rows.push_back({pair + ", linearised loop at the hold, nominal plant", "Ms (unstable: inf)", Ms_of(a.nominal[pi].loop),
                    Ms_of(a.nominal[smc].loop)});
    rows.push_back({pair + ", linearised loop at the hold, Monte Carlo", "fraction of draws unstable", a.unstable_rate[pi],
                    a.unstable_rate[smc]});
    rows.push_back({pair + ", linearised loop at the hold, Monte Carlo", "95 % Ms of the stable draws", a.Ms_summary[pi].p95,
                    a.Ms_summary[smc].p95});
  }
  for (const char* m : {"itae_theta", "max_abs_e_q", "tv_voltage", "peak_current"}) {
    const std::size_t k = metric_index(m);
    rows.push_back({pair + ", Monte Carlo", fmt::format("median `{}`", m), a.metric_summary[pi][k].p50, a.metric_summary[smc][k].p50});
  }
  for (const robustness::Sweep& sw : a.sweeps) {
    rows.push_back({fmt::format("{}, `{}` error alone (worse end of ±{:.0f} %)", pair, sw.param.name,
                                100 * std::max(std::abs(sw.deltas.front()), std::abs(sw.deltas.back()))),
                    "cost", worse_end_cost(sw, pi), worse_end_cost(sw, smc)});
  }
  return rows;
}

Tally tally(const std::vector<Row>& rows) {
  Tally t;
  for (const Row& r : rows) {
    const Winner w = winner(r);
    if (w != Winner::Tie) (w == Winner::Pi ? t.pi : t.smc) += 1;
  }
  return t;
}

std::vector<std::pair<double, std::string>> errors_that_hurt(const robustness::Analysis& a, std::size_t pi, std::size_t smc) {
  std::vector<std::pair<double, std::string>> hurts;
  for (const robustness::Sweep& sw : a.sweeps)
    hurts.emplace_back(worse_end_cost(sw, smc) / worse_end_cost(sw, pi), sw.param.name);
  std::sort(hurts.rbegin(), hurts.rend());
  return hurts;
}

}  // namespace fjtune::study
