// libFuzzer harness: the config reader must refuse any input with ConfigError,
// never crash, hang or throw anything else.
//
// corpus/config/shipped.yaml is config/hexapod.yaml as shipped and must parse,
// or the corpus run (ctest fuzz_corpus.config) fails: after adding, renaming
// or dropping a config field, copy it again with tests/fuzz/make_seeds.sh.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_accepted.hpp"
#include "hexapod/config.hpp"

namespace {
[[maybe_unused]] const bool kCorpusHasAValidConfig = hexapod::fuzz::expectAcceptedInputs(
    1, "shipped.yaml must be the shipped config/hexapod.yaml: run tests/fuzz/make_seeds.sh");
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
