// tune --design bound (tuning/design.hpp): the matched-uncertainty bound against a hand-computed
// case, and the sliding condition S dS/dt < 0 outside the boundary layer that the designed Ks
// buys on the worst corner of the box, read from the simulator's logged surface S.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/tuning/design.hpp"
#include "fjtune/tuning/tuner.hpp"

using namespace fjtune;
using namespace fjtune::tuning;

namespace {

const ControllerKind kSmc = kind_of<SlidingMode>();

// Only `name` uncertain, ±range, over the corners set (centre, low corner, high corner).
Config only(const std::string& name, double range) {
  Config c;
  for (ParamUncertainty& p : c.uncertainty.params) p.range = 0.0;
  c.uncertainty.params[param_index(name)].range = range;
  c.uncertainty.set = ScenarioSet::Corners;
  return c;
}

// A massless link on a stiff, critically damped spring, on a quintic move: the link follows its
// reference to well within 0.1 % (natural frequency 1240 rad/s against a 1 s move), so that the
// spring torque is J1 a_ref and the load estimate is 0 (m1 = 0).
void stiff_massless_link(Config& c) {
  for (PlantParams<double>* p : {&c.scenario.plant[0], &c.scenario.nominal[0]}) {
    p->m1 = 0.0;
    p->K = 1e4;
    p->Ds = 2.0 * std::sqrt(p->K * p->J1);
  }
  c.scenario.trajectory.type = TrajectoryType::Quintic;
}

// S dS/dt < 0 wherever |S| > phi, sampled: from the first sample with |S| <= phi (the reaching
// phase ends there), |S| must not grow into a sample outside the layer (|S_k+1| > phi and
// |S_k+1| > |S_k|: this also catches S leaving the layer). Returns the samples that break it
// and the samples outside the layer.
std::pair<long, long> sliding_violations(const SimResult& r, double phi) {
  long first = -1, broken = 0, outside = 0;
  for (std::size_t k = 0; k + 1 < r.log.size(); ++k) {
    const double S = r.log[k].channels[0], next = r.log[k + 1].channels[0];
    if (first < 0 && std::abs(S) <= phi) first = static_cast<long>(k);
    if (first < 0) continue;
    if (std::abs(next) > phi) ++outside;
    if (std::abs(next) > phi && std::abs(next) > std::abs(S)) ++broken;
  }
  return {broken, outside};
}

}  // namespace

// Only Jm uncertain, ±30 %, and a link whose spring torque is J1 a_ref (above): on the ideal
// sliding motion delta = (Jm - Jm_nom) N a_ref + J1 a_ref / (eta N), largest on the high corner
// where |a_ref| is: at s = (3 - sqrt 3)/6 of the quintic, |a_ref| = 10 d / (sqrt 3 tf²).
TEST(Design, BoundOfAnInertiaErrorMatchesTheHandComputedValue) {
  Config c = only("Jm", 0.3);
  stiff_massless_link(c);
  const PlantParams<double>& nom = c.scenario.nominal[0];
  const double d = c.scenario.trajectory.qf[0] - c.scenario.trajectory.qi[0];
  const double tf = c.scenario.trajectory.tf;
  const double a_max = 10.0 * d / (std::sqrt(3.0) * tf * tf);
  const double t_max = (3.0 - std::sqrt(3.0)) / 6.0 * tf;
  const double link = nom.J1 / (nom.eta * nom.N);           // N·m per rad/s² of link acceleration
  const double expected = (0.3 * nom.Jm * nom.N + link) * a_max;

  const UncertaintyBound b = matched_uncertainty_bound(c, kSmc);
  EXPECT_EQ(b.scenarios, 3);
  EXPECT_EQ(b.scenario, 2);  // centre, low corner, high corner
  EXPECT_DOUBLE_EQ(b.deltas[param_index("Jm")], 0.3);
  EXPECT_NEAR(b.bound, expected, 2e-3 * expected);
  EXPECT_NEAR(b.terms.inertia, 0.3 * nom.Jm * nom.N * a_max, 1e-4 * expected);  // the reference's own acceleration
  // At the acceleration's or at the deceleration's peak (equal magnitudes).
  EXPECT_TRUE(std::abs(b.at_time - t_max) < 2e-3 || std::abs(b.at_time - (tf - t_max)) < 2e-3) << b.at_time;
  EXPECT_NEAR(b.Ks, 1.2 * b.bound, 1e-15);

  // The nominal plant alone (the centre): only the link's inertia that the rigid estimate misses.
  const std::vector<MatchedTerms> centre = matched_uncertainty_along_reference(c.scenario, kSmc, nom);
  double peak = 0.0;
  for (const MatchedTerms& m : centre) {
    EXPECT_EQ(m.inertia, 0.0);
    EXPECT_EQ(m.friction, 0.0);
    peak = std::max(peak, std::abs(m.total()));
  }
  EXPECT_NEAR(peak, link * a_max, 2e-3 * link * a_max);

  // A margin of 2 doubles Ks and nothing else.
  c.tuning.bound_margin = 2.0;
  const UncertaintyBound b2 = matched_uncertainty_bound(c, kSmc);
  EXPECT_EQ(b2.bound, b.bound);
  EXPECT_NEAR(b2.Ks, 2.0 * b.bound, 1e-15);
}

// Friction and torque constant: on the cubic at its peak speed (t = tf/2, a_ref = 0) the friction
// term is (f/kappa - f_nom) Omega_ref, with kappa = Kt/Kt_nom = 1 + delta_KE (Kt follows KE).
TEST(Design, FrictionAndTorqueConstantTermsFollowTheDerivation) {
  Config c = only("f", 0.5);
  c.uncertainty.params[param_index("KE")].range = 0.1;
  const PlantParams<double>& nom = c.scenario.nominal[0];
  PlantParams<double> truth = nom;
  truth.f = 1.5 * nom.f;
  truth.KE = truth.Kt = 0.9 * nom.Kt;
  const std::vector<MatchedTerms> m = matched_uncertainty_along_reference(c.scenario, kSmc, truth);
  const std::size_t half = static_cast<std::size_t>(std::lround(0.5 / c.scenario.simulation.Ts));
  const double Omega_peak = nom.N * 1.5 * (c.scenario.trajectory.qf[0] - c.scenario.trajectory.qi[0]);  // 1.5 d/tf
  EXPECT_NEAR(m[half].t, 0.5, 1e-12);
  EXPECT_NEAR(m[half].friction, (1.5 / 0.9 - 1.0) * nom.f * Omega_peak, 1e-9);
  EXPECT_NEAR(m[half].inertia, 0.0, 1e-12);
}

// The default box over its corners: the bound the issue measured (0.16 - 0.20 N·m), reached on a
// corner with friction high and the torque constant low.
TEST(Design, DefaultBoxBoundIsWhereTheIssueMeasuredIt) {
  Config c;
  c.uncertainty.set = ScenarioSet::Corners;
  const UncertaintyBound b = matched_uncertainty_bound(c, kSmc);
  EXPECT_EQ(b.scenarios, 257);
  EXPECT_GT(b.bound, 0.15);
  EXPECT_LT(b.bound, 0.21);
  EXPECT_GT(b.deltas[param_index("f")], 0.0);
  EXPECT_LT(b.deltas[param_index("KE")], 0.0);
  // The ISMC's extra terms cancel in dS/dt: the same bound.
  EXPECT_EQ(matched_uncertainty_bound(c, kind_of<IntegralSlidingMode>()).bound, b.bound);
}

// The real truth: with the designed Ks, on the worst corner of the box, the closed loop of
// docs/model.md section 4 keeps S dS/dt < 0 wherever |S| > phi after the reaching phase; with Ks at
// half the bound it does not. The torque limit is lifted (Imax 30 A): it is the actuator's
// limit, not the matched uncertainty's, and the worst corner needs more than Kt_nom 8 A.
TEST(Design, DesignedKsKeepsTheSlidingConditionOnTheWorstCorner) {
  Config c;
  c.uncertainty.set = ScenarioSet::Corners;
  const UncertaintyBound b = matched_uncertainty_bound(c, kSmc);
  Scenario s = c.scenario;
  s.controller = kSmc;
  s.drive.Imax = 30.0;
  perturb_plant(s.plant, s.nominal, 1, b.deltas);
  SlidingMode::Gains& g = s.gains_of<SlidingMode>();
  g.K1 = 1420.0;  // the issue's bound-sized SMC; a layer gain Ks/phi the current loop can follow
  g.phi = 15.0;
  RunOptions o;
  o.log_every = 1;

  g.Ks = b.Ks;
  const SimResult designed = simulate(s, o);
  ASSERT_EQ(designed.status, RunStatus::Ok);
  ASSERT_EQ(designed.channels.at(0).name, "S");
  const auto [broken, outside] = sliding_violations(designed, g.phi);
  EXPECT_EQ(broken, 0) << "of " << outside << " samples outside the layer";
  // Not vacuous: the trajectory comes near the layer's edge (|S| above phi/2 somewhere).
  double peak = 0.0;
  for (const LogRow& row : designed.log) peak = std::max(peak, std::abs(row.channels[0]));
  EXPECT_GT(peak, 0.5 * g.phi);

  g.Ks = 0.5 * b.bound;
  const SimResult undersized = simulate(s, o);
  ASSERT_EQ(undersized.status, RunStatus::Ok);
  const auto [broken_low, outside_low] = sliding_violations(undersized, g.phi);
  EXPECT_GT(broken_low, 0) << "of " << outside_low << " samples outside the layer";
}

TEST(Design, RefusesWhatHasNoSwitchingGainToSize) {
  const Config c;
  EXPECT_THROW(matched_uncertainty_bound(c, kind_of<CascadePi>()), InputError);
  EXPECT_THROW(matched_uncertainty_bound(c, kind_of<SuperTwisting>()), InputError);
  Config arm = c;
  arm.scenario.joints = 2;
  EXPECT_THROW(matched_uncertainty_bound(arm, kSmc), InputError);
  Config none = only("Jm", 0.0);
  stiff_massless_link(none);
  none.scenario.trajectory.qf[0] = 0.0;  // no move, no uncertainty: nothing to bound
  const UncertaintyBound b = matched_uncertainty_bound(none, kSmc);
  EXPECT_EQ(b.bound, 0.0);
  EXPECT_THROW(with_designed_switching_gain(none, b), InputError);
}

// Issue 26 item 10: a user's tuning.bounds.Ks that does not contain the designed Ks is refused, not
// silently replaced (one that contains it is kept and the design holds Ks); a margin that sizes Ks
// above the torque limit is refused before any search, naming the largest usable margin; a margin
// below 1 is said in the bound's line.
TEST(Design, DesignedKsRespectsTheUsersBoxAndTheTorqueLimit) {
  Config c;
  c.uncertainty.set = ScenarioSet::Corners;
  const UncertaintyBound b = matched_uncertainty_bound(c, kSmc);
  ASSERT_GT(b.Ks, 0.0);
  Config boxed = c;
  boxed.tuning.bounds[bound_index("Ks")] = {0.5 * b.Ks, 0.9 * b.Ks, false, false};
  try {
    with_designed_switching_gain(boxed, b);
    ADD_FAILURE() << "a box without the designed Ks was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tuning.bounds.Ks"), std::string::npos) << e.what();
  }
  boxed.tuning.bounds[bound_index("Ks")] = {0.5 * b.Ks, 2.0 * b.Ks, false, false};
  EXPECT_EQ(Problem(with_designed_switching_gain(boxed, b), kSmc, false).initial_gains()[1], b.Ks);

  Config huge = c;
  huge.tuning.bound_margin = 1e300;
  const UncertaintyBound bh = matched_uncertainty_bound(huge, kSmc);
  try {
    with_designed_switching_gain(huge, bh);
    ADD_FAILURE() << "Ks = " << bh.Ks << " above the torque limit " << bh.torque_limit << " was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("torque limit"), std::string::npos) << e.what();
  }

  Config low = c;
  low.tuning.bound_margin = 0.5;
  EXPECT_NE(bound_line(matched_uncertainty_bound(low, kSmc)).find("< 1"), std::string::npos);
  EXPECT_EQ(bound_line(b).find("< 1"), std::string::npos);
}

// The designed config holds Ks at the implied value and searches the others.
TEST(Design, DesignedProblemHoldsKsAndSearchesTheRest) {
  Config c;
  c.uncertainty.set = ScenarioSet::Corners;
  const UncertaintyBound b = matched_uncertainty_bound(c, kSmc);
  const Config d = with_designed_switching_gain(c, b);
  const Problem p(d, kSmc, false);
  EXPECT_EQ(p.dimension(), 2u);  // K1 and phi
  const std::vector<double> g = p.initial_gains();
  EXPECT_EQ(g[1], b.Ks);
  EXPECT_EQ(p.gains_from_unit({0.3, 0.7})[1], b.Ks);
}
