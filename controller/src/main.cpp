// hexapod-controller: config, then the gait library, then the loop.
#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "controller_loops.hpp"
#include "hexapod/command_line.hpp"
#include "hexapod/periodic_loop.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace {

constexpr const char* kDescription =
    "Runs the CPG and the twelve rhythmic DMPs and publishes joint targets over LCM.";

constexpr const char* kFooter = R"(
Channels: publishes HEXAPOD_JOINT_TARGETS and HEXAPOD_CPG every tick and
HEXAPOD_CONTROLLER_STATS about once a second; listens on HEXAPOD_STATE and
HEXAPOD_GAIT_COMMAND. Exit codes: 0 done, 1 runtime failure, 2 bad input.)";

[[noreturn]] void badUsage(const std::string& message) {
  std::fprintf(stderr, "hexapod-controller: %s\n(see --help)\n", message.c_str());
  std::exit(2);
}

struct Arguments {
  std::string mode = "realtime";
  std::string lcm_url;
  std::string config_path = hexapod::defaultConfigPath();
  std::string library_path;
  std::string gait;
  std::string schedule;
  std::string check_log;
  double period_s = 0;
  double duration_s = 0;
  long random_phases_seed = -1;  // < 0: start on the limit cycle
  int loop_cpu = hexapod::kAutoLoopCpu;
};

// "auto", "none" or a CPU number in [0, 1024).
int parseLoopCpu(const std::string& value) {
  if (value == "auto") return hexapod::kAutoLoopCpu;
  if (value == "none") return hexapod::kNoLoopCpu;
  char* end = nullptr;
  const long cpu = std::strtol(value.c_str(), &end, 10);
  if (end != value.c_str() && *end == '\0' && cpu >= 0 && cpu < 1024) return static_cast<int>(cpu);
  throw CLI::ValidationError("--loop-cpu", "needs a CPU number, auto or none, got '" + value + "'");
}

Arguments parseArguments(int argc, char** argv) {
  Arguments a;
  CLI::App app(kDescription, "hexapod-controller");
  app.footer(kFooter);
  hexapod::addStandardFlags(app);
  app.add_option("--mode", a.mode,
                 "realtime: own clock at controller.rate_hz (default);\n"
                 "lockstep: one tick per HEXAPOD_STATE, on its time")
      ->type_name("realtime|lockstep")
      ->check(CLI::IsMember({"realtime", "lockstep"}).description(""));
  app.add_option("--lcm-url", a.lcm_url, "LCM URL (default: LCM's own default)")->type_name("URL");
  app.add_option("--config", a.config_path, "robot, gains and rates (default: config/hexapod.yaml)")->type_name("FILE");
  app.add_option("--gait-library", a.library_path,
                 "trained DMPs from `tools/hexapod train` (default: train at start-up)")
      ->type_name("FILE");
  app.add_option("--gait", a.gait, "initial gait: tripod, ripple, wave or stand (default: the config's)")
      ->type_name("NAME");
  app.add_option("--period", a.period_s, "initial gait period in seconds (default: the config's)")
      ->type_name("S")
      ->check(hexapod::nonNegativeSeconds());
  app.add_option("--schedule", a.schedule, "gait changes, steering and leg failures in controller time, e.g. \"0:tripod,10:ripple,20:wave\", \"0:tripod,2:turn=0.05,12:heading=90\" (docs/steering.md) or \"0:tripod,5:limp=2,12:restore=2\" (docs/leg-failure.md)")
      ->type_name("LIST");
  app.add_option("--duration", a.duration_s, "realtime: stop after S seconds (default: run until SIGINT/SIGTERM)")
      ->type_name("S")
      ->check(hexapod::nonNegativeSeconds());
  app.add_option_function<std::string>(
         "--loop-cpu", [&a](const std::string& value) { a.loop_cpu = parseLoopCpu(value); },
         "realtime: the CPU the loop runs on alone; LCM's receive thread\n"
         "runs on the others (default auto: of two or more CPUs, the one\n"
         "that has served the fewest device interrupts; none: let the\n"
         "scheduler place both)")
      ->type_name("N|auto|none");
  app.add_option("--random-phases", a.random_phases_seed,
                 "start the six CPG phases at random (uniform in [0, 2 pi),\n"
                 "std::mt19937 seeded with SEED) instead of on the initial\n"
                 "gait's limit cycle; the coupling then pulls them in (Fig 4.5)")
      ->type_name("SEED")
      ->check(hexapod::nonNegativeInteger());
  app.add_option("--check-log", a.check_log,
                 "feed a lock-step log's states to a fresh controller and compare\n"
                 "its targets with the logged ones bit for bit; exit 1 on a difference")
      ->type_name("LOG");
  if (const auto code = hexapod::parseOrExitCode(app, argc, argv)) std::exit(*code);
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hexapod;
  const Arguments args = parseArguments(argc, argv);
  Config config;
  ControllerOptions options;
  std::unique_ptr<motion::GaitLibrary> library;
  try {
    config = loadConfig(args.config_path);
    options.lockstep = args.mode == "lockstep";
    options.initial_gait = config.gait.initial_gait;
    if (!args.gait.empty() && !parseGaitName(args.gait, options.initial_gait)) {
      badUsage("--gait must be tripod, ripple, wave or stand, got '" + args.gait + "'");
    }
    options.initial_period_s = args.period_s;
    if (!args.schedule.empty()) options.schedule = GaitSchedule::parse(args.schedule);
    if (args.random_phases_seed >= 0) {
      std::mt19937 rng(static_cast<std::mt19937::result_type>(args.random_phases_seed));
      std::array<double, kNumLegs> phases{};
      for (double& p : phases) p = 2.0 * 3.14159265358979323846 * (static_cast<double>(rng()) / 4294967296.0);
      options.initial_phases = phases;
    }
    library = std::make_unique<motion::GaitLibrary>(
        args.library_path.empty() ? motion::GaitLibrary::train(config)
                                  : motion::GaitLibrary::load(args.library_path, config));
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "hexapod-controller: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-controller: %s\n", e.what());
    return 2;
  }

  if (!args.check_log.empty()) return checkLog(args.check_log, config, *library, std::move(options));
  CpuSplit cpus;
  if (args.mode == "realtime") {
    try {
      cpus = splitCpus(allowedCpus(), args.loop_cpu, deviceInterruptsPerCpu(readProcInterrupts()));
    } catch (const std::invalid_argument& e) {
      badUsage(std::string("--loop-cpu: ") + e.what());
    }
  }

  // Real-time policy before LCM starts its receive thread, so the thread
  // inherits it and states and commands are not delivered late.
  const std::string realtime = args.mode == "realtime" ? requestRealtime(kControllerFifoPriority) : std::string();
  lcm::LCM lcm(args.lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "hexapod-controller: cannot open LCM on '%s' (is there a multicast route? see README)\n",
                 args.lcm_url.c_str());
    return 1;
  }
  // The loop thread one step above LCM's receive thread: that thread wakes for
  // every packet on the group, the process's own looped-back messages too, and
  // at equal priority it delays the loop's wake-up.
  if (args.mode == "realtime") raiseThreadPriority(kControllerLoopPriorityStep);
  installStopHandlers();
  std::printf("controller: %s at %.0f Hz on '%s', gait %s, library %s\n", args.mode.c_str(),
              config.controller.rate_hz, args.lcm_url.empty() ? "(LCM default)" : args.lcm_url.c_str(),
              gaitName(options.initial_gait), args.library_path.empty() ? "trained at start-up" : args.library_path.c_str());
  std::fflush(stdout);
  try {
    LcmSink sink(lcm);
    ControllerNode node(config, *library, sink, std::move(options));
    if (args.mode == "lockstep") return runLockstep(lcm, node, config);
    std::printf("controller: %s\n", realtime.c_str());
    std::fflush(stdout);
    return runRealtime(lcm, node, config, args.duration_s, cpus);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-controller: %s\n", e.what());
    return 1;
  }
}
