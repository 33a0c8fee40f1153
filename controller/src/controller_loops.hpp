// The controller's three ways to run: real time on its own clock, lock-step on
// the simulator's clock, and the log check that replays a lock-step log.
#pragma once

#include <string>

#include "controller_node.hpp"
#include "hexapod/periodic_loop.hpp"

namespace lcm {
class LCM;
}

namespace hexapod {

// Publishes through LCM's C API: lcm::LCM::publish takes the channel as a
// std::string, which allocates for names longer than the small-string buffer.
class LcmSink : public MessageSink {
 public:
  explicit LcmSink(lcm::LCM& lcm);
  void publish(const char* channel, const uint8_t* data, int size) override;

 private:
  lcm::LCM& lcm_;
};

// Stop flag set by SIGINT and SIGTERM.
void installStopHandlers();
bool stopRequested();

// Each returns the process exit code.
// `cpus`: where the loop and LCM's receive thread go (loop_cpu -1: anywhere).
int runRealtime(lcm::LCM& lcm, ControllerNode& node, const Config& config, double duration_s, const CpuSplit& cpus);
int runLockstep(lcm::LCM& lcm, ControllerNode& node, const Config& config);
// Feeds the logged states and gait commands to a fresh node in log order and
// compares the targets it produces with the logged ones, bit for bit.
int checkLog(const std::string& log_path, const Config& config, const motion::GaitLibrary& library,
             ControllerOptions options);

// One line for the end-of-run completeness check in tools/hexapod run.
void printSentCounts(const ControllerNode& node);

}  // namespace hexapod
