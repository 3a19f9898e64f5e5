// Gain tuning: known optima through the same search, real tuning gains, constraints, divergence,
// robustness and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>

#include <Eigen/Dense>

#include "fjtune/config.hpp"
#include "fjtune/tuning/tuner.hpp"

using namespace fjtune;
using namespace fjtune::tuning;

namespace {

// A quadratic bowl in log10 of the PI gains, minimum 1 at `optimum`; constraint: none.
Assessment bowl(const std::vector<double>& g, const std::vector<double>& optimum) {
  Assessment a;
  a.cost = 1.0;
  for (std::size_t i = 0; i < g.size(); ++i) a.cost += std::pow(std::log10(g[i] / optimum[i]), 2);
  return a;
}

Config small_budget(long starts = 2, long global = 150, long local = 150) {
  Config c;
  c.tuning.starts = starts;
  c.tuning.global_evaluations = global;
  c.tuning.local_evaluations = local;
  return c;
}

}  // namespace

TEST(Tuning, EveryAlgorithmChainFindsAKnownOptimum) {
  const std::vector<double> optimum{300.0, 0.02, 1.5};  // inside the default box, off its grid
  struct Chain { const char* global; const char* local; };
  for (const Chain& ch : {Chain{"GN_CRS2_LM", "LN_BOBYQA"}, Chain{"GN_DIRECT_L", "LN_SBPLX"},
                          Chain{"GN_ISRES", "LN_COBYLA"}, Chain{"GN_MLSL_LDS", "LN_NELDERMEAD"},
                          Chain{"none", "LN_BOBYQA"}, Chain{"GN_CRS2_LM", "none"}}) {
    Config c = small_budget(2, 600, 400);
    c.tuning.global_algorithm = ch.global;
    c.tuning.local_algorithm = ch.local;
    const Problem p(c, kind_of<CascadePi>(), false, [&](const std::vector<double>& g) { return bowl(g, optimum); });
    const TuneResult r = tune(p);
    ASSERT_EQ(r.status, TuneStatus::Ok) << ch.global << " + " << ch.local << ": " << r.message;
    const double tolerance = std::string(ch.local) == "none" ? 0.05 : 2e-3;  // global only is coarser
    for (std::size_t i = 0; i < optimum.size(); ++i)
      EXPECT_NEAR(std::log10(r.gains[i] / optimum[i]), 0.0, tolerance) << ch.global << " + " << ch.local << ", gain " << i;
    EXPECT_LT(r.best.cost, 1.0 + 3 * tolerance * tolerance);
  }
}

TEST(Tuning, FixedGainsStayFixedAndBoundsHold) {
  Config c = small_budget();
  c.tuning.bounds[1] = {0.01, 0.01, true};  // kp_omega fixed
  c.tuning.bounds[0] = {10.0, 100.0, false};  // kp_theta boxed below the bowl's optimum
  const Problem p(c, kind_of<CascadePi>(), false, [](const std::vector<double>& g) { return bowl(g, {300.0, 0.02, 1.5}); });
  EXPECT_EQ(p.dimension(), 2u);
  const TuneResult r = tune(p);
  EXPECT_EQ(r.gains[1], 0.01);
  EXPECT_NEAR(r.gains[0], 100.0, 1e-3);  // pressed against its upper bound
  EXPECT_NEAR(r.gains[2], 1.5, 1.5e-2);
}

// Every controller of the registry searches its own default boxes (its kGains), not another
// law's of the same gain name: the config's unset entries here hold other boxes, and are not used;
// a given one is.
TEST(Tuning, EachControllerSearchesItsOwnDefaultBoxUnlessOneIsGiven) {
  for_each_controller([&](auto tag) {
    using C = typename decltype(tag)::type;
    Config c;
    c.scenario.controller = kind_of<C>();
    for (GainBounds& b : c.tuning.bounds) b = {b.lo * 0.5, b.hi * 3.0, false, true};  // another law's box, unset
    const Problem p(c, kind_of<C>(), false, [](const std::vector<double>&) { return Assessment{}; });
    ASSERT_EQ(p.dimension(), C::kGains.size()) << C::kName;
    const std::vector<double> lo = p.gains_from_unit(std::vector<double>(p.dimension(), 0.0));
    const std::vector<double> hi = p.gains_from_unit(std::vector<double>(p.dimension(), 1.0));
    for (std::size_t i = 0; i < C::kGains.size(); ++i) {
      EXPECT_NEAR(lo[i], C::kGains[i].lo, 1e-12 * C::kGains[i].hi) << C::kName << "." << C::kGains[i].name;
      EXPECT_NEAR(hi[i], C::kGains[i].hi, 1e-12 * C::kGains[i].hi) << C::kName << "." << C::kGains[i].name;
    }
    // Given (a config key or --set), the entry is the box.
    const auto& g0 = C::kGains[0];
    c.tuning.bounds[bound_index(g0.name)] = {g0.lo * 2.0, g0.hi * 0.5, false};
    const Problem given(c, kind_of<C>(), false, [](const std::vector<double>&) { return Assessment{}; });
    EXPECT_NEAR(given.gains_from_unit(std::vector<double>(given.dimension(), 0.0))[0], g0.lo * 2.0, 1e-12 * g0.hi) << C::kName;
  });
}

TEST(Tuning, TuningLowersTheDefaultCostOfBothControllers) {
  for (ControllerKind kind : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    const Problem p(small_budget(), kind, false);
    const TuneResult r = tune(p);
    ASSERT_EQ(r.status, TuneStatus::Ok) << r.message;
    // The default cost is docs/model.md's itae_theta + 1e-6 tv_voltage at the default gains.
    const Metrics m0 = simulate([&] { Scenario s; s.controller = kind; return s; }()).metrics;
    EXPECT_DOUBLE_EQ(r.initial.cost, m0.itae_theta + 1e-6 * m0.tv_voltage);
    EXPECT_LT(r.best.cost, 0.7 * r.initial.cost) << to_string(kind);
    // The reported best is what the gains give when simulated again.
    const Assessment again = p.assess(r.gains);
    EXPECT_EQ(again.cost, r.best.cost);
  }
}

TEST(Tuning, ConstraintsAreHonouredByTheReturnedGains) {
  // The move needs about 6.2 A at the default and tuned gains; ask for 5.5 A, which only a
  // controller that lags the reference can meet (the default gains break it).
  for (const char* local : {"LN_COBYLA", "LN_BOBYQA"}) {  // native constraints, and the penalty
    Config c = small_budget();
    c.tuning.local_algorithm = local;
    for (std::size_t j = 0; j < kMetricInfo.size(); ++j)
      if (kMetricInfo[j].name == "peak_current") c.tuning.constraints[j] = 5.5;
    const Problem p(c, kind_of<CascadePi>(), false);
    const TuneResult r = tune(p);
    EXPECT_EQ(r.status, TuneStatus::Ok) << local << ": " << r.message;
    EXPECT_TRUE(r.best.feasible) << local;
    EXPECT_LE(r.best.metrics.peak_current, 5.5) << local;
    EXPECT_GT(r.best.metrics.peak_current, 5.3) << local;  // the constraint is active at the optimum
    EXPECT_FALSE(r.initial.feasible);
  }
}

TEST(Tuning, AnUnstableRegionIsSurvivedWithFiniteCosts) {
  // Open the limits so that high speed gains really diverge, and let the box reach them.
  Config c = small_budget(2, 120, 60);
  c.scenario.drive.Vdc = 1e9;
  c.scenario.drive.Imax = 1e9;
  c.tuning.bounds[1] = {1e-4, 10.0, false};
  c.tuning.loop.Ms.reset();  // the unconstrained search, which reaches the unstable region
  const Problem p(c, kind_of<CascadePi>(), false);
  const TuneResult r = tune(p);
  long diverged = 0;
  for (const Evaluation& e : r.history) {
    EXPECT_TRUE(std::isfinite(e.assessment.cost));
    EXPECT_TRUE(std::isfinite(e.assessment.merit));
    if (e.assessment.status == RunStatus::Diverged) {
      ++diverged;
      EXPECT_GE(e.assessment.cost, kDivergedCost);
    }
  }
  EXPECT_GT(diverged, 0);  // the search did meet the unstable region
  EXPECT_EQ(r.best.status, RunStatus::Ok);
  EXPECT_LT(r.best.cost, r.initial.cost);
}

TEST(Tuning, RobustGainsAreNoWorseOnTheWorstScenarioOfTheirSet) {
  Config c = small_budget(2, 150, 100);
  c.uncertainty.set = ScenarioSet::Corners;
  c.uncertainty.params = {};
  for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
    if (kParamInfo[i].name == "Jm") c.uncertainty.params[i].range = 0.5;
    if (kParamInfo[i].name == "m1") c.uncertainty.params[i].range = 0.5;
  }
  c.uncertainty.aggregate = Aggregate::Worst;
  // Without the default Ms <= 2, which robust tuning asks of every plant and nominal tuning of
  // one: the same constraints on both, so that the robust search can only do better on its set.
  c.tuning.loop.Ms.reset();
  const Problem nominal(c, kind_of<SlidingMode>(), false);
  const Problem robust(c, kind_of<SlidingMode>(), true);
  EXPECT_EQ(robust.scenarios().size(), 5u);  // 4 corners and the centre
  const TuneResult rn = tune(nominal);
  const TuneResult rr = tune(robust);
  const double worst_of_nominal_gains = robust.assess(rn.gains).cost;
  EXPECT_LE(rr.best.cost, worst_of_nominal_gains);
  EXPECT_GE(rr.best.cost, robust.assess(rr.gains).cost - 1e-15);  // it is the worst case
}

TEST(Tuning, SameSeedSameResultWhateverTheThreadCount) {
  Config c = small_budget(3, 100, 60);
  c.tuning.threads = 1;
  const TuneResult one = tune(Problem(c, kind_of<CascadePi>(), false));
  c.tuning.threads = 2;
  const TuneResult two = tune(Problem(c, kind_of<CascadePi>(), false));
  EXPECT_EQ(one.gains, two.gains);
  EXPECT_EQ(one.best.cost, two.best.cost);
  ASSERT_EQ(one.history.size(), two.history.size());
  for (std::size_t i = 0; i < one.history.size(); ++i) EXPECT_EQ(one.history[i].gains, two.history[i].gains);
  c.tuning.seed = 2;
  const TuneResult other = tune(Problem(c, kind_of<CascadePi>(), false));
  EXPECT_NE(other.history[5].gains, one.history[5].gains);  // the seed matters
}

TEST(Tuning, AStopRequestEndsTheSearchWithTheBestSoFar) {
  const std::atomic<bool> stop{true};
  const Problem p(small_budget(), kind_of<CascadePi>(), false);
  const TuneResult r = tune(p, &stop);
  EXPECT_EQ(r.status, TuneStatus::Interrupted);
  EXPECT_EQ(r.gains, p.initial_gains());
  EXPECT_EQ(r.best.cost, r.initial.cost);
}

// docs/model.md section 10: the PI gains that minimise the default 2 s cost leave the link mode
// undamped and the loop unstable at the hold; tuning.constraints.stable (the default) refuses them.
TEST(Tuning, TheUnstableTunedPiIsRefusedAndWhatTuneReturnsIsStable) {
  const std::vector<double> unstable{541.5, 0.0135, 7.151};
  Config c = small_budget(2, 150, 150);
  {
    const Problem p(c, kind_of<CascadePi>(), false);
    const Assessment a = p.assess(unstable);
    ASSERT_TRUE(a.loop_checked && a.loop.available);
    EXPECT_TRUE(a.loop_unstable());
    EXPECT_FALSE(a.feasible);
    EXPECT_GE(a.violation, 1.0);
    EXPECT_EQ(a.status, RunStatus::Ok);  // the 2 s run itself sees nothing wrong
  }
  {
    Config off = c;
    off.tuning.loop.stable = false;
    off.tuning.loop.Ms.reset();  // the default Ms <= 2 asks for the analysis too
    const Assessment a = Problem(off, kind_of<CascadePi>(), false).assess(unstable);
    EXPECT_FALSE(a.loop_checked);
    EXPECT_TRUE(a.feasible);  // without the check the 2 s cost accepts them
  }
  // A search that starts from them returns stable gains, and says how many it refused.
  c.scenario.gains_of<CascadePi>().kp_theta = unstable[0];
  c.scenario.gains_of<CascadePi>().kp_omega = unstable[1];
  c.scenario.gains_of<CascadePi>().ki_omega = unstable[2];
  const Problem p(c, kind_of<CascadePi>(), false);
  const TuneResult r = tune(p);
  ASSERT_EQ(r.status, TuneStatus::Ok) << r.message;
  EXPECT_TRUE(r.initial.loop_unstable());
  EXPECT_GE(r.rejected_unstable, 1);
  ASSERT_TRUE(r.best.loop_checked && r.best.loop.available);
  EXPECT_TRUE(r.best.loop.stable);
  EXPECT_TRUE(analysis::analyze_loop(p.scenario_with(r.gains)).stable);
  long unstable_seen = 0;
  for (const Evaluation& e : r.history) unstable_seen += e.assessment.loop_unstable() ? 1 : 0;
  EXPECT_EQ(unstable_seen, r.rejected_unstable);
}

TEST(Tuning, MarginConstraintsAreHonouredByTheReturnedGains) {
  Config c = small_budget(2, 150, 150);
  c.tuning.loop.phase_margin_deg = 30.0;
  c.tuning.loop.Ms = 2.0;
  const Problem p(c, kind_of<CascadePi>(), false);
  const TuneResult r = tune(p);
  ASSERT_EQ(r.status, TuneStatus::Ok) << r.message;
  EXPECT_FALSE(r.initial.feasible);  // the default PI has 14 deg and Ms 4.25
  const analysis::LoopAnalysis a = analysis::analyze_loop(p.scenario_with(r.gains));
  ASSERT_TRUE(a.phase_margin_deg);
  EXPECT_GE(*a.phase_margin_deg, 30.0 - 0.5);  // the search's grid is coarser than the analysis's
  EXPECT_LE(a.Ms, 2.0 * 1.01);
  EXPECT_TRUE(a.stable);
}

namespace {

// |1/(1 + L)| of a state-space loop at f, solved here (not by analysis::frequency_response).
double sensitivity_magnitude(const analysis::StateSpace& L, double Ts, double f) {
  const std::complex<double> z = std::polar(1.0, 2.0 * M_PI * f * Ts);
  const Eigen::Index n = L.A.rows();
  const Eigen::MatrixXcd M = z * Eigen::MatrixXcd::Identity(n, n) - L.A.cast<std::complex<double>>();
  const Eigen::VectorXcd x = M.fullPivLu().solve(L.B.cast<std::complex<double>>());
  return 1.0 / std::abs(1.0 + (L.C.cast<std::complex<double>>() * x)(0) + L.D(0, 0));
}

// Independently of the analysis's search: every closed-loop eigenvalue inside the unit circle,
// and max |S| over 200,000 log-spaced frequencies (1e-5 relative apart: any peak of |S| that is
// more than 1e-2 wide, relative, is seen to 0.1 %) from 1 mHz to Nyquist.
struct LoopCheck {
  bool stable = false;
  double Ms = 0.0;
};
LoopCheck independent_check(const Scenario& s) {
  const analysis::LoopAnalysis a = analysis::analyze_loop(s);
  LoopCheck c;
  const analysis::StateSpace& L = a.loop;
  const Eigen::MatrixXd closed = L.A - L.B * (L.C / (1.0 + L.D(0, 0)));
  c.stable = closed.eigenvalues().cwiseAbs().maxCoeff() < 1.0;
  const double f_max = 0.5 / a.Ts * (1 - 1e-9);
  const int n = 200000;
  for (int i = 0; i < n; ++i) c.Ms = std::max(c.Ms, sensitivity_magnitude(L, a.Ts, 1e-3 * std::pow(f_max / 1e-3, double(i) / (n - 1))));
  return c;
}

}  // namespace

// docs/model.md section 10, "Tuning at the hold": the default tune is stable with Ms <= 2 at the hold,
// and its cost is within 2 % of an independent global search's under the same bound (PI 5.652e-5,
// SMC 3.056e-5).
TEST(Tuning, TheDefaultTuneIsStableWithMsAtMostTwoAtTheReferenceCost) {
  struct Reference { ControllerKind kind; double cost; };
  for (const Reference& ref : {Reference{kind_of<CascadePi>(), 5.652e-5}, Reference{kind_of<SlidingMode>(), 3.056e-5}}) {
    const Config c;
    ASSERT_TRUE(c.tuning.loop.stable && c.tuning.loop.Ms && *c.tuning.loop.Ms == 2.0);
    const Problem p(c, ref.kind, false);
    const TuneResult r = tune(p);
    ASSERT_EQ(r.status, TuneStatus::Ok) << to_string(ref.kind) << ": " << r.message;
    EXPECT_TRUE(r.best.feasible);
    EXPECT_LE(r.best.loop.Ms, 2.0) << to_string(ref.kind);
    const LoopCheck check = independent_check(p.scenario_with(r.gains));
    EXPECT_TRUE(check.stable) << to_string(ref.kind);
    EXPECT_LE(check.Ms, 2.0 * (1 + 1e-6)) << to_string(ref.kind);
    EXPECT_NEAR(check.Ms, r.best.loop.Ms, 1e-3 * check.Ms) << to_string(ref.kind);  // the search's own Ms is the peak
    EXPECT_NEAR(r.best.cost, ref.cost, 0.02 * ref.cost) << to_string(ref.kind);
    const std::string k = to_string(ref.kind);
    RecordProperty(k + "_cost", std::to_string(r.best.cost));
    RecordProperty(k + "_Ms_fjtune", std::to_string(r.best.loop.Ms));
    RecordProperty(k + "_Ms_independent", std::to_string(check.Ms));
  }
}

// tune --robust: the stability and Ms constraints hold on every plant of its set, not only on
// the config's plant.
TEST(Tuning, RobustTuneIsStableWithMsAtMostTwoOnEveryPlantOfItsSet) {
  const Config c = small_budget(2, 150, 100);
  const Problem p(c, kind_of<SlidingMode>(), true);
  ASSERT_GE(p.scenarios().size(), 8u);
  const TuneResult r = tune(p);
  ASSERT_EQ(r.status, TuneStatus::Ok) << r.message;
  EXPECT_EQ(r.best.unstable_plants, 0);
  ASSERT_EQ(r.best.loop_worst.size(), 2u);  // stable, Ms
  EXPECT_LE(r.best.loop_worst[1].Ms, 2.0);
  const Scenario tuned = p.scenario_with(r.gains);
  double worst = independent_check(tuned).Ms;  // the config's plant counts too
  for (const Deltas& d : p.scenarios()) {
    Scenario s = tuned;
    perturb_plant(s.plant, s.nominal, s.joints, d);
    const LoopCheck check = independent_check(s);
    EXPECT_TRUE(check.stable);
    EXPECT_LE(check.Ms, 2.0 * (1 + 1e-6));
    worst = std::max(worst, check.Ms);
  }
  EXPECT_NEAR(worst, r.best.loop_worst[1].Ms, 1e-3 * worst);  // the set's worst plant is what tune reports
}
