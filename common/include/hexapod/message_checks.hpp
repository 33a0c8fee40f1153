// What every subscriber checks before it uses a message (issue: reliability).
// A message that fails is dropped, counted, and never applied. The checks are
// pure functions on the generated types, shared by both processes.
#pragma once

#include <hexapod/cpg_state_t.hpp>
#include <hexapod/gait_command_t.hpp>
#include <hexapod/gait_command_v2_t.hpp>
#include <hexapod/joint_targets_t.hpp>
#include <hexapod/leg_command_t.hpp>
#include <hexapod/robot_state_t.hpp>

#include <cstdint>
#include <exception>
#include <limits>

#include "hexapod/config.hpp"

namespace hexapod {

enum class Verdict {
  Ok,
  NotFinite,      // NaN or Inf in a field
  OutOfLimits,    // a joint target outside the joint limits
  SeqBackwards,   // seq not after the last accepted one
  TimeBackwards,  // t before the last accepted one
  UnknownGait,
  BadPeriod,
  BadTransition,
  RateLimited,
  BadStride,      // |stride_scale| over the controller's bound
  BadSteering,    // not one of the STEER_ constants
  BadLeg,         // a leg index outside 0-5
  BadAction,      // not one of leg_command_t's ACTION_ constants
};

const char* verdictText(Verdict verdict);

// The order of one stream: seq strictly increasing, t never decreasing.
class StreamOrder {
 public:
  Verdict check(int64_t seq, double t) const;
  void accept(int64_t seq, double t);
  void reset() { seen_ = false; }
  bool seen() const { return seen_; }
  double lastTime() const { return last_t_; }

 private:
  bool seen_ = false;
  int64_t last_seq_ = -1;
  double last_t_ = -std::numeric_limits<double>::infinity();
};

Verdict checkJointTargets(const joint_targets_t& msg, const RobotParams& robot);
Verdict checkRobotState(const robot_state_t& msg);

// Gait periods a command may ask for, in seconds.
constexpr double kMinGaitPeriodS = 0.25;
constexpr double kMaxGaitPeriodS = 10.0;
constexpr double kMaxTransitionS = 30.0;

// Fills `gait` on success. A period of 0 means "keep the current one".
Verdict checkGaitCommand(const gait_command_t& msg, Gait& gait);
// A version 2 command (gait_command_v2_t): finite fields, a known gait or
// KEEP_GAIT (`keep_gait` then true), a period and transition as above, a
// stride scale within +-1.5 and a known steering mode.
Verdict checkGaitCommand(const gait_command_v2_t& msg, Gait& gait, bool& keep_gait);
// A leg command (leg_command_t): fills the 0-based leg and what happens to it.
Verdict checkLegCommand(const leg_command_t& msg, int& leg, LegFailure& failure);

// Decodes a raw LCM payload; false on a fingerprint mismatch, short data or a
// malformed field. lcm-gen 1.3.1's string decoding throws std::length_error on
// a string length of 0 or less (found by tests/fuzz/fuzz_messages.cpp), which
// would otherwise end the process from inside an LCM callback.
template <typename Msg>
bool decodeMessage(const void* data, uint32_t size, Msg& msg) {
  try {
    return msg.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (const std::exception&) {
    return false;
  }
}

// The one type with a string: its length field is checked before lcm-gen's
// decoder sees it, because a negative length makes that decoder read (and
// allocate) far past the payload.
bool decodeMessage(const void* data, uint32_t size, gait_command_t& msg);
bool decodeMessage(const void* data, uint32_t size, gait_command_v2_t& msg);

}  // namespace hexapod
