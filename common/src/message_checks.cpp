#include "hexapod/message_checks.hpp"

#include <cmath>

#include "hexapod/state_checks.hpp"

namespace hexapod {

const char* verdictText(Verdict verdict) {
  switch (verdict) {
    case Verdict::Ok: return "ok";
    case Verdict::NotFinite: return "NaN or Inf in a field";
    case Verdict::OutOfLimits: return "joint target outside the joint limits";
    case Verdict::SeqBackwards: return "seq did not increase";
    case Verdict::TimeBackwards: return "t went backwards";
    case Verdict::UnknownGait: return "unknown gait";
    case Verdict::BadPeriod: return "period out of range";
    case Verdict::BadTransition: return "transition time out of range";
    case Verdict::RateLimited: return "too many gait commands (rate limit)";
    case Verdict::BadStride: return "stride scale out of range";
    case Verdict::BadSteering: return "unknown steering mode";
    case Verdict::BadLeg: return "leg index outside 0-5";
    case Verdict::BadAction: return "unknown leg action";
  }
  return "?";
}

Verdict StreamOrder::check(int64_t seq, double t) const {
  if (!seen_) return Verdict::Ok;
  if (seq <= last_seq_) return Verdict::SeqBackwards;
  if (t < last_t_) return Verdict::TimeBackwards;
  return Verdict::Ok;
}

void StreamOrder::accept(int64_t seq, double t) {
  seen_ = true;
  last_seq_ = seq;
  last_t_ = t;
}

Verdict checkJointTargets(const joint_targets_t& msg, const RobotParams& robot) {
  if (!std::isfinite(msg.t) || !allFinite(msg.q) || !allFinite(msg.qd)) return Verdict::NotFinite;
  if (msg.gait < joint_targets_t::TRIPOD || msg.gait > joint_targets_t::STAND) return Verdict::UnknownGait;
  return jointTargetsWithinLimits(msg.q, robot) ? Verdict::Ok : Verdict::OutOfLimits;
}

Verdict checkRobotState(const robot_state_t& msg) {
  return stateIsFinite(msg) ? Verdict::Ok : Verdict::NotFinite;
}

bool decodeMessage(const void* data, uint32_t size, gait_command_t& msg) {
  // fingerprint (8) + utime (8) + string length (4) + string + period (8) + transition_s (8)
  constexpr uint32_t kLengthAt = 16, kFixed = 20 + 16;
  if (size < kFixed) return false;
  const auto* bytes = static_cast<const uint8_t*>(data);
  const int64_t length = static_cast<int32_t>((uint32_t{bytes[kLengthAt]} << 24) | (uint32_t{bytes[kLengthAt + 1]} << 16) |
                                              (uint32_t{bytes[kLengthAt + 2]} << 8) | uint32_t{bytes[kLengthAt + 3]});
  if (length < 1 || length != static_cast<int64_t>(size) - kFixed || bytes[20 + length - 1] != 0) return false;
  try {
    return msg.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (const std::exception&) {
    return false;
  }
}

bool decodeMessage(const void* data, uint32_t size, gait_command_v2_t& msg) {
  // Fixed size (no strings or variable arrays): a wrong size is another type.
  constexpr uint32_t kSize = 8 + 8 + 8 + 1 + 8 + 8 + 8 + 1 + 8 + 8;
  if (size != kSize) return false;
  try {
    return msg.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (const std::exception&) {
    return false;
  }
}

Verdict checkGaitCommand(const gait_command_v2_t& msg, Gait& gait, bool& keep_gait) {
  for (double v : {msg.period_s, msg.transition_s, msg.stride_scale, msg.turn_rate_rad_s, msg.heading_rad}) {
    if (!std::isfinite(v)) return Verdict::NotFinite;
  }
  keep_gait = msg.gait == gait_command_v2_t::KEEP_GAIT;
  if (!keep_gait) {
    if (msg.gait < joint_targets_t::TRIPOD || msg.gait > joint_targets_t::STAND) return Verdict::UnknownGait;
    gait = static_cast<Gait>(msg.gait);
  }
  if (msg.period_s != 0.0 && (msg.period_s < kMinGaitPeriodS || msg.period_s > kMaxGaitPeriodS)) {
    return Verdict::BadPeriod;
  }
  if (msg.transition_s < 0.0 || msg.transition_s > kMaxTransitionS) return Verdict::BadTransition;
  if (std::fabs(msg.stride_scale) > kMaxStrideScale) return Verdict::BadStride;
  if (msg.steering < gait_command_v2_t::STEER_KEEP || msg.steering > gait_command_v2_t::STEER_STRAIGHT) {
    return Verdict::BadSteering;
  }
  return Verdict::Ok;
}

Verdict checkLegCommand(const leg_command_t& msg, int& leg, LegFailure& failure) {
  if (msg.leg_index < 0 || msg.leg_index >= kNumLegs) return Verdict::BadLeg;
  switch (msg.action) {
    case leg_command_t::ACTION_RESTORE: failure = LegFailure::None; break;
    case leg_command_t::ACTION_LIMP: failure = LegFailure::Limp; break;
    case leg_command_t::ACTION_LOCK: failure = LegFailure::Locked; break;
    default: return Verdict::BadAction;
  }
  static_assert(static_cast<int>(LegFailure::None) == leg_command_t::ACTION_RESTORE &&
                    static_cast<int>(LegFailure::Limp) == leg_command_t::ACTION_LIMP &&
                    static_cast<int>(LegFailure::Locked) == leg_command_t::ACTION_LOCK,
                "LegFailure is leg_command_t's ACTION_ values");
  leg = msg.leg_index;
  return Verdict::Ok;
}

Verdict checkGaitCommand(const gait_command_t& msg, Gait& gait) {
  if (!std::isfinite(msg.period) || !std::isfinite(msg.transition_s)) return Verdict::NotFinite;
  Gait parsed = Gait::Tripod;
  if (!parseGaitName(msg.gait, parsed)) return Verdict::UnknownGait;
  if (msg.period != 0.0 && (msg.period < kMinGaitPeriodS || msg.period > kMaxGaitPeriodS)) {
    return Verdict::BadPeriod;
  }
  if (msg.transition_s < 0.0 || msg.transition_s > kMaxTransitionS) return Verdict::BadTransition;
  gait = parsed;
  return Verdict::Ok;
}

}  // namespace hexapod
