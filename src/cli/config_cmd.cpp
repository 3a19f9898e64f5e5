// fjtune config: the resolved scenario as TOML, or the table of keys.
#include <fmt/format.h>

#include "commands.hpp"
#include "fjtune/config.hpp"

namespace fjtune::cli {

int run_config(const ConfigArgs& args) {
  if (args.keys) {
    fmt::print("| key | type | unit | default | meaning |\n|---|---|---|---|---|\n");
    for (const KeyDoc& k : config_keys())
      fmt::print("| `{}` | {} | {} | `{}` | {} |\n", k.key, k.type, k.unit, k.default_value, k.meaning);
    return 0;
  }
  const Config config = load_config(args.scenario.config, args.scenario.sets);
  fmt::print("{}", to_toml(config, {"fjtune scenario: every key with [unit] and meaning; MODEL.md's defaults unless changed",
                                "Use: fjtune simulate --config FILE.toml; list the keys: fjtune config --keys"}));
  return 0;
}

}  // namespace fjtune::cli
