#include "hexapod/sim/cli.hpp"

#include <cmath>
#include <cstdlib>

namespace hexapod::sim {

const char* usage() {
  return "usage: hexapod-simulator [--config FILE] [--lcm-url URL] [--mode lockstep|realtime]\n"
         "                         [--duration S] [--drop-targets FRACTION] [--drop-seed N] [--build-info] [--help]\n"
         "  --config FILE   config file (default: the shipped config/hexapod.yaml)\n"
         "  --lcm-url URL   LCM provider URL (default: LCM's default)\n"
         "  --mode M        lockstep (default): one control period per target; realtime: wall clock\n"
         "  --duration S    simulated seconds to run; 0 (default) = until SIGINT/SIGTERM\n"
         "  --drop-targets FRACTION\n"
         "                  fault injection: drop this share (0..1, default 0) of the valid targets on\n"
         "                  receipt, as if lost on the wire; chosen per target tick from --drop-seed,\n"
         "                  so a lock-step run stays deterministic. In lock-step a dropped tick still\n"
         "                  advances one control period on the previous segment (no stall, no re-send)\n"
         "  --drop-seed N   seed of the drop choice (default 0)\n"
         "  --build-info    print the instruction level and flags of this build (JSON), then exit\n";
}

CliResult parseCommandLine(int argc, const char* const* argv, CliOptions& out, std::string& error) {
  out = CliOptions{};
  out.config_path = defaultConfigPath();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") return CliResult::Help;
    if (a == "--build-info") return CliResult::BuildInfo;
    if (i + 1 >= argc) {
      error = a == "--config" || a == "--lcm-url" || a == "--mode" || a == "--duration" ||
                      a == "--drop-targets" || a == "--drop-seed"
                  ? a + " needs a value"
                  : "unknown argument '" + a + "'";
      return CliResult::Error;
    }
    const std::string v = argv[++i];
    if (a == "--config") {
      out.config_path = v;
    } else if (a == "--lcm-url") {
      out.lcm_url = v;
    } else if (a == "--mode") {
      if (v == "lockstep") {
        out.mode = Mode::Lockstep;
      } else if (v == "realtime") {
        out.mode = Mode::Realtime;
      } else {
        error = "--mode must be lockstep or realtime, got '" + v + "'";
        return CliResult::Error;
      }
    } else if (a == "--duration") {
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !std::isfinite(d) || d < 0) {
        error = "--duration must be a number of seconds >= 0, got '" + v + "'";
        return CliResult::Error;
      }
      out.duration_s = d;
    } else if (a == "--drop-targets") {
      char* end = nullptr;
      const double f = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(f >= 0 && f <= 1)) {
        error = "--drop-targets must be a fraction in [0, 1], got '" + v + "'";
        return CliResult::Error;
      }
      out.faults.drop_targets = f;
    } else if (a == "--drop-seed") {
      char* end = nullptr;
      const unsigned long long n = std::strtoull(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || v[0] == '-') {
        error = "--drop-seed must be a non-negative integer, got '" + v + "'";
        return CliResult::Error;
      }
      out.faults.drop_seed = n;
    } else {
      error = "unknown argument '" + a + "'";
      return CliResult::Error;
    }
  }
  return CliResult::Run;
}

}  // namespace hexapod::sim
