#pragma once
// The study's analysis (no files, no text): gains tuned on one model and assessed on another, and
// the PI-against-SMC comparison rows of a robustness analysis, with who wins each.
#include <atomic>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "fjtune/config.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune::study {

// Gains tuned with plant = nominal = `design` (what an engineer who believes `design` does), and
// how they do on the true plant `truth` (the controller keeps `design` as its model).
struct Design {
  std::string label;
  tuning::TuneResult tuned;
  tuning::Assessment on_truth;
};
// The gear ratio stays the config's. `already_tuned`: the search on `design` done before (not
// repeated); `stop` ends the search early (Interrupted).
Design design_on(const std::string& label, const Config& config, ControllerKind c, const PlantParams<double>& design,
                 const PlantParams<double>& truth, const std::atomic<bool>* stop,
                 const tuning::TuneResult* already_tuned = nullptr);

// One measure of one situation, the PI's value against the SMC's (lower is better unless
// higher_is_better).
struct Row {
  std::string situation, measure;
  double pi, smc;
  bool higher_is_better = false;
};
enum class Winner { Pi, Smc, Tie };
Winner winner(const Row& r);
// "pi", "smc" or "tie".
const char* winner_name(Winner w);

// The PI candidate `pi` against the SMC candidate `smc` of an analysis, each row's situation
// starting with `pair`: the nominal cost; the Monte Carlo median and 95 % cost and P(spec met);
// the worst case's cost; with a linearisation of both, the nominal Ms (unstable: infinite), the
// fraction of unstable draws and the 95 % Ms; the median itae_theta, max_abs_e_q, tv_voltage,
// peak_current; each sweep's cost at the worse end of its box.
std::vector<Row> comparison_rows(const robustness::Analysis& a, std::size_t pi, std::size_t smc, const std::string& pair);

struct Tally {
  long pi = 0, smc = 0;  // rows won (ties count for neither)
};
Tally tally(const std::vector<Row>& rows);

// The cost of candidate c at the worse end of a sweep's box.
double worse_end_cost(const robustness::Sweep& sw, std::size_t c);

// Per swept parameter, the `smc` candidate's cost at the worse end over the `pi` candidate's,
// largest first: the errors that hurt the SMC most against the PI.
std::vector<std::pair<double, std::string>> errors_that_hurt(const robustness::Analysis& a, std::size_t pi, std::size_t smc);

}  // namespace fjtune::study
