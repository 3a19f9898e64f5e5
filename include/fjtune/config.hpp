#pragma once
// Configuration in TOML: docs/model.md's defaults, then a file, then `--set KEY=VALUE` overrides, each
// key checked against one schema (type, unit, rule). The same schema writes the resolved
// configuration back (with a comment per key) and documents the keys.
//
// A Config is the scenario of one run plus what the commands around it need: the tuning problem
// ([tuning], read by the tuning layer) and the parameter uncertainty ([uncertainty], shared by
// robust tuning and the robustness report). They are plain data here; their meaning lives in
// the layers that use them.
#include <array>
#include <optional>
#include <string_view>
#include <string>
#include <vector>

#include "fjtune/metrics.hpp"
#include "fjtune/scenario.hpp"
#include "fjtune/uncertainty.hpp"

namespace fjtune {

struct GainBounds {
  double lo = 0.0;      // lower bound (0 allowed: then searched in linear scale)
  double hi = 0.0;      // upper bound
  bool fixed = false;   // held at `lo` (= hi), not searched
  // Not given (by a config key, --set or a design): the tuned controller's own default box
  // (its kGains entry) applies, whatever lo and hi say (default_bounds() holds the first
  // registered law's box of the name, for the schema's listing).
  bool is_default = false;
};

struct TuningSpec {
  // Cost = Σ weight × metric, in kMetricInfo's order. docs/model.md: itae_theta + 1e-6 tv_voltage.
  std::array<double, kMetricInfo.size()> weights = default_weights();
  // metric <= bound, in kMetricInfo's order; empty: no constraint.
  std::array<std::optional<double>, kMetricInfo.size()> constraints{};
  // The linearised loop at the hold (docs/model.md section 10), on the config's plant (robust: and on
  // every plant of the set): tuning.constraints.stable, .phase_margin_deg (>=), .gain_margin
  // (>=), .Ms (<=). By default stable with Ms <= 2 (section 10, "Tuning at the hold").
  struct LoopConstraints {
    bool stable = true;                      // never return gains whose linearised loop is unstable
    std::optional<double> phase_margin_deg;  // deg, >= value (unset: none)
    std::optional<double> gain_margin;       // 1, >= value (unset: none)
    std::optional<double> Ms = 2.0;          // 1, <= value ("none": no bound)
    bool any() const { return stable || phase_margin_deg || gain_margin || Ms; }
    bool needs_margins() const { return phase_margin_deg || gain_margin || Ms; }
  } loop;
  // Search box of each gain name, in bound_gains()'s order (tuning.bounds.<gain>, for the tuned
  // controller's gain of that name); unset (is_default), the controller's own box: two decades
  // either side of docs/model.md's value. effective_bounds() resolves one.
  std::vector<GainBounds> bounds = default_bounds();

  std::string global_algorithm = "GN_CRS2_LM";  // or GN_DIRECT_L, GN_ISRES, GN_MLSL_LDS, none
  std::string local_algorithm = "LN_BOBYQA";    // or LN_SBPLX, LN_NELDERMEAD, LN_COBYLA, none
  long starts = 4;                 // independent global + local chains (run in parallel)
  long global_evaluations = 600;   // per start
  long local_evaluations = 300;    // per start
  double time_limit = 120.0;       // s, wall clock for the whole search
  double xtol_rel = 1e-5;          // local stage: relative tolerance on the (scaled) gains
  double ftol_rel = 1e-9;          // local stage: relative tolerance on the cost
  double penalty_weight = 1e3;     // cost added per unit of relative constraint violation
  double bound_margin = 1.2;       // tune --design bound: Ks = bound_margin × the matched-uncertainty bound
  std::uint64_t seed = 1;          // seeds the stochastic algorithms, start by start
  long threads = 0;                // 0: every core
  // The chains in lockstep, each round's candidates (tune --robust: and their plants) in one batch
  // (include/fjtune/batch.hpp): "exact" (bit-identical to the scalar loop), "fast" the same (older
  // configs' name), "off" one by one, each chain on its own.
  std::string batch = "exact";
  // With plant.bldc.enabled (docs/model.md section 11): search on the three-phase plant itself
  // ("three_phase"), or on its DC-equivalent ("dc_equivalent", about 20 times faster per run); either
  // way `fjtune tune` scores the result on the three-phase plant too.
  std::string bldc = "three_phase";

  static std::array<double, kMetricInfo.size()> default_weights();
  static std::vector<GainBounds> default_bounds();
  // The box that tuning `g` (a gain of one controller) searches: the given tuning.bounds.<name>,
  // or g's own controller's default box.
  GainBounds effective_bounds(const GainInfo& g) const;
  // The named costs of `fjtune tune --cost NAME`, each a whole weight vector: "motor" is
  // default_weights() (docs/model.md section 6: itae_theta + 1e-6 tv_voltage), "link" the cost for
  // tuning the link-side laws (section 12.7: itae_q + 1e-6 tv_voltage). Unknown name: none.
  // kNamedCosts lists them for the command line's choices and messages.
  static constexpr std::array<std::string_view, 2> kNamedCosts{"motor", "link"};
  static std::optional<std::array<double, kMetricInfo.size()>> named_weights(std::string_view name);
};

// The robustness report ([spec] and [robustness]): what "still acceptable" means, and how
// hard to look. The uncertainty itself is [uncertainty], shared with robust tuning.
struct RobustnessSpec {
  // metric <= bound, in kMetricInfo's order; unset: no bound. Defaults: max_abs_e_q <= 0.08 rad,
  // itae_theta <= 5e-4 rad s², peak_current <= 8 A, tv_voltage <= 500 V.
  std::array<std::optional<double>, kMetricInfo.size()> spec = default_spec();
  // spec.stable: a plant whose linearised loop at the hold (docs/model.md section 10) is unstable
  // fails the spec, whatever its metrics (a controller without a linearisation: no rule).
  bool stable = true;
  long samples = 1000;            // Monte Carlo draws (seed: uncertainty.seed)
  long sweep_points = 11;         // per parameter, across its range (odd: includes 0)
  double margin_limit = 0.9;      // margins searched up to this relative error either way
  long worst_evaluations = 300;   // per worst-case search (global, then a third as many local)
  long envelope_points = 201;     // time points of the Monte Carlo envelopes
  long threads = 0;               // 0: every core; results do not depend on it
  // The Monte Carlo's, the sweeps' and the margin searches' runs (include/fjtune/batch.hpp): "exact" batched
  // (bit-identical to the scalar loop), "fast" the same (older configs' name), "off" one by one.
  std::string batch = "exact";

  static std::array<std::optional<double>, kMetricInfo.size()> default_spec();
};

struct Config {
  Scenario scenario;
  TuningSpec tuning;
  UncertaintySpec uncertainty;
  RobustnessSpec robustness;
};

// Builds and validates the configuration. Throws InputError naming the file and line (or the
// --set argument), the key and the rule, for a syntax error, an unknown key, a wrong type or an
// unphysical value.
Config load_config(const std::optional<std::string>& path, const std::vector<std::string>& sets = {});
Scenario load_scenario(const std::optional<std::string>& path, const std::vector<std::string>& sets = {});
// The same from TOML text; `name` stands for the file in messages.
Config load_config_text(const std::string& text, const std::string& name, const std::vector<std::string>& sets = {});

// The configuration as TOML that load_config reads back to the same configuration. With
// comments, every key carries its unit and meaning; `header` lines go first, as comments.
std::string to_toml(const Config& config, const std::vector<std::string>& header = {},
                    bool with_comments = true);
std::string to_toml(const Scenario& scenario, const std::vector<std::string>& header = {},
                    bool with_comments = true);

struct KeyDoc {
  std::string key;
  std::string type;           // real, integer, boolean, one of …, array
  std::string unit;
  std::string default_value;  // as written in TOML
  std::string meaning;
};
std::vector<KeyDoc> config_keys();

}  // namespace fjtune
