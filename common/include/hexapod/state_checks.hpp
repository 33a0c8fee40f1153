// The field checks that every reader of a state or of joint targets applies,
// on any type with the messages' field names: robot_state_t and
// joint_targets_t in the nodes (message_checks.cpp), the simulator's SimState
// and the controller's JointTargets in an in-process rollout (rollout.cpp).
// No LCM here.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "hexapod/config.hpp"

namespace hexapod {

template <std::size_t N>
bool allFinite(const double (&values)[N]) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}
template <std::size_t N, std::size_t M>
bool allFinite(const double (&values)[N][M]) {
  for (const auto& row : values) {
    if (!allFinite(row)) return false;
  }
  return true;
}
template <std::size_t N>
bool allFinite(const std::array<double, N>& values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// t and every physical field finite (the contact flags are not numbers).
template <typename State>
bool stateIsFinite(const State& s) {
  return std::isfinite(s.t) && allFinite(s.body_pos) && allFinite(s.body_quat) && allFinite(s.body_vel) &&
         allFinite(s.body_omega) && allFinite(s.q) && allFinite(s.qd) && allFinite(s.tau) &&
         allFinite(s.foot_pos) && allFinite(s.grf);
}

// Each leg's hip and knee targets within the joint limits (q indexed as
// joint_targets_t: hipIndex, kneeIndex).
template <typename JointValues>
bool jointTargetsWithinLimits(const JointValues& q, const RobotParams& robot) {
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double hip = q[hipIndex(leg)], knee = q[kneeIndex(leg)];
    if (hip < robot.hip_min_rad || hip > robot.hip_max_rad || knee < robot.knee_min_rad ||
        knee > robot.knee_max_rad) {
      return false;
    }
  }
  return true;
}

}  // namespace hexapod
