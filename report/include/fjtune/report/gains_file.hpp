#pragma once
// gains.json, as `fjtune tune` writes it and `simulate`, `robustness` read it back:
// {"controller": "pi" | "smc", "gains": {name: value}, "status": ..., ...}. Only those three keys
// are read; they are checked strictly (the file, the key and the rule named on error). A file
// whose search failed is refused; one that was interrupted, ran out of time or found no
// feasible point is read with a warning on stderr.
#include <string>
#include <utility>
#include <vector>

#include "fjtune/scenario.hpp"

namespace fjtune::report {

struct GainsFile {
  ControllerKind controller = kind_of<CascadePi>();
  std::string status = "ok";  // the search's status; "failed" is refused, others but "ok" warned of
  std::vector<std::pair<std::string, double>> gains;  // in the controller's kGains order
};

GainsFile read_gains_file(const std::string& path);
// The same from JSON text; `path` names it in messages.
GainsFile read_gains_text(const std::string& text, const std::string& path);

// The file as --set arguments: controller.type and controller.<c>.<gain>, exact to the bit.
std::vector<std::string> gains_as_sets(const GainsFile& g);

}  // namespace fjtune::report
