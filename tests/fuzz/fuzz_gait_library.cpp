// libFuzzer harness: the gait-library loader must refuse any malformed file
// with std::runtime_error naming it, never crash or produce a library that
// fails later.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/locomotion_controller.hpp"

namespace {
const hexapod::Config& config() {
  static const hexapod::Config c = hexapod::loadConfig(hexapod::defaultConfigPath());
  return c;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The loader reads a path; an in-memory file keeps the fuzzer off the disk.
  const int fd = memfd_create("gait_library", 0);
  if (fd < 0) return 0;
  if (size > 0 && write(fd, data, size) != static_cast<ssize_t>(size)) {
    close(fd);
    return 0;
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    const auto library = hexapod::motion::GaitLibrary::load(path, config());
    // A library that loads must also run.
    hexapod::motion::LocomotionController controller(config(), library);
    hexapod::motion::JointTargets out;
    hexapod::motion::CpgOutput cpg;
    for (int k = 0; k < 10; ++k) controller.step(out, cpg);
  } catch (const std::runtime_error&) {
  }
  close(fd);
  return 0;
}
