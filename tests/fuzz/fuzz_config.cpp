// libFuzzer harness: the config reader must refuse any input with ConfigError,
// never crash, hang or throw anything else.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_accepted.hpp"
#include "hexapod/config.hpp"

namespace {
[[maybe_unused]] const bool kCorpusHasAValidConfig = hexapod::fuzz::expectAcceptedInputs(1);  // shipped.yaml
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    hexapod::parseConfig(text, "fuzz.yaml");
    hexapod::fuzz::noteAccepted();
  } catch (const hexapod::ConfigError&) {
  }
  return 0;
}
