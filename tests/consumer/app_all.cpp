// Every exported library links from the installed tree (their private dependencies found by
// fjtuneConfig.cmake): the report layer formats a run, tuning assesses the default gains.
#include <cstdio>

#include "fjtune/config.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/report/results.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/tuning/tuner.hpp"
#include "fjtune/version.hpp"

int main() {
  const fjtune::Config config = fjtune::load_config(std::nullopt);
  const fjtune::SimResult r = fjtune::simulate(config.scenario);
  const auto json = fjtune::report::metrics_json(config.scenario, r);
  const fjtune::tuning::Problem problem(config, config.scenario.controller, false);
  const fjtune::tuning::Assessment a = problem.assess(problem.initial_gains());
  std::printf("fjtune %s: %s, cost %.9g\n", fjtune::kVersion, json["status"].get<std::string>().c_str(), a.cost);
  return json["status"] == "ok" && a.status == fjtune::RunStatus::Ok && a.cost > 0 ? 0 : 1;
}
