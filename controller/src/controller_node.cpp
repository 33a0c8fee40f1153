#include "controller_node.hpp"

#include "hexapod/loop_stats.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

namespace hexapod {

namespace {
// Log the first rejections in full, then every 100th: a flood of bad input
// must not turn into a flood of output.
bool shouldLog(int64_t count) { return count <= 10 || count % 100 == 0; }

template <typename Msg>
std::vector<uint8_t> bufferFor(const Msg& msg) {
  return std::vector<uint8_t>(static_cast<std::size_t>(msg.getEncodedSize()));
}
}  // namespace

ControllerNode::ControllerNode(const Config& config, const motion::GaitLibrary& library,
                               MessageSink& sink, ControllerOptions options)
    : config_(config),
      sink_(sink),
      options_(std::move(options)),
      controller_(config, library),
      targets_buffer_(bufferFor(targets_)),
      cpg_buffer_(bufferFor(cpg_)),
      stats_buffer_(bufferFor(stats_)),
      leg_buffer_(bufferFor(leg_out_)) {
  controller_.reset();
  if (options_.initial_gait != config.gait.initial_gait || options_.initial_period_s != 0) {
    if (!controller_.requestGait(options_.initial_gait, options_.initial_period_s, 0.0)) {
      throw std::invalid_argument("the initial gait or period was refused");
    }
  }
  if (options_.initial_phases) controller_.resetPhases(*options_.initial_phases);
}

template <typename Msg>
void ControllerNode::send(const char* channel, Msg& msg, std::vector<uint8_t>& buffer,
                          int64_t& sent) {
  msg.utime = wallClockUs();
  msg.seq = sent++;
  msg.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
  sink_.publish(channel, buffer.data(), static_cast<int>(buffer.size()));
}

void ControllerNode::reject(const char* what, Verdict verdict) {
  ++rejected_;
  if (shouldLog(rejected_)) {
    std::fprintf(stderr, "controller: rejected %s: %s (%lld rejected so far)\n", what,
                 verdictText(verdict), static_cast<long long>(rejected_));
  }
}

void ControllerNode::onState(const void* data, uint32_t size) {
  if (!decodeMessage(data, size, state_in_)) {
    ++wrong_type_;
    if (shouldLog(wrong_type_)) std::fprintf(stderr, "controller: %s: not a robot_state_t, ignored\n", channels::kState);
    return;
  }
  Verdict verdict = checkRobotState(state_in_);
  if (verdict == Verdict::Ok) verdict = state_order_.check(state_in_.seq, state_in_.t);
  if (verdict != Verdict::Ok) return reject(channels::kState, verdict);
  state_order_.accept(state_in_.seq, state_in_.t);
  ++received_;
  // The feedback's measurements (controller.feedback): in real time the next
  // tick uses the latest state; in lock-step the state that triggers the tick,
  // so a run stays deterministic. Open loop ignores them.
  motion::senseState(state_in_, sensed_);
  controller_.setSensedState(sensed_);
  if (!options_.lockstep) return;
  if (ticks_ > 0 && state_in_.t <= last_tick_t_) {
    sendTargets();  // the simulator is still waiting for this tick's targets
    return;
  }
  runTick(state_in_.t);
}

void ControllerNode::onGaitCommand(const void* data, uint32_t size, double now_s) {
  if (!decodeMessage(data, size, command_in_)) {
    ++wrong_type_;
    if (shouldLog(wrong_type_)) std::fprintf(stderr, "controller: %s: not a gait_command_t, ignored\n", channels::kGaitCommand);
    return;
  }
  Gait gait = Gait::Tripod;
  Verdict verdict = checkGaitCommand(command_in_, gait);
  if (verdict == Verdict::Ok && now_s - last_command_s_ < config_.controller.gait_command_min_interval_s) {
    verdict = Verdict::RateLimited;
  }
  if (verdict == Verdict::Ok &&
      !controller_.requestGait(gait, command_in_.period, command_in_.transition_s)) {
    verdict = Verdict::BadPeriod;
  }
  if (verdict != Verdict::Ok) return reject(channels::kGaitCommand, verdict);
  last_command_s_ = now_s;
  ++received_;
  std::fprintf(stderr, "controller: t=%.3f s: gait command: %s, period %.3f s, transition %.3f s\n",
               controller_.time(), gaitName(gait), command_in_.period, command_in_.transition_s);
}

void ControllerNode::onGaitCommandV2(const void* data, uint32_t size, double now_s) {
  if (!decodeMessage(data, size, command_v2_in_)) {
    ++wrong_type_;
    if (shouldLog(wrong_type_)) {
      std::fprintf(stderr, "controller: %s: not a gait_command_v2_t, ignored\n", channels::kGaitCommandV2);
    }
    return;
  }
  const gait_command_v2_t& c = command_v2_in_;
  Gait gait = Gait::Tripod;
  bool keep_gait = false;
  Verdict verdict = checkGaitCommand(c, gait, keep_gait);
  if (verdict == Verdict::Ok && c.seq != 0 && c.seq <= last_command_v2_seq_) verdict = Verdict::SeqBackwards;
  if (verdict == Verdict::Ok && now_s - last_command_s_ < config_.controller.gait_command_min_interval_s) {
    verdict = Verdict::RateLimited;
  }
  // The gait first: a refused period (outside the controller's range at this
  // rate) changes nothing, the stride and steering included.
  if (verdict == Verdict::Ok && !keep_gait && !controller_.requestGait(gait, c.period_s, c.transition_s)) {
    verdict = Verdict::BadPeriod;
  }
  if (verdict != Verdict::Ok) return reject(channels::kGaitCommandV2, verdict);
  controller_.setStrideScale(c.stride_scale);
  if (c.steering == gait_command_v2_t::STEER_TURN_RATE) controller_.setTurnRate(c.turn_rate_rad_s);
  if (c.steering == gait_command_v2_t::STEER_HEADING) controller_.setHeading(c.heading_rad);
  if (c.steering == gait_command_v2_t::STEER_STRAIGHT) controller_.stopSteering();
  last_command_v2_seq_ = c.seq;
  last_command_s_ = now_s;
  ++received_;
  std::fprintf(stderr,
               "controller: t=%.3f s: gait command v2 (seq %lld): %s, period %.3f s, transition %.3f s, stride %.3f, "
               "steering %d (turn %.3f rad/s, heading %.3f rad)\n",
               controller_.time(), static_cast<long long>(c.seq), keep_gait ? "gait kept" : gaitName(gait), c.period_s,
               c.transition_s, c.stride_scale, static_cast<int>(c.steering), c.turn_rate_rad_s, c.heading_rad);
}

void ControllerNode::onLegCommand(const void* data, uint32_t size) {
  if (!decodeMessage(data, size, leg_in_)) {
    ++wrong_type_;
    if (shouldLog(wrong_type_)) std::fprintf(stderr, "controller: %s: not a leg_command_t, ignored\n", channels::kLegCommand);
    return;
  }
  int leg = 0;
  LegFailure failure = LegFailure::None;
  Verdict verdict = checkLegCommand(leg_in_, leg, failure);
  // A repeat (the node hears its own commands) changes nothing, and is not logged.
  const int failed_before = controller_.failedLeg();
  const LegFailure failure_before = controller_.state().leg_failure;
  if (verdict == Verdict::Ok && !controller_.setLegFailure(leg, failure)) verdict = Verdict::BadLeg;
  if (verdict != Verdict::Ok) return reject(channels::kLegCommand, verdict);
  ++received_;
  if (controller_.failedLeg() != failed_before || controller_.state().leg_failure != failure_before) {
    std::fprintf(stderr, "controller: t=%.3f s: leg command (seq %lld): leg %d %s: %s\n", controller_.time(),
                 static_cast<long long>(leg_in_.seq), leg + 1, legFailureName(failure),
                 failure == LegFailure::None ? "the commanded gait" : "the five-leg gait");
  }
}

void ControllerNode::tick() { runTick(controller_.time()); }

void ControllerNode::runTick(double t) {
  const auto start = std::chrono::steady_clock::now();
  if (const ScheduleEntry* due = options_.schedule.takeDue(t)) {
    const bool applied = motion::applyScheduleEntry(*due, controller_);
    std::fprintf(stderr, "controller: t=%.3f s: schedule: %s%s\n", t, describe(*due).c_str(),
                 applied ? "" : " (refused)");
    if (applied && due->has_leg_failure) {
      // To the simulator, before this tick's targets (the rollout applies it there too).
      leg_out_.leg_index = static_cast<int8_t>(due->leg);
      leg_out_.action = static_cast<int8_t>(due->leg_failure);
      send(channels::kLegCommand, leg_out_, leg_buffer_, sent_leg_commands_);
    }
  }
  controller_.step(joint_out_, cpg_out_);
  last_tick_t_ = t;
  ++ticks_;

  targets_.t = t;
  for (int j = 0; j < kNumJoints; ++j) {
    targets_.q[j] = joint_out_.q[j];
    targets_.qd[j] = joint_out_.qd[j];
  }
  targets_.gait = static_cast<int8_t>(cpg_out_.gait);
  sendTargets();

  cpg_.t = t;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    cpg_.phase[leg] = cpg_out_.phase[leg];
    cpg_.alpha[leg] = cpg_out_.alpha[leg];
    cpg_.omega[leg] = cpg_out_.omega[leg];
  }
  cpg_.gait = static_cast<int8_t>(cpg_out_.gait);
  cpg_.duty_factor = cpg_out_.duty_factor;
  send(channels::kCpg, cpg_, cpg_buffer_, sent_cpg_);
  last_compute_ns_ = static_cast<double>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count());
}

void ControllerNode::sendTargets() { send(channels::kJointTargets, targets_, targets_buffer_, sent_targets_); }

void ControllerNode::publishStats(const TimingSummary& timing, int64_t period_ns) {
  fillLoopTiming(stats_, timing, period_ns);
  stats_.rejected_messages = rejected_;
  stats_.wrong_type_messages = wrong_type_;
  stats_.messages_received = received_;
  stats_.t = last_tick_t_ < 0 ? 0.0 : last_tick_t_;
  stats_.watchdog = !state_order_.seen() ? loop_stats_t::WATCHDOG_WAITING : loop_stats_t::WATCHDOG_OK;
  send(channels::kControllerStats, stats_, stats_buffer_, sent_stats_);
}

}  // namespace hexapod
