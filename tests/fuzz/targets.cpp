// The fuzzed entry points: see targets.hpp.
#include "targets.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/identification/log.hpp"
#include "fjtune/report/gains_file.hpp"

namespace fjtune::fuzz {

void config_input(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> sets;
  std::size_t at = 0;
  while (input.compare(at, 6, "--set ") == 0) {
    const std::size_t end = input.find('\n', at);
    sets.push_back(input.substr(at + 6, end == std::string::npos ? std::string::npos : end - at - 6));
    at = end == std::string::npos ? input.size() : end + 1;
  }
  try {
    const Config c = load_config_text(input.substr(at), "fuzz.toml", sets);
    const std::string written = to_toml(c);
    const Config again = load_config_text(written, "fuzz-roundtrip.toml");
    if (to_toml(again) != written) std::abort();  // the writer and the reader disagree
  } catch (const InputError&) {
  }
}

void log_input(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const identification::ExperimentLog log = identification::read_log(in, "fuzz.csv");
    if (log.size() < identification::kMinLogSamples || !(log.Ts > 0) || !std::isfinite(log.Ts)) std::abort();
  } catch (const InputError&) {
  }
}

void gains_input(const std::uint8_t* data, std::size_t size) {
  try {
    const report::GainsFile g = report::read_gains_text(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    for (const auto& [name, values] : g.gains)
      for (double value : values)
        if (!std::isfinite(value) || value < 0 || static_cast<int>(values.size()) != g.joints) std::abort();
  } catch (const InputError&) {
  }
}

}  // namespace fjtune::fuzz
