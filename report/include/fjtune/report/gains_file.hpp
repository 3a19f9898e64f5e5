#pragma once
// gains.json, as `fjtune tune` writes it and `simulate`, `robustness` read it back:
// {"controller": "pi" | "smc", "gains": {name: value}, ...}. Only those two keys are read;
// they are checked strictly (the file, the key and the rule named on error).
#include <string>
#include <utility>
#include <vector>

#include "fjtune/scenario.hpp"

namespace fjtune::report {

struct GainsFile {
  ControllerKind controller = kind_of<CascadePi>();
  std::vector<std::pair<std::string, double>> gains;  // in the controller's kGains order
};

GainsFile read_gains_file(const std::string& path);
// The same from JSON text; `path` names it in messages.
GainsFile read_gains_text(const std::string& text, const std::string& path);

// The file as --set arguments: controller.type and controller.<c>.<gain>, exact to the bit.
std::vector<std::string> gains_as_sets(const GainsFile& g);

}  // namespace fjtune::report
