// One libFuzzer executable per reader: FJTUNE_FUZZ_FN names the entry point (see targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FJTUNE_FUZZ_FN(data, size);
  return 0;
}
