// fjtune::report from a parent project: a run's metrics.json with the version it records.
#include <cstdio>

#include "fjtune/report/results.hpp"
#include "fjtune/version.hpp"

int main() {
  const fjtune::Scenario scenario{};
  const auto json = fjtune::report::metrics_json(scenario, fjtune::simulate(scenario));
  const auto provenance = fjtune::report::provenance({"app_report"});
  std::printf("%s %s: %s\n", fjtune::kVersion, fjtune::kGitDescribe, json["status"].get<std::string>().c_str());
  return json["status"] == "ok" && provenance.dump().find(fjtune::kGitDescribe) != std::string::npos ? 0 : 1;
}
