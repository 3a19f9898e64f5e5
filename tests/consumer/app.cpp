// The default scenario through the installed fjtune::core: it completes with every sample.
#include <cmath>
#include <cstdio>

#include "fjtune/simulator.hpp"

int main() {
  const fjtune::Scenario scenario{};
  const fjtune::SimResult r = fjtune::simulate(scenario);
  const long expected = std::lround(scenario.simulation.t_end / scenario.simulation.Ts) + 1;
  std::printf("status %s, %ld samples, itae_theta %.9g\n", fjtune::to_string(r.status).c_str(), r.samples,
              r.metrics.itae_theta);
  const bool ok = r.status == fjtune::RunStatus::Ok && r.samples == expected && r.metrics.itae_theta > 0 &&
                  std::isfinite(r.metrics.itae_theta);
  return ok ? 0 : 1;
}
