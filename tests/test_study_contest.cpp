// The study's contest (fjtune/study/contest.hpp): its statistics against known truths, the
// demand of a plant against a hand computation, and held-out draws that are never tuning draws.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fjtune/config.hpp"
#include "fjtune/study/contest.hpp"
#include "fjtune/uncertainty.hpp"

using namespace fjtune;
using namespace fjtune::study;

namespace {

// Bernoulli(p) draws from an independent generator (not the bootstrap's).
std::vector<char> bernoulli(double p, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution b(p);
  std::vector<char> v(n);
  for (char& c : v) c = b(rng) ? 1 : 0;
  return v;
}

}  // namespace

TEST(StudyContest, BootstrapIntervalOfAProbabilityCoversTheTruthAtItsLevel) {
  // 300 independent experiments of 200 draws at p = 0.3: a 95 % interval must cover p in about
  // 95 % of them. The binomial spread of the coverage over 300 experiments is ±1.3 %; the
  // percentile bootstrap undercovers a little at n = 200, so [0.90, 0.985].
  const double p = 0.3;
  int covered = 0;
  const int experiments = 300;
  for (int k = 0; k < experiments; ++k) {
    const Interval i = bootstrap_probability(bernoulli(p, 200, 1000 + k), 1000, 77 + k);
    EXPECT_LE(i.lo, i.estimate);
    EXPECT_GE(i.hi, i.estimate);
    covered += i.contains(p) ? 1 : 0;
  }
  const double coverage = static_cast<double>(covered) / experiments;
  EXPECT_GT(coverage, 0.90);
  EXPECT_LT(coverage, 0.985);
}

TEST(StudyContest, BootstrapIntervalWidthFollowsTheBinomialStandardError) {
  // n = 1000, p = 0.5: the 95 % interval is about ±1.96 sqrt(p (1-p) / n) = ±0.031.
  const Interval i = bootstrap_probability(bernoulli(0.5, 1000, 5), 4000, 9);
  EXPECT_NEAR(0.5 * (i.hi - i.lo), 1.96 * std::sqrt(0.25 / 1000), 0.004);
  // The same inputs give the same interval (a seeded, platform-independent generator).
  const Interval j = bootstrap_probability(bernoulli(0.5, 1000, 5), 4000, 9);
  EXPECT_EQ(i.lo, j.lo);
  EXPECT_EQ(i.hi, j.hi);
}

TEST(StudyContest, PairedDifferenceAndMedianRatioDetectWhatIsThereAndOnlyThat) {
  // a = b on every draw: the difference is exactly 0 and the ratio exactly 1 in every resample.
  const std::vector<char> a = bernoulli(0.6, 400, 3);
  const Interval same = bootstrap_probability_difference(a, a, 500, 1);
  EXPECT_EQ(same.lo, 0.0);
  EXPECT_EQ(same.hi, 0.0);
  // b: a with 10 % of the draws turned from met to not met: a difference of about +0.1 that a
  // paired interval resolves although each P alone has an interval of ±0.05.
  std::vector<char> b = a;
  int flipped = 0;
  for (std::size_t k = 0; k < b.size() && flipped < 40; ++k)
    if (b[k]) b[k] = 0, ++flipped;
  const Interval d = bootstrap_probability_difference(a, b, 2000, 2);
  EXPECT_NEAR(d.estimate, 0.1, 1e-12);
  EXPECT_GT(d.lo, 0.06);
  EXPECT_LT(d.hi, 0.14);
  // Costs: b = 1.5 a draw by draw, so every resample's median ratio is exactly 1/1.5.
  std::mt19937_64 rng(11);
  std::lognormal_distribution<double> cost(0.0, 1.0);
  std::vector<double> ca(301), cb(301);
  for (std::size_t k = 0; k < ca.size(); ++k) ca[k] = cost(rng), cb[k] = 1.5 * ca[k];
  const Interval r = bootstrap_median_ratio(ca, cb, 500, 4);
  EXPECT_NEAR(r.estimate, 1 / 1.5, 1e-12);
  EXPECT_NEAR(r.lo, 1 / 1.5, 1e-12);
  EXPECT_NEAR(r.hi, 1 / 1.5, 1e-12);
  // Independent costs from one distribution: the ratio's interval contains 1.
  std::vector<double> cc(301);
  for (double& c : cc) c = cost(rng);
  EXPECT_TRUE(bootstrap_median_ratio(ca, cc, 2000, 5).contains(1.0));
}

TEST(StudyContest, DemandIsTheRigidInverseDynamicsAlongTheReference) {
  const Config c = load_config(std::nullopt, {});
  const PlantParams<double>& p = c.scenario.plant[0];
  const Demand d = reference_demand(c.scenario, p);
  // By hand at mid-move (t = tf/2 of the cubic): q = pi/4, w = 1.5 d/tf, a = 0.
  const double dq = M_PI / 2, w = 1.5 * dq, q = M_PI / 4;
  const double Omega = p.N * w;
  const double I_mid = (p.f * Omega + p.m1 * 9.81 * p.l1 * std::sin(q) / (p.eta * p.N)) / p.Kt;
  EXPECT_GE(d.peak_current, I_mid);
  // The voltage peaks where R I + KE Omega does; at mid-move it is at least this.
  EXPECT_GE(d.peak_voltage, p.R * I_mid + p.KE * Omega);
  // At the defaults the plant is within the drive's limits, by a margin of less than 2x.
  EXPECT_TRUE(within_limits(d, c.scenario.drive));
  EXPECT_GT(d.peak_current, 0.5 * c.scenario.drive.Imax);
  // Twice the friction: the demand grows by f Omega / Kt at the peak speed, past Imax.
  PlantParams<double> heavy = p;
  heavy.f = 2 * p.f;
  const Demand h = reference_demand(c.scenario, heavy);
  EXPECT_GE(h.peak_current, I_mid + p.f * Omega / p.Kt - 1e-9);
  EXPECT_FALSE(within_limits(h, c.scenario.drive));
}

namespace {

// A tiny budget for a whole contest: the structure and the bookkeeping, not the numbers. `samples`
// held-out draws, `tuning_draws` for the robust designs, searches of `global` + `local` evaluations.
Config tiny_contest_config(long samples) {
  return load_config(std::nullopt, {"robustness.samples=" + std::to_string(samples), "tuning.starts=1",
                                    "tuning.global_evaluations=12", "tuning.local_evaluations=6"});
}
ContestOptions tiny_contest_options(long tuning_draws, long global, long local, int resamples) {
  ContestOptions o;
  o.tuning_draws = tuning_draws;
  o.robust_starts = 1;
  o.robust_global_evaluations = global;
  o.robust_local_evaluations = local;
  o.bootstrap_resamples = resamples;
  return o;
}

}  // namespace

TEST(StudyContest, EveryControllerUnderEveryDesignOnHeldOutDraws) {
  const Config c = tiny_contest_config(12);
  const ContestOptions o = tiny_contest_options(3, 8, 4, 200);
  const Contest k = run_contest(c, o, {}, nullptr, nullptr);
  ASSERT_FALSE(k.interrupted);
  // Every law of the registry under the menu, and a compensated design for each law with
  // deflection_comp (the four motor-side laws), after the others.
  std::size_t compensable = 0, link_side = 0;
  for_each_controller([&]<class C>(std::type_identity<C>) {
    compensable += kHasDeflectionComp<C>;
    link_side += kUsesLink<C>;
  });
  EXPECT_EQ(compensable, 4u);
  EXPECT_EQ(link_side, 3u);
  ASSERT_EQ(k.entries.size(), kControllerCount * std::size(kDesignKinds) + compensable);
  for (std::size_t i = 0; i < k.entries.size(); ++i) {
    const Entry& e = k.entries[i];
    const bool pi = e.controller == kind_of<CascadePi>(), sta = e.controller == kind_of<SuperTwisting>();
    const bool link = !ranked_on_motor(e.controller);
    EXPECT_EQ(e.design == DesignKind::Compensated, i >= kControllerCount * std::size(kDesignKinds)) << e.label;
    if (e.design == DesignKind::Bound) {
      EXPECT_FALSE(e.available) << e.label;  // the PI and the link-side laws have no Ks; no designer was given
    } else if (e.design == DesignKind::SensitivityBound && sta) {
      EXPECT_FALSE(e.available) << e.label;  // no linearisation
      EXPECT_NE(e.why_not.find("super-twisting"), std::string::npos);
    } else {
      EXPECT_TRUE(e.available) << e.label;
      EXPECT_EQ(e.scenario.controller, e.controller) << e.label;
    }
    if (e.design == DesignKind::Nominal || e.design == DesignKind::Robust || e.design == DesignKind::Compensated) {
      EXPECT_TRUE(e.tuned.has_value()) << e.label;
    }
    // Tuned on the link: the link-side laws' tuned designs and the compensated ones, nothing else.
    EXPECT_EQ(e.link_cost, e.design == DesignKind::Compensated || (link && e.design != DesignKind::Paper)) << e.label;
    if (e.design == DesignKind::Paper) {
      EXPECT_NE(e.label.find(link ? "defaults" : "paper"), std::string::npos) << e.label;
    }
    if (e.design == DesignKind::Compensated) {
      visit_controller(e.controller, [&](auto tag) {
        using C = typename decltype(tag)::type;
        if constexpr (kHasDeflectionComp<C>) {
          EXPECT_TRUE(e.scenario.gains_of<C>().deflection_comp) << e.label;
        }
      });
    }
    if (e.design == DesignKind::Paper && pi) {
      EXPECT_EQ(e.scenario.gains_of<CascadePi>().kp_theta, c.scenario.gains_of<CascadePi>().kp_theta);
    }
  }
  // The link's score of every run, checked against the rules written out here: the link cost of
  // docs/model.md 12.7 and the default spec without its motor rule itae_theta, and a stable hold.
  for (std::size_t e = 0; e < k.entries.size(); ++e) {
    if (!k.entries[e].available) continue;
    for (std::size_t i = 0; i < k.evaluation_draws.size(); ++i) {
      const robustness::Outcome& o = k.outcomes[e][i];
      const Metrics& m = o.metrics;
      if (o.status == RunStatus::Ok) {
        EXPECT_NEAR(k.link_cost[e][i], m.itae_q + 1e-6 * m.tv_voltage, 1e-12 * (1 + m.itae_q)) << e;
      }
      const bool met = o.status == RunStatus::Ok && m.max_abs_e_q <= 0.08 && m.peak_current <= 8 && m.tv_voltage <= 500 &&
                       std::isinf(o.stability);
      EXPECT_EQ(static_cast<bool>(k.link_met[e][i]), met) << k.entries[e].label << " draw " << i;
      // The motor verdict is the link's and the motor rule.
      EXPECT_EQ(o.meets_spec(), met && m.itae_theta <= 5e-4) << k.entries[e].label << " draw " << i;
    }
  }
  // Held out: no evaluation draw is a tuning draw, and the seeds differ.
  ASSERT_EQ(k.tuning_draws.size(), 3u);
  ASSERT_EQ(k.evaluation_draws.size(), 12u);
  EXPECT_NE(k.evaluation_seed, c.uncertainty.seed);
  for (const Deltas& t : k.tuning_draws)
    for (const Deltas& e : k.evaluation_draws) EXPECT_FALSE(t == e);
  // The robust designs were tuned on exactly the draws recorded.
  UncertaintySpec tuning_spec = c.uncertainty;
  tuning_spec.samples = 3;
  EXPECT_TRUE(k.tuning_draws == scenario_deltas(tuning_spec, 1));
  // Trackable draws are those whose demand is within the limits; the standings count only them.
  long trackable = 0;
  for (std::size_t i = 0; i < k.demand.size(); ++i) {
    EXPECT_EQ(static_cast<bool>(k.trackable[i]), within_limits(k.demand[i], c.scenario.drive));
    trackable += k.trackable[i];
  }
  EXPECT_EQ(trackable, k.trackable_count);
  // Every duel of a sliding-mode design is against the PI of the same kind (bound: robust), both
  // ranked on the motor; the link's duels against the PI's best design on the link.
  for (const Duel& d : k.duels) {
    EXPECT_NE(k.entries[d.a].controller, kind_of<CascadePi>());
    EXPECT_EQ(k.entries[d.b].controller, kind_of<CascadePi>());
    EXPECT_TRUE(ranked_on_motor(k.entries[d.a].controller) && !k.entries[d.a].link_cost) << k.entries[d.a].label;
  }
  for (const Duel& d : k.link_duels) EXPECT_EQ(d.b, k.best_link[kind_of<CascadePi>().index]);
  if (k.best_link[kind_of<CascadePi>().index] < k.entries.size()) {
    std::size_t with_best = 0;
    for (std::size_t ci = 0; ci < kControllerCount; ++ci) with_best += ci != kind_of<CascadePi>().index && k.best_link[ci] < k.entries.size();
    EXPECT_EQ(k.link_duels.size(), with_best);  // one per other law with an eligible design
  }
  // The sensitivity design under the config's own bound (Ms <= 2, the default) is the nominal search,
  // reused: the same gains and the same result.
  for (std::size_t e = 1; e < k.entries.size(); ++e) {
    const Entry &x = k.entries[e], &prev = k.entries[e - 1];
    if (x.design != DesignKind::SensitivityBound || !x.available) continue;
    ASSERT_EQ(prev.design, DesignKind::Nominal);
    for (const GainInfo& g : gains_of(x.controller)) EXPECT_EQ(gain(x.scenario, g), gain(prev.scenario, g)) << x.label << " " << g.name;
    EXPECT_EQ(x.tuned->best.cost, prev.tuned->best.cost) << x.label;
  }
  // The best entry of each controller is one of its own and one a robot can run; none only when
  // no design of that controller is eligible. On the motor, no link-side law and no design tuned
  // on the link is ranked.
  for (int link = 0; link < 2; ++link)
    for (std::size_t ci = 0; ci < kControllerCount; ++ci) {
      const std::size_t b = link ? k.best_link[ci] : k.best[ci];
      if (!link && !ranked_on_motor(ControllerKind{ci})) {
        EXPECT_EQ(b, k.entries.size());
        continue;
      }
      if (b == k.entries.size()) {
        for (std::size_t e = 0; e < k.entries.size(); ++e) {
          if (k.entries[e].controller.index == ci && (link || !k.entries[e].link_cost)) {
            EXPECT_FALSE(ineligible_because(k, e).empty()) << k.entries[e].label;
          }
        }
        continue;
      }
      EXPECT_EQ(k.entries[b].controller.index, ci);
      EXPECT_EQ(ineligible_because(k, b), "");
      if (!link) {
        EXPECT_FALSE(k.entries[b].link_cost);
      }
    }
}

TEST(StudyContest, ASensitivityBoundOtherThanTheConfigsIsItsOwnSearch) {
  // Ms <= 1.5 against the default tuning's Ms <= 2: the sensitivity design is searched under 1.5
  // (its loop holds it, or the search says it could not), not the nominal design's gains again.
  const Config c = tiny_contest_config(4);
  ContestOptions o = tiny_contest_options(2, 4, 2, 50);
  o.Ms_bound = 1.5;
  const Contest k = run_contest(c, o, {}, nullptr, nullptr);
  ASSERT_FALSE(k.interrupted);
  std::size_t checked = 0;
  for (const Entry& x : k.entries) {
    if (x.design != DesignKind::SensitivityBound || !x.available) continue;
    EXPECT_EQ(x.label.substr(x.label.find(' ') + 1), "Ms<=1.5");
    ASSERT_TRUE(x.tuned.has_value()) << x.label;
    EXPECT_TRUE(x.tuned->status == tuning::TuneStatus::Infeasible || (x.loop.stable && x.loop.Ms <= 1.5 * 1.001))
        << x.label << ": Ms " << x.loop.Ms << ", " << to_string(x.tuned->status);
    ++checked;
  }
  EXPECT_EQ(checked, 6u);  // every law with a linearisation: all but the STA
}

TEST(StudyContest, OnlyDesignsARobotCanRunAreCalledBest) {
  // The rule on hand-made standings: a better P(spec) loses to an eligible design when its loop at
  // the hold has Ms above the bound, is unstable, or its hold is unstable on too many draws.
  Contest k;
  const auto add = [&](double p, double cost, bool stable, double Ms, double p_stable) {
    Entry e;
    e.controller = kind_of<CascadePi>();
    e.label = fmt::format("PI {}", k.entries.size());
    e.loop.available = true, e.loop.stable = stable, e.loop.has_frequency_response = true, e.loop.Ms = Ms;
    k.entries.push_back(e);
    Standing s;
    s.p_spec.estimate = p, s.median_cost = cost, s.p_stable = p_stable;
    s.p_spec_link.estimate = p, s.median_link_cost = cost;
    k.standings.push_back(s);
  };
  add(0.80, 1.0, true, 1.9, 1.0);    // 0: eligible
  add(0.95, 1.0, true, 2.5, 1.0);    // 1: Ms too high
  add(0.95, 1.0, false, 1.5, 1.0);   // 2: unstable at the hold
  add(0.95, 1.0, true, 1.5, 0.98);   // 3: unstable on 2 % of its draws
  add(0.80, 0.5, true, 2.015, 0.99); // 4: eligible (within 1 % of the bound, 99 % stable), cheaper than 0
  EXPECT_EQ(ineligible_because(k, 0), "");
  EXPECT_NE(ineligible_because(k, 1).find("Ms 2.5"), std::string::npos);
  EXPECT_EQ(ineligible_because(k, 2), "unstable at the hold");
  EXPECT_NE(ineligible_because(k, 3).find("98.0 %"), std::string::npos);
  EXPECT_EQ(ineligible_because(k, 4), "");
  EXPECT_EQ(best_of(k, kind_of<CascadePi>()), 4u);
  EXPECT_EQ(best_of(k, kind_of<CascadePi>(), nullptr, true), 4u);
  // A design tuned on the link is not ranked on the motor, only on the link.
  k.entries[4].link_cost = true;
  EXPECT_EQ(best_of(k, kind_of<CascadePi>()), 0u);
  EXPECT_EQ(best_of(k, kind_of<CascadePi>(), nullptr, true), 4u);
  // A link-side law is never ranked on the motor.
  for (Entry& e : k.entries) e.controller = kind_of<StateFeedback>();
  EXPECT_EQ(best_of(k, kind_of<StateFeedback>()), k.entries.size());
  EXPECT_EQ(best_of(k, kind_of<StateFeedback>(), nullptr, true), 4u);
}
