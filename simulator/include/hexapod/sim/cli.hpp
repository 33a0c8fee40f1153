// hexapod-simulator's command line.
#pragma once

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

enum class CliResult { Run, Help, BuildInfo, Error };

const char* usage();
// On Error, `error` says what was wrong.
CliResult parseCommandLine(int argc, const char* const* argv, CliOptions& out, std::string& error);

}  // namespace hexapod::sim
