#pragma once
// Robustness of controllers to parameter error (issue 5): how each candidate (a controller with
// its gains and its nominal model) degrades when the true plant is nominal × (1 + delta).
//
//   [uncertainty] ─► sweeps (one parameter at a time, across its box)
//                 ─► Monte Carlo (draw i depends only on the seed and i) ─► statistics, win rates,
//                    envelopes of the link angle and of the motor error
//                 ─► worst case (NLopt: DIRECT-L over the box, then BOBYQA; seeded with the worst
//                    Monte Carlo draw, so it is never better than any draw)
//                 ─► margins (per parameter and side: the largest error for which [spec] holds,
//                    the others nominal; a grid, then bisection)
//
// An arm (docs/model.md section 8): every varied parameter is a coordinate per joint (K_1, K_2, …; see
// uncertainty.hpp), each joint drawn independently; the sweeps and margins take one joint's
// parameter at a time (K_1 alone, then K_2 alone), the worst-case search runs over every
// coordinate, and the costs and spec are on the arm's aggregate metrics.
//
// Every candidate is run on the same plants, so the comparison is pairwise. The cost is the
// tuning cost ([tuning.cost]); the spec margin is min over the bounded metrics of
// 1 - metric / bound (>= 0: acceptable), -1e3 for a run that diverged, and with spec.stable (the
// default) at most -1 - 100 s × the growth rate ln(spectral radius)/Ts of a plant whose
// linearised loop at the hold is unstable (docs/model.md section 10): such a plant fails the spec.
#include <array>
#include <atomic>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fjtune/analysis.hpp"
#include "fjtune/config.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune {
class Ranks;
}

namespace fjtune::robustness {

struct Candidate {
  std::string label;  // e.g. "pi", "smc", "pi_tuned"
  Scenario scenario;  // controller, gains and nominal model; its plant is replaced per run
};

struct Outcome {
  RunStatus status = RunStatus::Ok;
  Metrics metrics;
  double cost = 0.0;    // the tuning cost (finite even for a diverged run)
  double margin = 0.0;  // spec margin, >= 0 when every bound holds
  // spec.stable's part of `margin` (stability_margin below): +inf when the loop at the hold is
  // stable, has no linearisation, or spec.stable is off; so a caller can tell an unstable hold
  // from a missed bound, and score the same run against another spec.
  double stability = std::numeric_limits<double>::infinity();
  bool ran = false;     // false: not simulated (the analysis was interrupted first)
  // Monte Carlo draws and the nominal plant: the linearised loop at the hold on this plant
  // (docs/model.md section 10; available = false for a controller without a linearisation).
  analysis::Margins loop;
  bool meets_spec() const { return margin >= 0.0; }
};

// Of one quantity over the Monte Carlo draws; NaN (null in JSON, "-" in tables) when no draw
// counts (the analysis was interrupted first, or every draw diverged): an empty set has no median.
struct Summary {
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  double mean = kNone, min = kNone, p5 = kNone, p25 = kNone, p50 = kNone, p75 = kNone, p95 = kNone, max = kNone;
  long count = 0;  // values summarised
};

struct Margin {
  double lower = 0, upper = 0;              // relative errors, lower <= 0 <= upper
  bool lower_open = false, upper_open = false;  // the spec still holds at the search limit
  bool fails_at_nominal = false;
  bool computed = false;  // false: the analysis was interrupted first
  long runs = 0;          // simulations the search took (the grid and the bisection rounds)
};

struct WorstCase {
  std::string objective;  // "cost" (maximised) or "margin" (minimised)
  Deltas deltas{};
  Outcome outcome;
  long evaluations = 0;
  bool from_monte_carlo = false;  // no searched point beat the worst draw
};

struct Sweep {
  UncertainParam param;                       // the coordinate swept
  std::vector<double> deltas;
  std::vector<std::vector<Outcome>> outcomes;  // [candidate][point]
};

struct Envelope {
  std::vector<double> t;
  int joints = 1;
  // [candidate * joints + joint]: 5, 50 and 95 % of the link angle q and of the motor error
  // (theta_ref - theta) / N (a single joint: [candidate]).
  std::vector<std::array<std::vector<double>, 3>> q, motor_error;
};

// Which of the four analyses run (fjtune robustness --analyses; default all). Without the Monte
// Carlo the worst-case search starts from the nominal plant alone.
struct Analyses {
  bool sweeps = true, monte_carlo = true, worst = true, margins = true;
  bool all() const { return sweeps && monte_carlo && worst && margins; }
  friend bool operator==(const Analyses&, const Analyses&) = default;
};
// Their names, in this order, as --analyses spells them.
inline constexpr std::array<std::string_view, 4> kAnalysisNames{"sweeps", "montecarlo", "worst", "margins"};
// A comma-separated list of those names (each at most once, at least one); InputError naming the
// unknown entry and listing the valid ones otherwise.
Analyses parse_analyses(const std::string& list);
// The names of those that run, in kAnalysisNames order.
std::vector<std::string> analysis_names(const Analyses& a);

struct Analysis {
  Analyses ran;                                // the analyses run; the others' fields stay empty
  std::vector<std::string> labels;
  int joints = 1;                              // of the candidates' arm
  std::vector<UncertainParam> varied;          // the coordinates (UncertaintySpec::coordinates)
  std::vector<std::pair<double, double>> box;  // [lo, hi] per coordinate
  std::vector<Outcome> nominal;                // [candidate], delta = 0
  std::vector<std::string> nominal_message;    // [candidate]: why its nominal run diverged or failed ("" when ok)
  std::vector<Sweep> sweeps;                   // per varied parameter
  std::vector<Deltas> samples;                 // the Monte Carlo draws (interrupted: the complete prefix)
  std::vector<std::vector<Outcome>> monte_carlo;  // [candidate][draw]
  std::vector<std::array<Summary, kMetricInfo.size()>> metric_summary;  // [candidate][metric]
  std::vector<Summary> cost_summary;
  std::vector<double> spec_probability, divergence_rate;  // [candidate]
  // [candidate], over the draws whose loop has a linearisation: Ms (of the stable draws) and
  // the fraction of draws whose linearised loop at the hold is unstable.
  std::vector<Summary> Ms_summary;
  std::vector<double> unstable_rate;
  std::vector<double> stable_probability;  // P(stable): 1 - unstable_rate

  std::vector<long> linearised_draws;
  std::vector<std::vector<double>> win_rate;  // [a][b]: fraction of draws where a's cost < b's (a draw both diverged on: neither's)
  Envelope envelope;
  std::vector<WorstCase> worst_cost, worst_margin;  // [candidate]
  std::vector<std::vector<Margin>> margins;         // [candidate][varied parameter]
  bool interrupted = false;
  // Whether any candidate has a Monte Carlo draw that did not diverge (distributions to draw).
  bool any_draw_finished() const;
};

// The box searched for each varied parameter: [-range, range], or [1/(1+range) - 1, range] for
// a log-normal error (its 3-sigma interval).
std::pair<double, double> box_of(const ParamUncertainty& u);

// One run of `candidate` on the plant nominal × (1 + d). `log_every` > 0 keeps a log in `run`.
Outcome evaluate(const Candidate& candidate, const Deltas& d, const Config& config, long log_every = 0,
                 SimResult* run = nullptr);

// The linearised loop of `candidate` at the hold on the plant nominal × (1 + d): stability, margins
// and Ms on the Monte Carlo's grid (monte_carlo_grid()), or on analyze's (`fine`): the same values
// to 1e-6 (the crossings and the peak are refined from either grid), the former at a third of the cost.
analysis::Margins loop_margins(const Candidate& candidate, const Deltas& d, bool fine = false);
// The Monte Carlo's frequency grid: 300 log-spaced points and 10 a side of each lightly damped
// pole or zero (analyze's default: 4000 and 60).
analysis::AnalysisOptions monte_carlo_grid();

// The spec margin of a run's metrics (see above).
double spec_margin(const Metrics& m, RunStatus status, const RobustnessSpec& spec);
// spec.stable's part of the margin: +inf when the loop is stable or has no linearisation, else
// -1 - 100 s × ln(spectral radius)/Ts (<= -1).
double stability_margin(const analysis::Margins& loop, double Ts);

// The largest error of coordinate `param` either way within ±limit for which the spec holds.
Margin find_margin(const Candidate& candidate, const UncertainParam& param, const Config& config);
// The same for parameter `param` of the single joint (of joint 1).
Margin find_margin(const Candidate& candidate, std::size_t param, const Config& config);

// All of it. `progress` (may be null) counts this process's simulations; `stop` ends it early
// (interrupted). `which` selects the analyses (the nominal runs always run). With `ranks`
// (fjtune/ranks.hpp; every rank calls this alike) each rank runs its share of the sweep points,
// of each Monte Carlo round's draws, of the worst-case searches and of the margins, and every rank
// returns the whole analysis: the single process's, bit for bit.
Analysis analyse(const std::vector<Candidate>& candidates, const Config& config,
                 const std::atomic<bool>* stop = nullptr, std::atomic<long>* progress = nullptr,
                 const Analyses& which = {}, const Ranks* ranks = nullptr);

}  // namespace fjtune::robustness
