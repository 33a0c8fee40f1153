#include "hexapod/sim/cli.hpp"

#include <cmath>

#include "hexapod/channels.hpp"
#include "hexapod/command_line.hpp"

namespace hexapod::sim {

namespace {

// A finite number >= 0 of seconds.
CLI::Validator finiteSeconds() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(text, &used);
          if (used == text.size() && std::isfinite(v) && v >= 0) return {};
        } catch (const std::exception&) {
        }
        return "must be a number of seconds >= 0, got '" + text + "'";
      },
      "", "seconds");
}

CLI::Validator fraction() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(text, &used);
          if (used == text.size() && v >= 0 && v <= 1) return {};
        } catch (const std::exception&) {
        }
        return "must be a fraction in [0, 1], got '" + text + "'";
      },
      "", "fraction");
}
}  // namespace

std::optional<int> parseCommandLine(int argc, const char* const* argv, CliOptions& out) {
  out = CliOptions{};
  out.config_path = defaultConfigPath();
  CLI::App app("Steps the ODE model of the robot, tracks the controller's joint targets with PD control\n"
               "and publishes its state over LCM.",
               "hexapod-simulator");
  app.footer(std::string("\nChannels: listens on ") + channels::kJointTargets + "; publishes " + channels::kState +
             " every control period\nand " + channels::kSimStats +
             " about once a second. Exit codes: 0 done, 1 runtime failure, 2 bad input.");
  addStandardFlags(app);
  app.add_option("--config", out.config_path, "config file (default: the shipped config/hexapod.yaml)")
      ->type_name("FILE");
  app.add_option("--lcm-url", out.lcm_url, "LCM provider URL (default: LCM's default)")->type_name("URL");
  app.add_option_function<std::string>(
         "--mode", [&out](const std::string& mode) { out.mode = mode == "realtime" ? Mode::Realtime : Mode::Lockstep; },
         "lockstep (default): one control period per target; realtime: wall clock")
      ->type_name("lockstep|realtime")
      ->check(CLI::IsMember({"lockstep", "realtime"}).description(""));
  app.add_option("--duration", out.duration_s, "simulated seconds to run; 0 (default) = until SIGINT/SIGTERM")
      ->type_name("S")
      ->check(finiteSeconds());
  app.add_option("--drop-targets", out.faults.drop_targets,
                 "fault injection: drop this share (0..1, default 0) of the valid targets on\n"
                 "receipt, as if lost on the wire; chosen per target tick from --drop-seed,\n"
                 "so a lock-step run stays deterministic. In lock-step a dropped tick still\n"
                 "advances one control period on the previous segment (no stall, no re-send)")
      ->type_name("FRACTION")
      ->check(fraction());
  app.add_option("--drop-seed", out.faults.drop_seed, "seed of the drop choice (default 0)")
      ->type_name("N")
      ->check(nonNegativeInteger());
  return parseOrExitCode(app, argc, argv);
}

}  // namespace hexapod::sim
