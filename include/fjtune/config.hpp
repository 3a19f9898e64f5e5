#pragma once
// Scenario configuration in TOML: MODEL.md's defaults, then a file, then `--set KEY=VALUE`
// overrides, each key checked against one schema (type, unit, rule). The same schema writes the
// resolved configuration back (with a comment per key) and documents the keys.
#include <optional>
#include <string>
#include <vector>

#include "fjtune/scenario.hpp"

namespace fjtune {

// Builds and validates the scenario. Throws InputError naming the file and line (or the --set
// argument), the key and the rule, for a syntax error, an unknown key, a wrong type or an
// unphysical value.
Scenario load_scenario(const std::optional<std::string>& path,
                       const std::vector<std::string>& sets = {});

// The scenario as TOML that load_scenario reads back to the same scenario. With comments, every
// key carries its unit and meaning; `header` lines go first, as comments.
std::string to_toml(const Scenario& scenario, const std::vector<std::string>& header = {},
                    bool with_comments = true);

struct KeyDoc {
  std::string key;
  std::string type;           // real, integer, boolean, one of …, array
  std::string unit;
  std::string default_value;  // as written in TOML
  std::string meaning;
};
std::vector<KeyDoc> config_keys();

}  // namespace fjtune
