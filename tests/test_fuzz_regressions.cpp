// Every seed of the fuzzers' corpora and every input a fuzzer once found (tests/fuzz/regressions)
// goes through the same entry points as the fuzzers: accepted or refused with a message, never a
// crash or another exception. A crash found by `make fuzz` is copied into regressions/<target>/.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "fuzz/targets.hpp"

namespace {

namespace fs = std::filesystem;

int feed(const std::string& target, void (*fn)(const std::uint8_t*, std::size_t)) {
  int fed = 0;
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = fs::path(FJTUNE_SOURCE_DIR) / "tests/fuzz" / kind / target;
    if (!fs::exists(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (!entry.is_regular_file() || entry.path().filename() == ".keep") continue;
      std::ifstream in(entry.path(), std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      SCOPED_TRACE(entry.path().string());
      EXPECT_NO_THROW(fn(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
      ++fed;
    }
  }
  return fed;
}

TEST(FuzzRegressions, ScenarioReader) { EXPECT_GE(feed("config", fjtune::fuzz::config_input), 5); }
TEST(FuzzRegressions, LogReader) { EXPECT_GE(feed("log", fjtune::fuzz::log_input), 5); }
TEST(FuzzRegressions, GainsReader) { EXPECT_GE(feed("gains", fjtune::fuzz::gains_input), 4); }

}  // namespace
