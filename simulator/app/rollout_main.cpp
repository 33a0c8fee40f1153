// hexapod-rollout: the controller and the simulator in one process, no LCM
// (hexapod/sim/rollout.hpp). Prints one JSON line: whether the run completed,
// its control periods and its wall time; --states writes each control
// period's state as raw doubles (rolloutRow, hexapod/sim/rollout_rows.hpp).
#include <chrono>
#include <cstdio>
#include <string>

#include "hexapod/command_line.hpp"
#include "hexapod/sim/rollout.hpp"
#include "hexapod/sim/rollout_rows.hpp"

namespace {

bool writeStates(const std::string& path, const std::vector<hexapod::sim::SimState>& states) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  bool ok = true;
  double row[hexapod::sim::kRolloutRowDoubles];
  for (const auto& s : states) {
    hexapod::sim::rolloutRow(s, row);
    ok = ok && std::fwrite(row, sizeof(double), hexapod::sim::kRolloutRowDoubles, f) ==
                   static_cast<std::size_t>(hexapod::sim::kRolloutRowDoubles);
  }
  return std::fclose(f) == 0 && ok;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hexapod;
  CLI::App app("The controller and the simulator in one process, with no LCM: the states of a lock-step run "
               "(tools/hexapod run --mode lockstep) with the same config, gait, schedule and duration, bit for bit.",
               "hexapod-rollout");
  addStandardFlags(app);
  app.footer("\nExit codes: 0 the whole duration ran, 1 it stopped early (targets or a state the nodes would "
             "refuse; the JSON line says which) or --states could not be written, 2 bad input.");
  std::string config_path = defaultConfigPath(), gait_name, schedule, states_path;
  double duration_s = 20;
  app.add_option("--config", config_path, "config file (default: config/hexapod.yaml)");
  app.add_option("--gait", gait_name, "tripod, ripple, wave or stand (default: the config's gait.initial_gait)");
  app.add_option("--schedule", schedule, "gait changes, steering and leg failures in controller time, e.g. \"0:tripod,8:ripple\", \"0:tripod,2:turn=0.05\" (docs/steering.md) or \"0:tripod,5:limp=2\" (docs/leg-failure.md)");
  app.add_option("--duration", duration_s, "simulated seconds (default 20)")->check(nonNegativeSeconds());
  app.add_option("--states", states_path, "write each control period's state here (92 raw doubles per state)");
  if (const auto code = parseOrExitCode(app, argc, argv)) return *code;
  sim::RolloutOptions options;
  options.duration_s = duration_s;
  options.schedule = schedule;
  options.keep_states = !states_path.empty();
  sim::RolloutResult result;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    const Config config = loadConfig(config_path);
    options.gait = config.gait.initial_gait;
    if (!gait_name.empty() && !parseGaitName(gait_name, options.gait)) {
      std::fprintf(stderr, "hexapod-rollout: --gait must be tripod, ripple, wave or stand, got '%s'\n(see --help)\n",
                   gait_name.c_str());
      return 2;
    }
    const motion::GaitLibrary library = motion::GaitLibrary::train(config, {}, sim::gaitsWalked(config, options));
    result = sim::rollout(config, library, options);
  } catch (const std::exception& e) {  // ConfigError, a bad schedule
    std::fprintf(stderr, "hexapod-rollout: %s\n", e.what());
    return 2;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!states_path.empty() && !writeStates(states_path, result.states)) {
    std::fprintf(stderr, "hexapod-rollout: cannot write %s\n", states_path.c_str());
    return 1;
  }
  std::printf("{\"completed\": %s, \"control_periods\": %lld, \"wall_s\": %.4f, \"stopped\": \"%s\"}\n",
              result.completed ? "true" : "false", static_cast<long long>(result.control_periods), wall,
              result.stopped.c_str());
  return result.completed ? 0 : 1;
}
