// hexapod-simulator's command line (CLI11).
#pragma once

#include <optional>
#include <string>

#include "hexapod/sim/sim_node.hpp"

namespace hexapod::sim {

struct CliOptions {
  std::string config_path;  // default: defaultConfigPath()
  std::string lcm_url;      // default: "" (LCM's default)
  Mode mode = Mode::Lockstep;
  double duration_s = 0;    // simulated seconds; 0 = until SIGINT/SIGTERM
  FaultInjection faults;    // --drop-targets, --drop-seed
};

// Fills `out` and returns nothing when the simulator should run; otherwise
// returns the exit code after printing what was asked or what was wrong:
// 0 after --help or --build-info, 2 on a bad option (one line on stderr).
std::optional<int> parseCommandLine(int argc, const char* const* argv, CliOptions& out);

}  // namespace hexapod::sim
