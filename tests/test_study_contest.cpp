// The study's contest (fjtune/study/contest.hpp): its statistics against known truths, the
// demand of a plant against a hand computation, and held-out draws that are never tuning draws.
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

TEST(StudyContest, EveryControllerUnderEveryDesignOnHeldOutDraws) {
  // A tiny budget: the structure and the bookkeeping, not the numbers.
  Config c = load_config(std::nullopt, {"robustness.samples=12", "tuning.starts=1", "tuning.global_evaluations=12",
                                        "tuning.local_evaluations=6"});
  ContestOptions o;
  o.tuning_draws = 3;
  o.robust_starts = 1;
  o.robust_global_evaluations = 8;
  o.robust_local_evaluations = 4;
  o.bootstrap_resamples = 200;
  const Contest k = run_contest(c, o, {}, nullptr, nullptr);
  ASSERT_FALSE(k.interrupted);
  std::size_t contestants = 0;
  for (std::size_t ci = 0; ci < kControllerCount; ++ci) contestants += in_contest(ControllerKind{ci});
  EXPECT_EQ(contestants, 4u);  // PI, SMC, ISMC, STA: the link-side laws are scored on the motor here
  ASSERT_EQ(k.entries.size(), contestants * std::size(kDesignKinds));
  for (const Entry& e : k.entries) {
    const bool pi = e.controller == kind_of<CascadePi>(), sta = e.controller == kind_of<SuperTwisting>();
    if (e.design == DesignKind::Bound) {
      EXPECT_FALSE(e.available) << e.label;  // the PI has no Ks; no designer was given
    } else if (e.design == DesignKind::SensitivityBound && sta) {
      EXPECT_FALSE(e.available) << e.label;  // no linearisation
      EXPECT_NE(e.why_not.find("super-twisting"), std::string::npos);
    } else {
      EXPECT_TRUE(e.available) << e.label;
      EXPECT_EQ(e.scenario.controller, e.controller) << e.label;
    }
    if (e.design == DesignKind::Nominal || e.design == DesignKind::Robust) {
      EXPECT_TRUE(e.tuned.has_value()) << e.label;
    }
    if (e.design == DesignKind::Paper && pi) {
      EXPECT_EQ(e.scenario.gains_of<CascadePi>().kp_theta, c.scenario.gains_of<CascadePi>().kp_theta);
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
  // Every duel of a sliding-mode design is against the PI of the same kind (bound: robust).
  for (const Duel& d : k.duels) {
    EXPECT_NE(k.entries[d.a].controller, kind_of<CascadePi>());
    EXPECT_EQ(k.entries[d.b].controller, kind_of<CascadePi>());
  }
  // The best entry of each controller is one of its own.
  for (std::size_t ci = 0; ci < kControllerCount; ++ci) {
    if (!in_contest(ControllerKind{ci})) {
      EXPECT_EQ(k.best[ci], k.entries.size());  // none
      continue;
    }
    ASSERT_LT(k.best[ci], k.entries.size());
    EXPECT_EQ(k.entries[k.best[ci]].controller.index, ci);
  }
}
