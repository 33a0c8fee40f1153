// libFuzzer harness: the gait-library loader must refuse any malformed file
// with std::runtime_error naming it, never crash or produce a library that
// fails later.
//
// The library is checked against the shipped config with elanfis.rules set to
// kRules: the loader and the controller take the same paths at 2 rules as at
// 30, and a 2-rule library is 2.7 kB where a 30-rule one is 20 kB, so the
// seed, and what the fuzzer grows from it, stays small. The valid seed
// corpus/gait_library/trained.txt must load and run, or the corpus run (ctest
// fuzz_corpus.gait_library) fails; after a change to a field the library
// records (rates, geometry, gait shape, DMP gains, duty factors), make the
// seeds again with tests/fuzz/make_seeds.sh.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "fuzz_accepted.hpp"
#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/locomotion_controller.hpp"

namespace {
constexpr int kRules = 2;  // make_seeds.sh trains the seed with the same count

const hexapod::Config& config() {
  static const hexapod::Config c = [] {
    hexapod::Config shipped = hexapod::loadConfig(hexapod::defaultConfigPath());
    shipped.elanfis.rules = kRules;
    return shipped;
  }();
  return c;
}

[[maybe_unused]] const bool kCorpusHasAValidLibrary = hexapod::fuzz::expectAcceptedInputs(
    1, "trained.txt must be a library for the shipped config (elanfis.rules 2): run tests/fuzz/make_seeds.sh");
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Outside the try: a shipped config that does not load is the harness's
  // failure, not a refused input.
  const hexapod::Config& cfg = config();
  // The loader reads a path; an in-memory file keeps the fuzzer off the disk.
  const int fd = memfd_create("gait_library", 0);
  if (fd < 0) return 0;
  if (size > 0 && write(fd, data, size) != static_cast<ssize_t>(size)) {
    close(fd);
    return 0;
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    const auto library = hexapod::motion::GaitLibrary::load(path, cfg);
    // A library that loads must also run.
    hexapod::motion::LocomotionController controller(cfg, library);
    hexapod::motion::JointTargets out;
    hexapod::motion::CpgOutput cpg;
    for (int k = 0; k < 10; ++k) controller.step(out, cpg);
    hexapod::fuzz::noteAccepted();
  } catch (const std::runtime_error&) {
  }
  close(fd);
  return 0;
}
