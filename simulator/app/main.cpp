// hexapod-simulator: read the config, wire the node, run the loop.
#include <csignal>
#include <cstdio>

#include "hexapod/channels.hpp"
#include "hexapod/sim/cli.hpp"

namespace {
std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  using namespace hexapod;
  sim::CliOptions opt;
  if (const auto code = sim::parseCommandLine(argc, argv, opt)) return *code;
  sim::SimModel model;
  try {
    model = sim::SimModel::fromConfig(loadConfig(opt.config_path));
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "hexapod-simulator: %s\n", e.what());
    return 2;
  }
  // Before LCM starts its receive thread, so that the thread inherits the
  // real-time policy: a normal-priority receive thread on a loaded machine
  // delivered targets tens of ms late and tripped the watchdog.
  const bool lockstep = opt.mode == sim::Mode::Lockstep;
  const std::string realtime = lockstep ? std::string() : requestRealtime(kSimulatorFifoPriority);
  lcm::LCM lcm(opt.lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "hexapod-simulator: cannot open LCM at '%s'\n", opt.lcm_url.c_str());
    return 1;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  sim::SimulatorNode node(model, lcm);
  node.setFaultInjection(opt.faults);
  std::printf("hexapod-simulator: mode %s, lcm '%s', physics %.0f Hz, control %.0f Hz, ground %s, duration %s\n",
              lockstep ? "lockstep" : "realtime", opt.lcm_url.c_str(), 1.0 / model.physics_dt_s,
              1.0 / model.control_period_s, model.config.ground.model.c_str(),
              opt.duration_s > 0 ? (std::to_string(opt.duration_s) + " s").c_str() : "until signalled");
  if (opt.faults.drop_targets > 0) {
    std::printf("hexapod-simulator: fault injection: dropping %.3g of the targets (seed %llu)\n",
                opt.faults.drop_targets, static_cast<unsigned long long>(opt.faults.drop_seed));
  }
  std::fflush(stdout);
  if (!lockstep) std::printf("hexapod-simulator: %s\n", realtime.c_str());
  const int64_t t0 = monotonicNs();
  if (lockstep) {
    node.runLockstep(opt.duration_s, g_stop);
  } else {
    node.runRealtime(opt.duration_s, g_stop);
  }
  const double wall = (monotonicNs() - t0) * 1e-9;
  const auto& c = node.counters();
  if (lockstep && node.firstTargetNs() > 0) {
    // The figure the benchmark takes: from the first target, without the
    // start-up wait for the controller.
    const double stepping = (monotonicNs() - node.firstTargetNs()) * 1e-9;
    std::printf("hexapod-simulator: lock-step from the first target: %.3f s wall (%.1fx)\n", stepping,
                stepping > 0 ? node.simulation().time() / stepping : 0.0);
  }
  std::printf("hexapod-simulator: simulated %.3f s in %.3f s wall (%.1fx), %lld targets accepted, %lld rejected, "
              "%lld wrong type, %lld dropped (fault injection), %lld states published, %lld controller session(s)\n",
              node.simulation().time(), wall, wall > 0 ? node.simulation().time() / wall : 0.0,
              static_cast<long long>(c.messages_received), static_cast<long long>(c.rejected_messages),
              static_cast<long long>(c.wrong_type_messages), static_cast<long long>(c.dropped_targets),
              static_cast<long long>(c.states_published), static_cast<long long>(c.sessions));
  // For the end-of-run completeness check in tools/hexapod run.
  std::printf("simulator: sent %s=%lld %s=%lld\n", channels::kState, static_cast<long long>(c.states_published),
              channels::kSimStats, static_cast<long long>(c.stats_published));
  return 0;
}
