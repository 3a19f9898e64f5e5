#pragma once
// Gain tuning by optimisation (NLopt) against the time-domain metrics of docs/model.md section 6.
//
//   cost(gains)  = Σ_i w_i metric_i                         ([tuning.cost], default docs/model.md's
//                                                              itae_theta + 1e-6 tv_voltage)
//   violation    = Σ_j max(0, metric_j / b_j - 1)            ([tuning.constraints], metric <= b)
//   merit        = cost + penalty_weight × violation         (what ranks every evaluated point)
//   diverged or non-finite run: cost = 1e6 × (2 - t_stop / t_end), never NaN
//   loop constraints (docs/model.md section 10, on the config's plant at the hold): stable (default
//   on: 100 s × ln(spectral radius)/Ts, plus 1 when unstable), phase_margin_deg and gain_margin
//   (1 - value/bound), Ms (value/bound - 1, default bound 2: docs/model.md section 10, "Tuning at the
//   hold"); they add to the violation like the others, and with `stable` the result is never a
//   candidate whose linearised loop is unstable. Robust: on every plant of the set too.
//
// Robust tuning replaces the single plant by a set of perturbed plants (true = nominal × (1 +
// delta), [uncertainty]) and the cost by their mean, worst case or CVaR; a constraint must hold on
// every plant (the worst violation counts).
//
// The search runs in the unit cube: each free gain is lo (hi/lo)^u (log scale, lo > 0) or
// lo + (hi - lo) u (linear, lo = 0). Each of `starts` chains runs a global stage and a local
// polish from its best point, seeded from (seed, start); the chains run in parallel, and the
// result (the best merit, ties to the lower start) does not depend on the thread count. With
// tuning.batch on they run in lockstep: each round assesses every chain's next point with
// assess_all(), one batch of all their runs; unless a stop or the time limit ends the search,
// every chain takes the same path as alone (tuning.batch = off).
// Algorithms that take inequality constraints (LN_COBYLA, GN_ISRES) get them as such; the others
// see the merit.
//
// An arm (docs/model.md section 8): the search vector is every gain of every joint (gain by gain, joint
// by joint: Kp_1, Kp_2, Ki_1, …; tuning.bounds.<gain> for each joint), in one search with the same
// chains; the cost and the constraints are on the arm's aggregate metrics (sums and maxima over
// the joints, so the default cost is the joints' costs summed). With `joint`, only that joint's
// gains are searched, the others held at the config's values. The loop constraints need the
// linear analysis, which is of one joint: on an arm they are not checked, and the result says
// why (TuneResult::loop_unchecked). Robust tuning perturbs every joint (uncertainty.hpp).
#include <array>
#include <atomic>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fjtune/analysis.hpp"
#include "fjtune/config.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune {
class Ranks;
}

namespace fjtune::tuning {


// The evaluation of one gain set.
struct Assessment {
  double cost = 0.0;        // weighted sum (aggregated over the plants when robust)
  double violation = 0.0;   // relative constraint violation, 0 when feasible
  double merit = 0.0;       // cost + penalty_weight × violation
  bool feasible = true;
  RunStatus status = RunStatus::Ok;  // worst status over the plants
  std::array<double, kMetricInfo.size()> terms{};  // w_i metric_i on the config's plant
  Metrics metrics;          // on the config's plant (the nominal run)
  long worst_scenario = -1; // robust: index of the plant with the largest cost
  // metric_j / b_j - 1 for each constrained metric (constrained_metrics()), worst over the
  // plants; 1e3 for a run that diverged. <= 0 where the constraint holds.
  std::vector<double> constraint_values;
  // The linearised loop at the hold on the config's plant (docs/model.md section 10), when a loop
  // constraint ([tuning.constraints] stable, phase_margin_deg, gain_margin, Ms) asks for it.
  bool loop_checked = false;
  analysis::Margins loop;
  // Robust: the loop constraints hold on every plant of the set as well. How many plants' loops
  // are unstable, and for each active loop constraint the plant (index into scenarios(); -1: the
  // config's plant) where it is worst, with that plant's margins.
  long unstable_plants = 0;
  std::vector<long> loop_worst_scenario;
  std::vector<analysis::Margins> loop_worst;
  bool loop_unstable() const { return loop_checked && ((loop.available && !loop.stable) || unstable_plants > 0); }
  // <= 0 where it holds, in the order stable, phase_margin_deg, gain_margin, Ms (the active
  // ones); robust: the worst over the config's plant and every plant of the set.
  std::vector<double> loop_constraint_values;
};

class Problem {
 public:
  // Replaces the simulation-based assessment (for tests against a known optimum: the same
  // search, scaling and bookkeeping, another cost). Must be thread-safe.
  using Evaluator = std::function<Assessment(const std::vector<double>& gains)>;

  // The problem of tuning `controller` in `config`; robust uses config.uncertainty's set. On an
  // arm, `joint` (0-based) tunes that joint's gains only; InputError when it is not a joint.
  Problem(const Config& config, ControllerKind controller, bool robust, Evaluator evaluator = nullptr,
          std::optional<int> joint = std::nullopt);

  ControllerKind controller() const { return controller_; }
  bool robust() const { return robust_; }
  int joints() const { return base_.joints; }
  std::optional<int> tuned_joint() const { return joint_; }  // 0-based; none: every joint
  // Every gain of every joint (one joint: the controller's kGains in order; an arm: each gain
  // once per joint, gain by gain), with its joint (0-based) and its label ("Kp", or "Kp_2").
  const std::vector<GainInfo>& gains() const { return gains_; }
  int gain_joint(std::size_t i) const { return gain_joints_[i]; }
  const std::string& gain_label(std::size_t i) const { return labels_[i]; }
  const std::vector<std::size_t>& free() const { return free_; }  // indices into gains()
  std::size_t dimension() const { return free_.size(); }
  const std::vector<Deltas>& scenarios() const { return scenarios_; }
  const TuningSpec& spec() const { return spec_; }

  std::vector<double> initial_gains() const;                         // the config's, all gains
  std::vector<double> gains_from_unit(const std::vector<double>& u) const;  // all gains
  std::vector<double> unit_from_gains(const std::vector<double>& g) const;  // free gains, clipped
  Scenario scenario_with(const std::vector<double>& gains) const;    // the config's plant

  // Thread-safe: the problem holds no mutable state. With `ranks` (fjtune/ranks.hpp; every rank
  // calls this alike) a robust problem's plants are split across the ranks, and every rank
  // returns the single process's assessment bit for bit.
  Assessment assess(const std::vector<double>& gains, const Ranks* ranks = nullptr) const;
  // Many candidates at once: every run of every candidate (robust: each one's plants and its
  // nominal plant) in one simulate_many() call (tuning.batch; "off": one by one), on `threads`
  // threads (0: every core); with `ranks` each rank runs its share of all the runs and every rank
  // returns every assessment. Result i is assess(gains[i]) bit for bit, whatever the thread or
  // rank count.
  std::vector<Assessment> assess_all(const std::vector<std::vector<double>>& gains, long threads,
                                     const Ranks* ranks = nullptr) const;
  const std::vector<std::size_t>& constrained_metrics() const { return constrained_; }  // into kMetricInfo
  // How many loop constraints (stable, phase_margin_deg, gain_margin, Ms) are active.
  std::size_t loop_constraint_count() const {
    const TuningSpec::LoopConstraints& l = spec_.loop;
    return (l.stable ? 1u : 0u) + (l.phase_margin_deg ? 1u : 0u) + (l.gain_margin ? 1u : 0u) + (l.Ms ? 1u : 0u);
  }

 private:
  Assessment finish(Assessment a) const;  // violation, feasibility and merit from the rest
  std::vector<Scenario> runs_of(const Scenario& s) const;  // robust: the plants; then s itself
  // runs_of(s)'s results: the plants' (robust), then s's.
  Assessment assessment_of(const Scenario& s, std::span<const Scenario> plants, std::span<const SimResult> runs) const;
  void check_loop(Assessment& a, const Scenario& s, std::span<const Scenario> plants) const;  // the loop constraints
  double scenario_cost(const SimResult& r) const;
  std::vector<double> scenario_constraints(const SimResult& r) const;

  Scenario base_;
  ControllerKind controller_;
  bool robust_;
  TuningSpec spec_;
  UncertaintySpec uncertainty_;
  std::optional<int> joint_;
  std::vector<GainInfo> gains_;
  std::vector<int> gain_joints_;
  std::vector<std::string> labels_;
  std::vector<GainBounds> bounds_;
  std::vector<std::size_t> free_;
  std::vector<std::size_t> constrained_;
  std::vector<Deltas> scenarios_;
  Evaluator evaluator_;
};

struct Evaluation {
  long start = 0;
  std::string stage;          // "initial", "global" or "local"
  std::vector<double> gains;  // all of the controller's gains
  Assessment assessment;
};

struct Progress {
  std::atomic<long> evaluations{0};
  std::atomic<double> best_merit{1e300};
};

enum class TuneStatus { Ok, Infeasible, Interrupted, TimeLimit, Failed };
std::string to_string(TuneStatus s);

struct TuneResult {
  TuneStatus status = TuneStatus::Ok;
  std::string message;
  std::vector<double> gains;      // the best point, all gains
  Assessment best;
  long best_start = 0;
  Assessment initial;             // the config's gains, for comparison
  std::vector<Evaluation> history;  // start by start, in evaluation order
  std::string algorithm;          // e.g. "GN_CRS2_LM + LN_BOBYQA"
  long starts = 0;
  long evaluations() const { return static_cast<long>(history.size()); }
  long rejected_unstable = 0;     // evaluations refused because their linearised loop is unstable
  // Loop constraints asked for but not checked: why the linearised loop has no analysis (e.g.
  // an arm: the analysis is of one joint); empty when they were checked or none was asked for.
  std::string loop_unchecked;
};

// Runs the search. `stop` (may be null) ends it early, as soon as every chain notices (within one
// evaluation; in lockstep, at the next round), with the best point so far and status Interrupted.
// With `ranks` every rank runs every chain, and each round's runs (tuning.batch = off: each
// robust assessment's plants, each chain's collectives on its own Ranks::split()) are split
// across the ranks; the stop and the time limit are decided for all ranks alike
// (a rank stops when any rank's flag is set), so every rank returns the same result.
TuneResult tune(const Problem& problem, const std::atomic<bool>* stop = nullptr, Progress* progress = nullptr,
                const Ranks* ranks = nullptr);

}  // namespace fjtune::tuning
