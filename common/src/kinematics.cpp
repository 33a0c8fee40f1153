#include "hexapod/kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace hexapod {

FootPoint kneePosition(const LegGeometry& leg, double hip) {
  return {leg.thigh_m * std::sin(hip), -leg.thigh_m * std::cos(hip)};
}

FootPoint forwardKinematics(const LegGeometry& leg, const LegAngles& q) {
  const FootPoint knee = kneePosition(leg, q.hip);
  const double shank_angle = q.hip + q.knee;
  return {knee.x + leg.shank_m * std::sin(shank_angle),
          knee.z - leg.shank_m * std::cos(shank_angle)};
}

IkStatus inverseKinematics(const LegGeometry& leg, const FootPoint& foot, LegAngles& q) {
  const double l1 = leg.thigh_m, l2 = leg.shank_m;
  // Work in (forward, down) coordinates, where the angles are measured from "down".
  const double fwd = foot.x, down = -foot.z;
  const double d2 = fwd * fwd + down * down;
  const double d = std::sqrt(d2);
  constexpr double kSlack = 1e-12;
  if (d > l1 + l2 + kSlack) return IkStatus::OutOfReach;
  if (d < std::abs(l1 - l2) - kSlack || d < 1e-9) return IkStatus::TooClose;
  // Law of cosines; the clamp only absorbs rounding at the workspace edges.
  const double cos_knee = std::clamp((d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0);
  const double knee = -std::acos(cos_knee);  // knee-forward branch
  const double hip =
      std::atan2(fwd, down) - std::atan2(l2 * std::sin(knee), l1 + l2 * std::cos(knee));
  q.hip = hip;
  q.knee = knee;
  return IkStatus::Ok;
}

LegJacobian legJacobian(const LegGeometry& leg, const LegAngles& q) {
  const double s1 = std::sin(q.hip), c1 = std::cos(q.hip);
  const double s12 = std::sin(q.hip + q.knee), c12 = std::cos(q.hip + q.knee);
  return {leg.thigh_m * c1 + leg.shank_m * c12, leg.shank_m * c12,
          leg.thigh_m * s1 + leg.shank_m * s12, leg.shank_m * s12};
}

LegAngles standingPose(const RobotParams& robot) {
  LegAngles q;
  const IkStatus status =
      inverseKinematics(LegGeometry::fromConfig(robot), {0.0, -robot.stand_height_m}, q);
  if (status != IkStatus::Ok) throw ConfigError("robot.stand_height_m: the standing foot is out of the leg's reach");
  return q;
}

}  // namespace hexapod
