// RK4 against the CVODE reference (docs/model.md section 5), and RK4's order of convergence.
#include <gtest/gtest.h>

#include <cmath>

#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

SimResult run(ControllerKind c, IntegratorKind integrator, int n_sub = 1) {
  Scenario s;
  s.controller = c;
  s.simulation.integrator = integrator;
  s.simulation.n_sub = n_sub;
  return simulate(s, {1});
}

double max_link_difference(const SimResult& a, const SimResult& b) {
  EXPECT_EQ(a.log.size(), b.log.size());
  double d = 0.0;
  for (std::size_t k = 0; k < a.log.size() && k < b.log.size(); ++k) d = std::max(d, std::abs(a.log[k].q - b.log[k].q));
  return d;
}

}  // namespace

TEST(Integrators, Rk4AgreesWithCvodeOnTheDefaultRuns) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    const SimResult rk4 = run(c, IntegratorKind::Rk4);
    const SimResult cvode = run(c, IntegratorKind::Cvode);
    ASSERT_EQ(cvode.status, RunStatus::Ok) << cvode.message;
    const double d = max_link_difference(rk4, cvode);
    EXPECT_LT(d, 1e-7) << to_string(c);
    EXPECT_GT(d, 0.0);  // two different integrators: not the same code path by accident
    EXPECT_NEAR(rk4.metrics.itae_theta, cvode.metrics.itae_theta, 1e-4 * cvode.metrics.itae_theta);
  }
}

TEST(Integrators, Rk4ConvergesAtFourthOrder) {
  // Open loop at a fixed voltage, so that only the integration error changes with n_sub: the
  // error against a fine solution falls 16-fold per halving of the substep.
  const PlantParams<double> p;
  // The interval is long (10 ms, four electrical time constants) so that truncation error,
  // not round-off, dominates.
  auto integrate_coarse = [&](int n_sub) {
    State x = equilibrium_state(p, 0.3);
    for (int k = 0; k < 20; ++k) rk4_step(x, 6.0, 1e-2, n_sub, p);
    return x;
  };
  const State reference = integrate_coarse(2048);
  const double e4 = (integrate_coarse(8) - reference).norm();
  const double e8 = (integrate_coarse(16) - reference).norm();
  const double e16 = (integrate_coarse(32) - reference).norm();
  EXPECT_NEAR(std::log2(e4 / e8), 4.0, 0.3);
  EXPECT_NEAR(std::log2(e8 / e16), 4.0, 0.3);
}

TEST(Integrators, ClosedLoopRk4ErrorFallsWithSubsteps) {
  const SimResult fine = run(kind_of<CascadePi>(), IntegratorKind::Rk4, 16);
  const double e1 = max_link_difference(run(kind_of<CascadePi>(), IntegratorKind::Rk4, 1), fine);
  const double e2 = max_link_difference(run(kind_of<CascadePi>(), IntegratorKind::Rk4, 2), fine);
  EXPECT_GT(e1 / e2, 8.0);  // fourth order would be 16; the closed loop adds no error of its own
}
