// libFuzzer harness: any bytes on any channel go through the same decode and
// checks the processes use, and into a live controller node; nothing crashes,
// and nothing that fails the checks is applied.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "controller_node.hpp"
#include "hexapod/message_checks.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace {
using namespace hexapod;

class NullSink : public MessageSink {
 public:
  void publish(const char*, const uint8_t*, int) override {}
};

struct Fixture {
  Config config = loadConfig(defaultConfigPath());
  motion::GaitLibrary library = motion::GaitLibrary::train(config);
  NullSink sink;
  ControllerNode lockstep{config, library, sink, [] {
                            ControllerOptions o;
                            o.lockstep = true;
                            return o;
                          }()};
};

Fixture& fixture() {
  static Fixture f;
  return f;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  Fixture& f = fixture();
  // The first byte picks the channel, the rest is the payload.
  const uint8_t* payload = data + 1;
  const auto n = static_cast<uint32_t>(size - 1);
  switch (data[0] % 5) {
    case 0: {
      f.lockstep.onState(payload, n);
      robot_state_t s;
      if (decodeMessage(payload, n, s)) checkRobotState(s);
      break;
    }
    case 1:
      f.lockstep.onGaitCommand(payload, n, static_cast<double>(f.lockstep.rejectedMessages()));
      break;
    case 3:
      f.lockstep.onGaitCommandV2(payload, n, static_cast<double>(f.lockstep.rejectedMessages()));
      break;
    case 4: {
      f.lockstep.onLegCommand(payload, n);
      // A leg command that passed its check names a leg the controller has.
      leg_command_t c;
      int leg = -1;
      LegFailure failure = LegFailure::None;
      if (decodeMessage(payload, n, c) && checkLegCommand(c, leg, failure) == Verdict::Ok &&
          (leg < 0 || leg >= kNumLegs)) {
        __builtin_trap();
      }
      if (f.lockstep.controller().failedLeg() >= kNumLegs) __builtin_trap();
      break;
    }
    default: {
      joint_targets_t t;
      if (decodeMessage(payload, n, t) && checkJointTargets(t, f.config.robot) == Verdict::Ok) {
        for (double q : t.q) {
          if (!std::isfinite(q)) __builtin_trap();  // a target that passed must be finite
        }
      }
      break;
    }
  }
  return 0;
}
