// Validation of a received joint_targets_t before it is used (issue 9 items
// 2-3): decoding and fingerprint failures are the caller's (wrong_type); here
// NaN/Inf, targets outside the joint limits, and seq or t going backwards.
#pragma once

#include <hexapod/joint_targets_t.hpp>

#include <cstdint>
#include <limits>

#include "hexapod/message_checks.hpp"
#include "hexapod/sim/sim_model.hpp"

namespace hexapod::sim {

enum class TargetVerdict {
  Accept,
  NonFinite,      // NaN or Inf in any field
  OutOfLimits,    // a q outside [q_min, q_max]
  UnknownGait,    // gait not one of joint_targets_t's constants
  SeqBackwards,   // seq not above the last accepted one
  TimeBackwards,  // t below the last accepted one
  Stale,          // lock-step: t before the simulation time
  NotYet,         // lock-step: t after the simulation time
};

const char* verdictName(TargetVerdict v);

struct TargetHistory {
  bool any = false;
  int64_t last_seq = -1;
  double last_t = -std::numeric_limits<double>::infinity();
};

// `session_restart_allowed`: the watchdog has declared the sender lost, so a
// restarted controller (seq and t from 0 again) is accepted as a new session.
TargetVerdict validateTargets(const joint_targets_t& msg, const SimModel& model,
                              const TargetHistory& history, bool session_restart_allowed);

// Lock-step only: the target must be for the current simulation time.
TargetVerdict checkLockstepTime(const joint_targets_t& msg, double sim_time);

}  // namespace hexapod::sim
