// Where the batched simulation is used: robustness's Monte Carlo (robustness.batch), the plants
// of tune --robust and the tuning chains' points in lockstep (tuning.batch). "exact" (and "fast", the same since the lanes' sine is
// the scalar loop's) must give the one-by-one results bit for bit, whatever the thread count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "fjtune/batch.hpp"
#include "fjtune/config.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace {

using namespace fjtune;
namespace rb = robustness;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

rb::Analysis monte_carlo(const std::string& batch, long threads) {
  Config c;
  c.robustness.samples = 40;
  c.robustness.batch = batch;
  c.robustness.threads = threads;
  c.robustness.envelope_points = 51;
  rb::Candidate pi{"pi", c.scenario}, smc{"smc", c.scenario};
  pi.scenario.controller = kind_of<CascadePi>();
  smc.scenario.controller = kind_of<SlidingMode>();
  return rb::analyse({pi, smc}, c, nullptr, nullptr, rb::Analyses{false, true, false, false});
}

TEST(BatchUse, MonteCarloBatchedIsTheOneByOneMonteCarlo) {
  const rb::Analysis off = monte_carlo("off", 1);
  for (const auto& [batch, threads] : {std::pair<std::string, long>{"exact", 1}, {"exact", 2}, {"fast", 2}}) {
    const rb::Analysis a = monte_carlo(batch, threads);
    ASSERT_EQ(a.monte_carlo.size(), off.monte_carlo.size());
    for (std::size_t c = 0; c < a.monte_carlo.size(); ++c) {
      ASSERT_EQ(a.monte_carlo[c].size(), 40u);
      for (std::size_t i = 0; i < a.monte_carlo[c].size(); ++i) {
        const rb::Outcome& x = a.monte_carlo[c][i];
        const rb::Outcome& y = off.monte_carlo[c][i];
        EXPECT_EQ(x.status, y.status);
        EXPECT_EQ(x.loop.Ms, y.loop.Ms);  // the linearised loop does not depend on the batch
        for (const MetricInfo& m : kMetricInfo) {
          const double u = x.metrics.*m.member, v = y.metrics.*m.member;
          EXPECT_TRUE(same_bits(u, v)) << batch << " " << threads << " draw " << i << " " << m.name;
        }
        EXPECT_TRUE(same_bits(x.cost, y.cost));
      }
    }
    for (std::size_t c = 0; c < a.envelope.q.size(); ++c)
      for (int band = 0; band < 3; ++band)
        for (std::size_t r = 0; r < a.envelope.q[c][band].size(); ++r) {
          EXPECT_TRUE(same_bits(a.envelope.q[c][band][r], off.envelope.q[c][band][r])) << c << " " << band << " " << r;
        }
  }
}

// tune --robust's assessment of one candidate over the 17 plants (2^4 corners + centre).
TEST(BatchUse, RobustAssessmentBatchedIsTheOneByOneAssessment) {
  Config c;
  c.uncertainty.set = ScenarioSet::Corners;
  c.uncertainty.params = {};
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    for (const char* name : {"Jm", "m1", "K", "R"})
      if (kParamInfo[i].name == name) c.uncertainty.params[i].range = 0.3;
  for (const ControllerKind kind : {kind_of<CascadePi>(), kind_of<SlidingMode>(), kind_of<SuperTwisting>()}) {
    c.tuning.batch = "off";
    const tuning::Problem off(c, kind, true);
    ASSERT_EQ(off.scenarios().size(), 17u);
    std::vector<double> g = off.initial_gains();
    for (double& x : g) x *= 1.3;  // not the defaults alone
    const tuning::Assessment reference = off.assess(g);
    c.tuning.batch = "exact";
    const tuning::Assessment exact = tuning::Problem(c, kind, true).assess(g);
    EXPECT_TRUE(same_bits(exact.cost, reference.cost)) << to_string(kind);
    EXPECT_EQ(exact.worst_scenario, reference.worst_scenario);
    ASSERT_EQ(exact.constraint_values.size(), reference.constraint_values.size());
    for (std::size_t j = 0; j < exact.constraint_values.size(); ++j)
      EXPECT_TRUE(same_bits(exact.constraint_values[j], reference.constraint_values[j]));
    c.tuning.batch = "fast";
    EXPECT_TRUE(same_bits(tuning::Problem(c, kind, true).assess(g).cost, reference.cost)) << to_string(kind);
  }
}

// The tuning chains in lockstep (tuning.batch on: each round assesses every chain's next point in
// one batch) take, chain by chain, the path each takes alone (off: every chain its own thread,
// each point one run at a time): the same points in the same order, the same assessments, bit for
// bit, whatever the thread count; nominal and robust, PI and SMC.
TEST(BatchUse, LockstepChainsAreTheOneByOneChains) {
  for (const bool robust : {false, true}) {
    Config c;
    c.tuning.starts = 3;
    c.tuning.global_evaluations = 60;
    c.tuning.local_evaluations = 40;
    c.uncertainty.set = ScenarioSet::Corners;
    c.uncertainty.params = {};
    for (std::size_t i = 0; i < kParamInfo.size(); ++i)
      for (const char* name : {"Jm", "K"})
        if (kParamInfo[i].name == name) c.uncertainty.params[i].range = 0.3;
    for (const ControllerKind kind : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
      c.tuning.batch = "off";
      c.tuning.threads = 2;
      const tuning::TuneResult off = tuning::tune(tuning::Problem(c, kind, robust));
      ASSERT_GT(off.history.size(), 3u * 60u);  // every chain ran its global stage and more
      for (const long threads : {1L, 2L}) {
        c.tuning.batch = "exact";
        c.tuning.threads = threads;
        const tuning::TuneResult on = tuning::tune(tuning::Problem(c, kind, robust));
        const std::string what = to_string(kind) + (robust ? " robust" : " nominal") + " threads " + std::to_string(threads);
        EXPECT_EQ(on.status, off.status) << what;
        EXPECT_EQ(on.best_start, off.best_start) << what;
        EXPECT_EQ(on.gains, off.gains) << what;
        ASSERT_EQ(on.history.size(), off.history.size()) << what;
        for (std::size_t i = 0; i < on.history.size(); ++i) {
          const tuning::Evaluation& x = on.history[i];
          const tuning::Evaluation& y = off.history[i];
          ASSERT_EQ(x.start, y.start) << what << " evaluation " << i;
          ASSERT_EQ(x.stage, y.stage) << what << " evaluation " << i;
          ASSERT_EQ(x.gains, y.gains) << what << " evaluation " << i;
          ASSERT_TRUE(same_bits(x.assessment.merit, y.assessment.merit)) << what << " evaluation " << i;
          ASSERT_EQ(x.assessment.worst_scenario, y.assessment.worst_scenario) << what << " evaluation " << i;
        }
      }
    }
  }
}

}  // namespace
