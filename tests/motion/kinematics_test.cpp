// Leg kinematics as the motion core uses them (common/kinematics.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "hexapod/kinematics.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

TEST(MotionKinematics, IkThenFkReturnsTheTargetOverTheWholeReachableWorkspace) {
  const LegGeometry leg = LegGeometry::fromConfig(defaultConfig().robot);
  const double reach = leg.thigh_m + leg.shank_m;
  const double inner = std::abs(leg.thigh_m - leg.shank_m);
  double worst = 0;
  int points = 0;
  // Polar grid over the annulus, including both edges (the outer one exactly).
  for (int r = 0; r <= 200; ++r) {
    const double d = std::max(inner, 1e-4) + (reach - std::max(inner, 1e-4)) * r / 200.0;
    for (int a = 0; a < 360; ++a) {
      const double angle = -kPi + kTwoPi * a / 360.0;
      const FootPoint target{d * std::sin(angle), -d * std::cos(angle)};
      LegAngles q;
      ASSERT_EQ(inverseKinematics(leg, target, q), IkStatus::Ok) << "d=" << d << " angle=" << angle;
      EXPECT_LE(q.knee, 0.0);  // the documented knee-forward branch
      const FootPoint back = forwardKinematics(leg, q);
      worst = std::max(worst, std::hypot(back.x - target.x, back.z - target.z));
      ++points;
    }
  }
  EXPECT_LT(worst, 1e-9) << "over " << points << " points";
}

TEST(MotionKinematics, UnreachableTargetsAreRefusedWithoutTouchingTheAngles) {
  const LegGeometry leg = LegGeometry::fromConfig(defaultConfig().robot);
  const double reach = leg.thigh_m + leg.shank_m;
  for (const FootPoint target : {FootPoint{0.0, -reach - 1e-6}, FootPoint{reach, reach}, FootPoint{0.0, 0.0}}) {
    LegAngles q{0.123, -0.456};
    EXPECT_NE(inverseKinematics(leg, target, q), IkStatus::Ok);
    EXPECT_EQ(q.hip, 0.123);
    EXPECT_EQ(q.knee, -0.456);
  }
}

TEST(MotionKinematics, StandingPosePutsTheFootStraightBelowTheHip) {
  const Config& config = defaultConfig();
  const FootPoint foot = forwardKinematics(LegGeometry::fromConfig(config.robot), standingPose(config.robot));
  EXPECT_NEAR(foot.x, 0.0, 1e-12);
  EXPECT_NEAR(foot.z, -config.robot.stand_height_m, 1e-12);
}

}  // namespace
}  // namespace hexapod::motion::test
