#pragma once
// The contest of the study's part 5: PI, SMC, ISMC and STA, each under the same designs (the
// paper's gains, tuned on the nominal model, tuned under a sensitivity bound Ms <= 2, robust-tuned
// and, for the sliding-mode family, Ks sized by the matched-uncertainty bound), scored on
// held-out draws of the uncertainty set (never the draws a robust design was tuned on), the
// plants that no controller can track within the drive's limits counted apart, and every
// comparison given with a bootstrap confidence interval.
//
//   designs (tuning::tune, one per controller and design)
//     ─► held-out draws (seed uncertainty.seed + evaluation_seed_offset), each draw's demand
//        (can the true plant follow the reference within Imax and Vdc at all?)
//     ─► every design on every draw, with a load step on the link during the hold (robustness::evaluate) ─► standings (P(spec) over the
//        trackable draws, median cost) and duels (each sliding-mode design against the PI's
//        design of the same kind: P difference and median-cost ratio, bootstrap intervals)
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "fjtune/analysis.hpp"
#include "fjtune/config.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fjtune::study {

// ---- Statistics ------------------------------------------------------------------------------

// An estimate and its percentile-bootstrap interval.
struct Interval {
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  double estimate = kNone, lo = kNone, hi = kNone;
  bool contains(double v) const { return lo <= v && v <= hi; }
};

// The fraction of `met` that is true, with its percentile-bootstrap interval at `level`:
// `resamples` resamples of the draws with replacement, from a generator seeded with `seed` (the
// same inputs give the same interval, on any machine). Empty input: every field NaN.
Interval bootstrap_probability(const std::vector<char>& met, int resamples, std::uint64_t seed, double level = 0.95);
// P(a) - P(b) over the same draws, resampled in pairs (a paired comparison).
Interval bootstrap_probability_difference(const std::vector<char>& a, const std::vector<char>& b, int resamples,
                                          std::uint64_t seed, double level = 0.95);
// median(a) / median(b) over the same draws, resampled in pairs.
Interval bootstrap_median_ratio(const std::vector<double>& a, const std::vector<double>& b, int resamples,
                                std::uint64_t seed, double level = 0.95);

// ---- What a plant asks of the drive ----------------------------------------------------------

// What following the motor reference exactly asks of the drive of a single joint whose true
// plant is `truth`: the rigid-joint inverse dynamics along the reference (theta = N q_ref,
// the link rigidly following), Kt I = Jm dOmega_ref + f Omega_ref + (J1 a_ref + b1 w_ref +
// m1 g l1 sin q_ref) / (eta N), and the voltage R I + KE Omega_ref (the inductive part is a jump
// at the cubic's acceleration steps, which no drive follows; it is left out), on the sampling grid.
struct Demand {
  double peak_current = 0.0, current_at = 0.0;  // A, and when, s
  double peak_voltage = 0.0, voltage_at = 0.0;  // V, s
};
Demand reference_demand(const Scenario& scenario, const PlantParams<double>& truth);
// Within the drive's limits: peak current <= Imax and peak voltage <= Vdc.
bool within_limits(const Demand& d, const DriveLimits& limits);

// ---- The contest -----------------------------------------------------------------------------

enum class DesignKind { Paper, Nominal, SensitivityBound, Robust, Bound };
inline constexpr DesignKind kDesignKinds[] = {DesignKind::Paper, DesignKind::Nominal, DesignKind::SensitivityBound,
                                              DesignKind::Robust, DesignKind::Bound};
// "paper", "nominal", "Ms<=2" (with the options' bound), "robust", "bound".
std::string design_name(DesignKind k, double Ms_bound = 2.0);

// The controllers in the contest: the motor-side laws. Its costs, spec and designs score the motor
// (itae_theta, section 6's weights), which for the link-side laws of docs/model.md section 12 mostly
// measures their deliberate deflection offset (12.7): they would come out last for the wrong
// reason. They join when the contest scores the link (docs/model.md 12.7's cost; issue 22 item 3).
template <class C>
inline constexpr bool kInContest = !kUsesLink<C>;
inline bool in_contest(ControllerKind c) {
  return visit_controller(c, [](auto tag) { return kInContest<typename decltype(tag)::type>; });
}

struct ContestOptions {
  double Ms_bound = 2.0;                    // the sensitivity design's tuning.constraints.Ms
  // The robust design: the aggregate over `tuning_draws` seeded draws (uncertainty.seed), with a
  // smaller search than the nominal designs' (each evaluation is tuning_draws simulations).
  Aggregate robust_aggregate = Aggregate::Cvar;
  long tuning_draws = 16;
  long robust_starts = 2, robust_global_evaluations = 300, robust_local_evaluations = 150;
  // The held-out draws: robustness.samples of them, seed uncertainty.seed + this offset.
  std::uint64_t evaluation_seed_offset = 1000;
  // What the held-out runs add to the config's scenario when it has no disturbance of its own: a
  // load step on the link during the hold (the tool picks up a part), unknown to every design,
  // so the contest also scores disturbance rejection on the link.
  LinkDisturbance hold_disturbance = {.step_time = 1.5, .step_amplitude = 0.25};
  int bootstrap_resamples = 2000;
  std::uint64_t bootstrap_seed = 1;
  double level = 0.95;
};

// One controller under one design.
struct Entry {
  ControllerKind controller;
  DesignKind design = DesignKind::Paper;
  std::string label;        // "PI robust", "SMC Ms<=2"
  bool available = true;    // false: the design does not apply (why_not says why), not scored
  std::string why_not;
  Scenario scenario;        // the controller and its gains on the config's nominal model
  std::optional<tuning::TuneResult> tuned;  // the search, for the tuned designs
  std::string note;         // e.g. the bound and the Ks it implies
  analysis::Margins loop;   // the linearised loop at the hold, nominal plant
};

// An entry over the held-out draws; P(spec) and the medians over the trackable draws only.
struct Standing {
  Interval p_spec;
  double median_cost = Interval::kNone, p95_cost = Interval::kNone;
  double median_itae_q = Interval::kNone, median_max_abs_e_q = Interval::kNone, median_tv_voltage = Interval::kNone;
  double median_residual_vibration = Interval::kNone;
  double diverged = 0.0;           // fraction of the trackable draws on which it diverged
  long met_on_untrackable = 0;     // untrackable draws on which it met the spec anyway
  robustness::Outcome nominal;     // on the nominal plant
};

// Entry a against entry b on the same trackable draws.
struct Duel {
  std::size_t a = 0, b = 0;
  Interval p_difference;  // P(a) - P(b)
  Interval cost_ratio;    // median cost a / median cost b
  bool p_significant() const { return !p_difference.contains(0.0); }
  bool cost_significant() const { return !cost_ratio.contains(1.0); }
};

struct Contest {
  ContestOptions options;
  std::vector<Entry> entries;
  std::vector<Deltas> tuning_draws;      // what the robust designs were tuned on
  std::vector<Deltas> evaluation_draws;  // the held-out draws
  std::uint64_t evaluation_seed = 0;
  LinkDisturbance disturbance;           // what the held-out runs had
  std::vector<Demand> demand;            // [draw]
  std::vector<char> trackable;           // [draw]
  long trackable_count = 0;
  std::vector<std::vector<robustness::Outcome>> outcomes;  // [entry][draw] (unavailable: empty)
  std::vector<Standing> standings;                         // [entry]
  // Per controller in registry order: the available entry with the highest P(spec) (ties: lower
  // median cost).
  std::vector<std::size_t> best;
  // Each sliding-mode entry against the PI entry of the same design (the bound design against
  // the robust PI), then each controller's best against the best PI.
  std::vector<Duel> duels;
  bool interrupted = false;
};

// The available entry of `controller` with the highest P(spec), ties by the lower median cost,
// among those `keep` accepts (null: all); k.entries.size() when there is none.
// (entries.size() for a controller with no available entry, or not in the contest).
std::size_t best_of(const Contest& k, ControllerKind controller, const std::function<bool(std::size_t)>& keep = nullptr);
// Entry a against entry b on the trackable draws: the paired bootstrap intervals, seeded.
Duel duel(const Contest& k, std::size_t a, std::size_t b, std::uint64_t seed);

// How a sliding-mode controller's Ks is sized by the matched-uncertainty bound: the entry's
// scenario, gains and note (or available = false with the reason). Supplied by the caller (it
// lives in tuning/); absent: the bound designs are listed as not available.
using BoundDesigner = std::function<Entry(const Config& config, ControllerKind controller, const std::atomic<bool>* stop)>;

// Tunes the designs (`tuned_nominal`: searches already run on the nominal model, reused by
// controller) and scores them. `stop` ends it early (interrupted = true, what is complete kept).
Contest run_contest(const Config& config, const ContestOptions& options,
                    const std::vector<std::pair<ControllerKind, tuning::TuneResult>>& tuned_nominal,
                    const BoundDesigner& bound_designer, const std::atomic<bool>* stop);

}  // namespace fjtune::study
