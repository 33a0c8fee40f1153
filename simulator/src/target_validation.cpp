#include "hexapod/sim/target_validation.hpp"

#include <cmath>

namespace hexapod::sim {

const char* verdictName(TargetVerdict v) {
  switch (v) {
    case TargetVerdict::Accept: return "accept";
    case TargetVerdict::NonFinite: return "non-finite";
    case TargetVerdict::OutOfLimits: return "out of joint limits";
    case TargetVerdict::UnknownGait: return "unknown gait";
    case TargetVerdict::SeqBackwards: return "seq backwards";
    case TargetVerdict::TimeBackwards: return "t backwards";
    case TargetVerdict::Stale: return "stale";
    case TargetVerdict::NotYet: return "ahead of the simulation";
  }
  return "?";
}

TargetVerdict validateTargets(const joint_targets_t& m, const SimModel& model, const TargetHistory& h,
                              bool session_restart_allowed) {
  // The field checks are the ones every subscriber shares (common/message_checks).
  switch (checkJointTargets(m, model.config.robot)) {
    case Verdict::Ok: break;
    case Verdict::OutOfLimits: return TargetVerdict::OutOfLimits;
    case Verdict::UnknownGait: return TargetVerdict::UnknownGait;
    default: return TargetVerdict::NonFinite;
  }
  if (h.any && !session_restart_allowed) {
    if (m.seq <= h.last_seq) return TargetVerdict::SeqBackwards;
    if (m.t < h.last_t) return TargetVerdict::TimeBackwards;
  }
  return TargetVerdict::Accept;
}

TargetVerdict checkLockstepTime(const joint_targets_t& m, double sim_time) {
  if (m.t < sim_time - 1e-9) return TargetVerdict::Stale;
  if (m.t > sim_time + 1e-9) return TargetVerdict::NotYet;
  return TargetVerdict::Accept;
}

}  // namespace hexapod::sim
