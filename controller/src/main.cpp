// hexapod-controller: config, then the gait library, then the loop.
#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>

#include "controller_loops.hpp"
#include "hexapod/build_info.hpp"
#include "hexapod/periodic_loop.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace {

constexpr const char* kUsage = R"(usage: hexapod-controller [options]

Runs the CPG and the twelve rhythmic DMPs and publishes joint targets over LCM.

  --mode realtime|lockstep   realtime: own clock at controller.rate_hz (default);
                             lockstep: one tick per HEXAPOD_STATE, on its time
  --lcm-url URL              LCM URL (default: LCM's own default)
  --config FILE              robot, gains and rates (default: config/hexapod.yaml)
  --gait-library FILE        trained DMPs from `tools/hexapod train` (default: train at start-up)
  --gait NAME                initial gait: tripod, ripple, wave or stand (default: the config's)
  --period S                 initial gait period in seconds (default: the config's)
  --schedule LIST            gait changes in controller time, e.g. "0:tripod,10:ripple,20:wave"
  --duration S               realtime: stop after S seconds (default: run until SIGINT/SIGTERM)
  --loop-cpu N|auto|none     realtime: the CPU the loop runs on alone; LCM's receive thread
                             runs on the others (default auto: of two or more CPUs, the one
                             that has served the fewest device interrupts; none: let the
                             scheduler place both)
  --random-phases SEED       start the six CPG phases at random (uniform in [0, 2 pi),
                             std::mt19937 seeded with SEED) instead of on the initial
                             gait's limit cycle; the coupling then pulls them in (Fig 4.5)
  --check-log LOG            feed a lock-step log's states to a fresh controller and compare
                             its targets with the logged ones bit for bit; exit 1 on a difference
  --build-info               print the instruction level and flags of this build (JSON), then exit
  --help                     this text

Channels: publishes HEXAPOD_JOINT_TARGETS and HEXAPOD_CPG every tick and
HEXAPOD_CONTROLLER_STATS about once a second; listens on HEXAPOD_STATE and
HEXAPOD_GAIT_COMMAND. Exit codes: 0 done, 1 runtime failure, 2 bad input.
)";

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

double parseSeconds(const char* flag, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !(v >= 0)) badUsage(std::string(flag) + " needs a number of seconds >= 0, got '" + text + "'");
  return v;
}

Arguments parseArguments(int argc, char** argv) {
  Arguments a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    }
    if (flag == "--build-info") {
      std::printf("%s\n", hexapod::buildInfoJson().c_str());
      std::exit(0);
    }
    if (i + 1 >= argc) badUsage("unknown option or missing value: " + flag);
    const std::string value = argv[++i];
    if (flag == "--mode") a.mode = value;
    else if (flag == "--lcm-url") a.lcm_url = value;
    else if (flag == "--config") a.config_path = value;
    else if (flag == "--gait-library") a.library_path = value;
    else if (flag == "--gait") a.gait = value;
    else if (flag == "--period") a.period_s = parseSeconds("--period", value);
    else if (flag == "--schedule") a.schedule = value;
    else if (flag == "--duration") a.duration_s = parseSeconds("--duration", value);
    else if (flag == "--check-log") a.check_log = value;
    else if (flag == "--loop-cpu") {
      char* end = nullptr;
      const long cpu = std::strtol(value.c_str(), &end, 10);
      if (value == "auto") a.loop_cpu = hexapod::kAutoLoopCpu;
      else if (value == "none") a.loop_cpu = hexapod::kNoLoopCpu;
      else if (end != value.c_str() && *end == '\0' && cpu >= 0 && cpu < 1024) a.loop_cpu = static_cast<int>(cpu);
      else badUsage("--loop-cpu needs a CPU number, auto or none, got '" + value + "'");
    }
    else if (flag == "--random-phases") {
      char* end = nullptr;
      a.random_phases_seed = std::strtol(value.c_str(), &end, 10);
      if (end == value.c_str() || *end != '\0' || a.random_phases_seed < 0) badUsage("--random-phases needs a seed >= 0, got '" + value + "'");
    }
    else badUsage("unknown option: " + flag);
  }
  if (a.mode != "realtime" && a.mode != "lockstep") badUsage("--mode must be realtime or lockstep, got '" + a.mode + "'");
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
  const std::string realtime = args.mode == "realtime" ? requestRealtime(80) : std::string();
  lcm::LCM lcm(args.lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "hexapod-controller: cannot open LCM on '%s' (is there a multicast route? see README)\n",
                 args.lcm_url.c_str());
    return 1;
  }
  // The loop thread one step above LCM's receive thread: that thread wakes for
  // every packet on the group, the process's own looped-back messages too, and
  // at equal priority it delays the loop's wake-up.
  if (args.mode == "realtime") raiseThreadPriority(1);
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
