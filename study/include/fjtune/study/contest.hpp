#pragma once
// The contest of the study's part 5: every law of the registry (PI, SMC, ISMC, STA and the
// link-side pdg, sfb, composite), each under the same designs (the paper's gains, or section 12's
// defaults; tuned on the nominal model; tuned under a sensitivity bound Ms <= 2; robust-tuned; for
// the sliding-mode family, Ks sized by the matched-uncertainty bound; for the laws with
// deflection_comp, compensated), scored on the motor and on the link on held-out draws of the
// uncertainty set (never the draws a robust design was tuned on), the plants that no controller can
// track within the drive's limits counted apart, only designs a robot can run (stable at the hold
// with Ms <= 2) called best, and every comparison given with a bootstrap confidence interval.
//
//   designs (tuning::tune, one per controller and design)
//     ─► held-out draws (seed uncertainty.seed + evaluation_seed_offset), each draw's demand
//        (can the true plant follow the reference within Imax and Vdc at all?)
//     ─► every design on every draw, with a load step on the link during the hold (robustness::evaluate) ─► standings (P(spec) over the
//        trackable draws, median cost) and duels (each sliding-mode design against the PI's
//        design of the same kind: P difference and median-cost ratio, bootstrap intervals)
#include <array>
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

enum class DesignKind { Paper, Nominal, SensitivityBound, Robust, Bound, Compensated };
// The menu every law is tried under (Compensated apart: only the laws with deflection_comp).
inline constexpr DesignKind kDesignKinds[] = {DesignKind::Paper, DesignKind::Nominal, DesignKind::SensitivityBound,
                                              DesignKind::Robust, DesignKind::Bound};
// "paper", "nominal", "Ms<=2" (with the options' bound), "robust", "bound", "comp". A link-side law's
// Paper design is "defaults" (docs/model.md section 12's gains: the paper has none).
std::string design_name(DesignKind k, double Ms_bound = 2.0, bool link_side = false);

// Every law of the registry is in the contest, scored twice on the same runs:
// - on the motor: section 6's cost (the config's tuning.cost) and the config's spec. Only the
//   motor-side laws' motor-tuned designs are ranked there: a link-side law's itae_theta mostly
//   measures its deliberate deflection offset (docs/model.md 12.7), and so does a compensated
//   design's (it moves theta_ref by the deflection), so they would come out last for the wrong
//   reason; they are shown, not ranked.
// - on the link: docs/model.md 12.7's cost (itae_q + 1e-6 tv_voltage) and the config's spec
//   without its motor rule (itae_theta), every design ranked.
// The link-side laws' designs are tuned on the link cost; so is the Compensated design of a
// motor-side law that has deflection_comp (deflection_comp on, tuned on the nominal model under the
// default Ms bound: the design whose purpose is the link). The link-side laws compensate by design.
template <class C>
inline constexpr bool kRankedOnMotor = !kUsesLink<C>;
template <class C>
inline constexpr bool kHasDeflectionComp = !kUsesLink<C> && requires(typename C::Gains g) { g.deflection_comp = true; };
bool ranked_on_motor(ControllerKind c);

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
  // Ranking: a design is eligible for "best" only when its linearised loop at the hold on the
  // nominal plant is stable with Ms <= (1 + Ms_tolerance) Ms_bound and its hold is stable on at
  // least `min_stable` of the draws it is scored on (a law without a linearisation, the STA: shown
  // with "-" and eligible, there being nothing to check).
  double Ms_tolerance = 0.01;
  double min_stable = 0.99;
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
  bool link_cost = false;   // tuned on the link cost (a link-side law's tuned designs, Compensated)
  analysis::Margins loop;   // the linearised loop at the hold, nominal plant
};

// An entry over the held-out draws; P(spec) and the medians over the trackable draws only.
struct Standing {
  Interval p_spec;
  double median_cost = Interval::kNone, p95_cost = Interval::kNone;
  double median_itae_q = Interval::kNone, median_max_abs_e_q = Interval::kNone, median_tv_voltage = Interval::kNone;
  double median_residual_vibration = Interval::kNone;
  double diverged = 0.0;           // fraction of the trackable draws on which it diverged
  // Fraction of the trackable draws whose hold is stable (NaN: no linearisation).
  double p_stable = Interval::kNone;
  // On the link (see ranked_on_motor): P(link spec), the link cost's median and 95th percentile,
  // the median |final_e_q|.
  Interval p_spec_link;
  double median_link_cost = Interval::kNone, p95_link_cost = Interval::kNone, median_abs_final_e_q = Interval::kNone;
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
  // The same runs on the link: the link cost and whether the link spec held.
  std::array<double, kMetricInfo.size()> link_weights{};
  RobustnessSpec link_spec;
  std::vector<std::vector<double>> link_cost;  // [entry][draw]
  std::vector<std::vector<char>> link_met;     // [entry][draw]
  std::vector<Standing> standings;                         // [entry]
  // Per controller in registry order: the eligible entry ranked on the motor with the highest
  // P(spec) (ties: lower median cost); entries.size() for none (a link-side law).
  std::vector<std::size_t> best;
  // Each sliding-mode entry against the PI entry of the same design (the bound design against
  // the robust PI), then each controller's best against the best PI.
  std::vector<Duel> duels;
  // On the link: each controller's eligible entry with the highest P(link spec) (ties: lower
  // median link cost), and each one against the PI's.
  std::vector<std::size_t> best_link;
  std::vector<Duel> link_duels;
  bool interrupted = false;
};

// Whether entry e may be called best (ContestOptions' rule), and why not ("" when it may).
std::string ineligible_because(const Contest& k, std::size_t e);
// The available entry of `controller` with the highest P(spec), ties by the lower median cost,
// among those `keep` accepts (null: all); k.entries.size() when there is none. `link`: on the link
// (P(link spec), median link cost).
std::size_t best_of(const Contest& k, ControllerKind controller, const std::function<bool(std::size_t)>& keep = nullptr,
                    bool link = false);
// Entry a against entry b on the trackable draws: the paired bootstrap intervals, seeded.
Duel duel(const Contest& k, std::size_t a, std::size_t b, std::uint64_t seed, bool link = false);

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
