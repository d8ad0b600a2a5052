// libFuzzer entry point (clang -fsanitize=fuzzer): built by scripts/fuzz.sh.
#include "fuzz/scenario_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sph::fuzz_scenario_input(data, size);
  return 0;
}
