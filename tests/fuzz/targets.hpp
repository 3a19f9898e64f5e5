#pragma once
// The fuzzed entry points: one input to one reader. Each returns normally when the input is
// accepted or refused with an InputError (the message the user sees); anything else (a crash, a
// sanitizer report, another exception, a broken round trip: abort) is a finding. The libFuzzer
// executables (fuzz_main.cpp) and the regression test (tests/test_fuzz_regressions.cpp) call
// the same functions.
#include <cstddef>
#include <cstdint>

namespace fjtune::fuzz {

// A scenario: leading lines "--set KEY=VALUE" (until the first blank line) are --set arguments,
// the rest is the TOML file. An accepted config must read back from its own to_toml unchanged.
void config_input(const std::uint8_t* data, std::size_t size);
// An experiment log (docs/model.md section 7). An accepted log must have >= 200 samples and Ts > 0.
void log_input(const std::uint8_t* data, std::size_t size);
// A gains.json.
void gains_input(const std::uint8_t* data, std::size_t size);

}  // namespace fjtune::fuzz
