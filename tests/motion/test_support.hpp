// Shared fixtures of the motion tests: the shipped config and one trained
// library per test binary (training takes tens of milliseconds).
#pragma once

#include <cmath>

#include "hexapod/config.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace hexapod::motion::test {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr Gait kWalkingGaits[] = {Gait::Tripod, Gait::Ripple, Gait::Wave};

inline const Config& defaultConfig() {
  static const Config config = loadConfig(defaultConfigPath());
  return config;
}

inline const GaitLibrary& defaultLibrary() {
  static const GaitLibrary library = GaitLibrary::train(defaultConfig());
  return library;
}

}  // namespace hexapod::motion::test
