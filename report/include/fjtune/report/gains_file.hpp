#pragma once
// gains.json, as `fjtune tune` writes it and `simulate`, `robustness` read it back:
// {"controller": "pi" | "smc" | …, "gains": {name: value}, "status": ..., "nominal": {param: value},
// ...}; an arm's (docs/model.md section 8) holds each gain, and each nominal parameter, as an array of
// its n joints' values, base outwards ("joints": n). Only those keys are read ("nominal", the model the gains were tuned on, is optional: files
// written before it was recorded have none); they are checked strictly (the file, the key and the
// rule named on error). A file whose search failed is refused; one that was interrupted, ran out
// of time or found no feasible point is read with a warning on stderr.
#include <string>
#include <utility>
#include <vector>

#include "fjtune/scenario.hpp"

namespace fjtune::report {

struct GainsFile {
  ControllerKind controller = kind_of<CascadePi>();
  std::string status = "ok";  // the search's status; "failed" is refused, others but "ok" warned of
  int joints = 1;              // of the arm the gains are for (each value below has `joints` entries)
  // Each gain's value per joint, in the controller's kGains order.
  std::vector<std::pair<std::string, std::vector<double>>> gains;
  // The nominal model the gains were tuned on, per joint, in kParamInfo's order; empty when not
  // recorded.
  std::vector<std::pair<std::string, std::vector<double>>> nominal;
};

GainsFile read_gains_file(const std::string& path);
// The same from JSON text; `path` names it in messages.
GainsFile read_gains_text(const std::string& text, const std::string& path);

// The file as --set arguments: controller.type and controller.<c>.<gain>, exact to the bit (an
// arm's as arrays).
std::vector<std::string> gains_as_sets(const GainsFile& g);

// InputError naming `path` unless the file's gains are for an arm of `joints` joints.
void check_joints(const GainsFile& g, int joints, const std::string& path);

// How the scenario's nominal model differs from the one the gains were tuned on: "Jm 2e-05 (tuned
// on 1e-05)" (an arm's "K_2 …") per differing parameter (relative difference above 1e-12), empty
// when they agree or none is recorded.
std::vector<std::string> nominal_differences(const GainsFile& g, const Scenario& scenario);

}  // namespace fjtune::report
