// Planar two-link leg kinematics in the leg's sagittal plane.
//
// Coordinates are relative to the hip: x forward, z up. A joint angle of zero
// points the link straight down; a positive angle swings the foot forward
// (the hinge axis is -y, the robot's right). The knee angle is measured from
// the thigh's direction. We use the knee-forward branch, knee <= 0: the knee
// sits ahead of the hip-foot line, as in a human leg, so that the shank
// trails during stance. The thesis's Eq 4.3-4.6 is garbled (its gamma does not
// depend on the foot position); this is the law-of-cosines solution.
#pragma once

#include "hexapod/config.hpp"

namespace hexapod {

struct LegGeometry {
  double thigh_m = 0;
  double shank_m = 0;
  static LegGeometry fromConfig(const RobotParams& robot) {
    return {robot.thigh.length_m, robot.shank.length_m};
  }
};

struct LegAngles {
  double hip = 0;   // rad
  double knee = 0;  // rad
};

struct FootPoint {
  double x = 0;  // m, forward of the hip
  double z = 0;  // m, above the hip (negative below)
};

FootPoint forwardKinematics(const LegGeometry& leg, const LegAngles& q);

// The knee position, for drawing and for the simulator's link frames.
FootPoint kneePosition(const LegGeometry& leg, double hip);

enum class IkStatus { Ok, OutOfReach, TooClose };

// Fills `q` only on success; an unreachable target never produces NaN.
IkStatus inverseKinematics(const LegGeometry& leg, const FootPoint& foot, LegAngles& q);

// d(foot)/d(q): columns are hip and knee, rows are x and z.
struct LegJacobian {
  double dx_dhip, dx_dknee, dz_dhip, dz_dknee;
};
LegJacobian legJacobian(const LegGeometry& leg, const LegAngles& q);

// The standing pose: the foot straight below the hip at stand_height_m.
LegAngles standingPose(const RobotParams& robot);

}  // namespace hexapod
