// The controller process's core, between the motion library and LCM: it
// validates what arrives, runs one controller step per tick, and encodes what
// leaves into buffers sized once at start-up. It sees LCM only through
// MessageSink, so a test or the log checker can stand in for the network.
#pragma once

#include <array>
#include <optional>

#include <hexapod/cpg_state_t.hpp>
#include <hexapod/joint_targets_t.hpp>
#include <hexapod/leg_command_t.hpp>
#include <hexapod/loop_stats_t.hpp>

#include <cstdint>
#include <vector>

#include "hexapod/motion/gait_schedule.hpp"
#include "hexapod/channels.hpp"
#include "hexapod/config.hpp"
#include "hexapod/message_checks.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/periodic_loop.hpp"

namespace hexapod {

class MessageSink {
 public:
  virtual ~MessageSink() = default;
  virtual void publish(const char* channel, const uint8_t* data, int size) = 0;
};

struct ControllerOptions {
  bool lockstep = false;
  Gait initial_gait = Gait::Tripod;
  double initial_period_s = 0;  // 0: the config's
  GaitSchedule schedule;
  // Start the CPG at these phases (rad) instead of on the initial gait's limit
  // cycle (--random-phases: the convergence run, Fig 4.5).
  std::optional<std::array<double, kNumLegs>> initial_phases;
};

class ControllerNode {
 public:
  ControllerNode(const Config& config, const motion::GaitLibrary& library, MessageSink& sink,
                 ControllerOptions options);

  // Raw payloads from the wire. In lock-step a state whose t is new runs one
  // tick at that time; a repeated t re-sends the last targets (the simulator
  // repeats its state until a target for it arrives).
  void onState(const void* data, uint32_t size);
  // `now_s` is any monotonic clock in seconds; it drives the rate limit,
  // shared by both command types.
  void onGaitCommand(const void* data, uint32_t size, double now_s);
  // gait_command_v2_t (HEXAPOD_GAIT_COMMAND_V2): the gait, the stride scale
  // and the steering. A seq not after the last applied one is refused unless
  // it is 0 (a restarted sender).
  void onGaitCommandV2(const void* data, uint32_t size, double now_s);
  // leg_command_t (HEXAPOD_LEG_COMMAND): a leg out of service or back
  // (LocomotionController::setLegFailure). Not rate-limited: the five-leg
  // gait must follow a failure at once. A schedule's leg entry is published
  // on the same channel before its tick's targets, so that the simulator
  // fails the leg from that tick on; the node hears it back as a repeat.
  void onLegCommand(const void* data, uint32_t size);

  // One tick on the controller's own clock (real-time mode).
  void tick();
  void publishStats(const TimingSummary& timing, int64_t period_ns);

  int64_t ticks() const { return ticks_; }
  const motion::LocomotionController& controller() const { return controller_; }
  int64_t rejectedMessages() const { return rejected_; }
  int64_t wrongTypeMessages() const { return wrong_type_; }
  bool seenState() const { return state_order_.seen(); }
  double lastComputeNs() const { return last_compute_ns_; }
  const joint_targets_t& lastTargets() const { return targets_; }
  // Messages sent per channel, for the end-of-run completeness check.
  int64_t sentTargets() const { return sent_targets_; }
  int64_t sentCpg() const { return sent_cpg_; }
  int64_t sentStats() const { return sent_stats_; }

 private:
  void runTick(double t);
  void reject(const char* what, Verdict verdict);
  void sendTargets();
  template <typename Msg>
  void send(const char* channel, Msg& msg, std::vector<uint8_t>& buffer, int64_t& sent);

  const Config& config_;
  MessageSink& sink_;
  ControllerOptions options_;
  motion::LocomotionController controller_;
  motion::JointTargets joint_out_;
  motion::CpgOutput cpg_out_;
  motion::SensedState sensed_;  // decoded from the last accepted HEXAPOD_STATE

  joint_targets_t targets_{};
  cpg_state_t cpg_{};
  loop_stats_t stats_{};
  robot_state_t state_in_{};
  gait_command_t command_in_{};
  gait_command_v2_t command_v2_in_{};
  int64_t last_command_v2_seq_ = -1;
  leg_command_t leg_in_{}, leg_out_{};
  std::vector<uint8_t> targets_buffer_, cpg_buffer_, stats_buffer_, leg_buffer_;

  StreamOrder state_order_;
  double last_tick_t_ = -1;
  double last_command_s_ = -1e300;
  int64_t ticks_ = 0;
  int64_t sent_targets_ = 0, sent_cpg_ = 0, sent_stats_ = 0, sent_leg_commands_ = 0;
  int64_t rejected_ = 0;
  int64_t wrong_type_ = 0;
  int64_t received_ = 0;
  double last_compute_ns_ = 0;
};

}  // namespace hexapod
