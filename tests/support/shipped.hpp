// The shipped config and one library trained from it, once per test binary
// (training takes tens of milliseconds), for the simulator's tests that run
// the controller too.
#pragma once

#include "hexapod/config.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace hexapod::test {

inline const Config& shippedConfig() {
  static const Config config = loadConfig(defaultConfigPath());
  return config;
}

inline const motion::GaitLibrary& shippedLibrary() {
  static const motion::GaitLibrary library = motion::GaitLibrary::train(shippedConfig());
  return library;
}

}  // namespace hexapod::test
