// The integral and super-twisting sliding modes of docs/model.md section 9: the reference table, what
// the integral buys (no static motor error under an unmodelled load), and the reaching of S = 0.
#include <gtest/gtest.h>

#include <cmath>

#include "fjtune/analysis.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

Scenario defaults(ControllerKind c) {
  Scenario s;
  s.controller = c;
  return s;
}


// Runs controller C from rest at q = 0 towards a constant motor reference 0.2 rad (link side)
// ahead, outside the layer, and returns the surface S of every sample (the first 2 s).
template <class C>
std::vector<double> reaching(const typename C::Gains& g, const PlantParams<double>& plant, const PlantParams<double>& nom) {
  const DriveLimits d;
  const double Ts = 1e-4;
  C controller(g, nom, d, Ts);
  CurrentLoop current(CurrentLoopGains{}, nom, d, Ts);
  const MotorReference ref{nom.N * 0.2, 0.0, 0.0};
  State x = equilibrium_state(plant, 0.0);
  std::vector<double> S;
  for (int k = 0; k < 20000; ++k) {
    const Measurement m{x[kQ], x[kTheta], x[kOmega], x[kI]};
    const double T = controller.torque({ref, m, gravity_torque(nom, m.theta / nom.N), {}, 0.0});
    double ch[2];
    controller.channels(ch);
    S.push_back(ch[0]);
    rk4_step(x, current.voltage(T / nom.Kt, m), Ts, 1, plant);
  }
  return S;
}

}  // namespace

TEST(SlidingFamily, DefaultsReproduceMODELSection9Table) {
  struct Row { ControllerKind c; double itae_theta, tv_voltage, final_e_q; };
  for (const Row& row : {Row{kind_of<IntegralSlidingMode>(), 2.211e-5, 23.61, 0.04963},
                         Row{kind_of<SuperTwisting>(), 1.070e-5, 30.30, 0.04890}}) {
    const SimResult r = simulate(defaults(row.c));
    ASSERT_EQ(r.status, RunStatus::Ok) << to_string(row.c);
    EXPECT_NEAR(r.metrics.itae_theta, row.itae_theta, 1e-3 * row.itae_theta) << to_string(row.c);
    EXPECT_NEAR(r.metrics.tv_voltage, row.tv_voltage, 1e-3 * row.tv_voltage) << to_string(row.c);
    EXPECT_NEAR(r.metrics.final_e_q, row.final_e_q, 1e-3 * row.final_e_q + 5e-5) << to_string(row.c);
  }
}

// Without the load estimate, gravity is a constant matched disturbance at the hold: the SMC
// settles where Ks sat(S/phi) balances it (a static motor error), the ISMC's integral takes the
// load over and the error goes to zero; the STA's integral term v does the same.
TEST(SlidingFamily, IntegralActionRemovesTheStaticMotorErrorTheSmcKeeps) {
  double smc_error = 0.0;
  for (ControllerKind c : {kind_of<SlidingMode>(), kind_of<IntegralSlidingMode>(), kind_of<SuperTwisting>()}) {
    Scenario s = defaults(c);
    s.gains_of<SlidingMode>().load_comp = s.gains_of<IntegralSlidingMode>().load_comp =
        s.gains_of<SuperTwisting>().load_comp = false;
    s.gains_of<SlidingMode>().Ks = s.gains_of<IntegralSlidingMode>().Ks = 0.1;  // above the load: SMC holds it in the layer
    s.simulation.t_end = 4.0;
    const SimResult r = simulate(s, {1});
    ASSERT_EQ(r.status, RunStatus::Ok) << to_string(c);
    // The mean motor error over the last second: the STA's sampled law chatters in a band of
    // |S| ~ 0.01 rad/s around its surface, which the mean sees through.
    double e = 0.0;
    const std::size_t last = r.log.size() / 4;
    for (std::size_t k = r.log.size() - last; k < r.log.size(); ++k) e += (r.log[k].theta_ref - r.log[k].theta) / s.plant[0].N;
    e = std::abs(e / static_cast<double>(last));
    if (c == kind_of<SlidingMode>()) {
      // The balance: Ks S/phi = m g l / (eta N) at the hold, S = K1 N e (e link side).
      const PlantParams<double>& p = s.plant[0];
      const double load = p.m1 * kGravity * p.l1 / (p.eta * p.N);
      const auto& g = s.gains_of<SlidingMode>();
      ASSERT_LT(load, g.Ks);
      const double S_hold = load * g.phi / g.Ks;  // S = K1 N e_link at rest
      EXPECT_NEAR(e, S_hold / (g.K1 * p.N), 0.02 * S_hold / (g.K1 * p.N));
      smc_error = e;
    } else {
      EXPECT_LT(e, 1e-2 * smc_error) << to_string(c) << " " << e << " vs SMC " << smc_error;
    }
  }
}

// Outside its boundary layer the ISMC keeps S dS/dt < 0 (its u_eq cancels the nominal dynamics
// of S, the switching term drives it), on the nominal plant and on one 20 % off.
TEST(SlidingFamily, IsmcReachingConditionHoldsOutsideTheLayer) {
  const IntegralSlidingMode::Gains g;
  PlantParams<double> off;
  off.Jm *= 1.2, off.f *= 0.8;
  for (const PlantParams<double>& plant : {PlantParams<double>{}, off}) {
    const std::vector<double> S = reaching<IntegralSlidingMode>(g, plant, PlantParams<double>{});
    int checked = 0;
    std::size_t k = 11;  // after the current has built up (1 ms)
    for (; k < S.size() && std::abs(S[k]) > g.phi; ++k, ++checked) EXPECT_LT(S[k - 1] * (S[k] - S[k - 1]), 0.0) << k;
    EXPECT_GT(checked, 100);
    EXPECT_LT(k, S.size()) << "never reached the layer";
  }
}

// The super-twisting law reaches S = 0 in finite time and then holds it within the band of the
// sampling (second-order sliding: |S| of order beta Ts / alpha² ... far below the SMC's layer).
TEST(SlidingFamily, SuperTwistingReachesAndHoldsTheSurface) {
  const SuperTwisting::Gains g;
  const std::vector<double> S = reaching<SuperTwisting>(g, PlantParams<double>{}, PlantParams<double>{});
  const double start = std::abs(S[20]);
  std::size_t first_zero = 0;
  for (std::size_t k = 21; k < S.size() && !first_zero; ++k)
    if (S[k] * S[k - 1] <= 0.0) first_zero = k;
  ASSERT_GT(first_zero, 0u) << "S never crossed zero";
  double band = 0.0;
  for (std::size_t k = S.size() / 2; k < S.size(); ++k) band = std::max(band, std::abs(S[k]));
  EXPECT_LT(band, 1e-3 * start) << "first zero at sample " << first_zero;
}

// The ISMC's linear part (docs/model.md section 10's method applied to section 9's law) against a sine
// injected at T* in the nonlinear loop, as for the PI and the SMC in test_analysis.cpp; the STA
// says why it has none.
TEST(SlidingFamily, IsmcLinearPartAndStaHasNone) {
  Scenario s = defaults(kind_of<IntegralSlidingMode>());
  s.trajectory.qi[0] = s.trajectory.qf[0] = 0.0;
  const analysis::LoopAnalysis a = analysis::analyze_loop(s);
  ASSERT_TRUE(a.available) << a.why_not;
  EXPECT_TRUE(a.stable);
  // The integral adds a pole at z = 1 to the controller: the loop gain grows as 1/f towards DC,
  // where the SMC's levels off.
  Scenario smc = s;
  smc.controller = kind_of<SlidingMode>();
  const analysis::LoopAnalysis b0 = analysis::analyze_loop(smc);
  const auto low = [](const analysis::LoopAnalysis& x) {
    return std::abs(analysis::frequency_response(x.loop, x.Ts, 1e-4)) / std::abs(analysis::frequency_response(x.loop, x.Ts, 1e-3));
  };
  EXPECT_NEAR(low(a), 10.0, 0.5);
  EXPECT_NEAR(low(b0), 1.0, 0.05);
  Scenario sta = defaults(kind_of<SuperTwisting>());
  const analysis::LoopAnalysis b = analysis::analyze_loop(sta);
  EXPECT_FALSE(b.available);
  EXPECT_NE(b.why_not.find("sqrt"), std::string::npos) << b.why_not;
}
