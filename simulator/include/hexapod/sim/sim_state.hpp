// The simulator's state as the physics knows it, with no LCM in it: the
// simulator node copies it into robot_state_t (HEXAPOD_STATE), adding the
// wall-clock stamp and the message counter. Same fields, units and frames as
// that message (lcmtypes/robot_state_t.lcm): world frame x forward, y left,
// z up; joints indexed as in joint_targets_t.
#pragma once

#include "hexapod/config.hpp"

namespace hexapod::sim {

struct SimState {
  double t = 0;                        // s, simulation time
  double body_pos[3] = {};             // m, body centre of mass
  double body_quat[4] = {1, 0, 0, 0};  // w, x, y, z, body to world
  double body_vel[3] = {};             // m/s
  double body_omega[3] = {};           // rad/s, world
  double q[kNumJoints] = {};           // rad
  double qd[kNumJoints] = {};          // rad/s
  double tau[kNumJoints] = {};         // N m, applied (after the torque limit)
  double foot_pos[kNumLegs][3] = {};   // m, foot tips
  double grf[kNumLegs][3] = {};        // N, ground force on each foot
  bool contact[kNumLegs] = {};         // touchdown to lift-off: in the ground, its tangential spring anchored
};

}  // namespace hexapod::sim
