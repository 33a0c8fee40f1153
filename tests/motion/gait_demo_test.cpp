#include "hexapod/motion/gait_demo.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

FootPathParams pathFor(Gait gait, StanceProfile profile, double depth_b2 = 0.0) {
  FootPathParams p = FootPathParams::fromConfig(defaultConfig(), gait);
  p.profile = profile;
  p.stance_depth_b2_m = depth_b2;
  return p;
}

// The ground's surface relative to the hip: the stance line raised by the
// expected penetration (surface_offset_m, constant-speed path only).
double surfaceZ(const FootPathParams& path) {
  return -path.stand_height_m +
         (path.profile == StanceProfile::ConstantSpeed ? path.surface_offset_m : 0.0);
}

// Fraction of the cycle where the foot is on or below the ground's surface and
// moving backward, measured on a fine grid.
double measuredStanceFraction(const FootPathParams& path) {
  constexpr int kSamples = 200000;
  int stance = 0;
  for (int k = 0; k < kSamples; ++k) {
    const double phase = kTwoPi * (k + 0.5) / kSamples;
    const FootPoint a = footPosition(path, phase - 1e-7), b = footPosition(path, phase + 1e-7);
    const FootPoint f = footPosition(path, phase);
    if (f.z <= surfaceZ(path) + 1e-12 && b.x < a.x) ++stance;
  }
  return static_cast<double>(stance) / kSamples;
}

TEST(GaitDemo, StanceFractionEqualsTheConfiguredDutyFactor) {
  for (Gait gait : kWalkingGaits) {
    for (StanceProfile profile : {StanceProfile::ConstantSpeed, StanceProfile::Ellipse}) {
      for (double depth : {0.0, 0.01}) {
        const FootPathParams path = pathFor(gait, profile, depth);
        EXPECT_NEAR(measuredStanceFraction(path), path.duty_factor, 1e-4)
            << gaitName(gait) << " profile " << static_cast<int>(profile) << " B' " << depth;
      }
    }
  }
}

TEST(GaitDemo, StanceFractionOfTheControlRateSamplesEqualsTheDutyFactor) {
  const Config& config = defaultConfig();
  for (Gait gait : kWalkingGaits) {
    const FootPathParams path = FootPathParams::fromConfig(config, gait);
    const LegDemonstration demo = sampleDemonstration(path, LegGeometry::fromConfig(config.robot),
                                                      config.gait.period_s, config.controller.rate_hz);
    const Eigen::Index n = demo.foot_z.size();
    int on_ground = 0;
    for (Eigen::Index k = 0; k < n; ++k) on_ground += demo.foot_z[k] <= surfaceZ(path) + 1e-12;
    // Touchdown (phase 0) is a stance sample; lift-off (2 pi beta) is the first swing one.
    EXPECT_NEAR(static_cast<double>(on_ground) / n, path.duty_factor, 1.0 / n + 1e-12) << gaitName(gait);
  }
}

TEST(GaitDemo, PhaseZeroIsTouchdownAtTheFrontAndLiftOffIsAtTheBack) {
  for (Gait gait : kWalkingGaits) {
    for (StanceProfile profile : {StanceProfile::ConstantSpeed, StanceProfile::Ellipse}) {
      const FootPathParams path = pathFor(gait, profile);
      const FootPoint touchdown = footPosition(path, 0.0);
      const FootPoint liftoff = footPosition(path, kTwoPi * path.duty_factor);
      EXPECT_NEAR(touchdown.x, path.stride_a_m, 1e-12);
      EXPECT_NEAR(liftoff.x, -path.stride_a_m, 1e-12);
      // The foot meets the surface at touchdown and leaves it at lift-off.
      EXPECT_NEAR(touchdown.z, surfaceZ(path), 1e-12);
      EXPECT_NEAR(liftoff.z, surfaceZ(path), 1e-9);
      // The highest point of the swing is B above the stance line.
      double top = -1e9;
      for (int k = 0; k < 10000; ++k) top = std::max(top, footPosition(path, kTwoPi * k / 10000.0).z);
      EXPECT_NEAR(top + path.stand_height_m, path.swing_height_b_m, 1e-6);
    }
  }
}

TEST(GaitDemo, ConstantSpeedProfileMovesTheFootAtOneGroundSpeedThroughoutStance) {
  for (Gait gait : kWalkingGaits) {
    const FootPathParams path = pathFor(gait, StanceProfile::ConstantSpeed);
    const double expected = -2.0 * path.stride_a_m / (kTwoPi * path.duty_factor);  // m per rad
    const double h = 1e-6;
    for (int k = 1; k < 100; ++k) {
      const double phase = kTwoPi * path.duty_factor * k / 100.0;
      const double speed = (footPosition(path, phase + h).x - footPosition(path, phase - h).x) / (2 * h);
      EXPECT_NEAR(speed, expected, 1e-6 * std::abs(expected)) << gaitName(gait) << " phase " << phase;
    }
    // The ellipse's stance speed varies as sin: it is the reason for this profile.
    const FootPathParams ellipse = pathFor(gait, StanceProfile::Ellipse);
    const double early = (footPosition(ellipse, 0.1 + h).x - footPosition(ellipse, 0.1 - h).x) / (2 * h);
    EXPECT_LT(std::abs(early), 0.5 * std::abs(expected));
  }
}

TEST(GaitDemo, ConstantSpeedPathHasNoVelocityOrAccelerationJumpAtLiftOffAndTouchdown) {
  for (Gait gait : kWalkingGaits) {
    const FootPathParams path = pathFor(gait, StanceProfile::ConstantSpeed);
    for (double joint_phase : {0.0, kTwoPi * path.duty_factor}) {
      const double h = 1e-4;
      auto velocity = [&](double p, double side) {
        // One-sided difference on `side` of the junction.
        const FootPoint a = footPosition(path, p + side * h), b = footPosition(path, p + side * 2 * h);
        return std::array<double, 2>{(b.x - a.x) / (side * h), (b.z - a.z) / (side * h)};
      };
      const auto before = velocity(joint_phase, -1.0), after = velocity(joint_phase, +1.0);
      EXPECT_NEAR(before[0], after[0], 1e-3) << gaitName(gait);
      EXPECT_NEAR(before[1], after[1], 1e-3) << gaitName(gait);
    }
  }
}

TEST(GaitDemo, PeriodicDifferencesMatchTheAnalyticJointVelocityIncludingAcrossTheWrap) {
  const Config& config = defaultConfig();
  const FootPathParams path = FootPathParams::fromConfig(config, Gait::Tripod);
  const LegGeometry leg = LegGeometry::fromConfig(config.robot);
  const LegDemonstration demo = sampleDemonstration(path, leg, config.gait.period_s, 1000.0);
  const double rate = kTwoPi / config.gait.period_s;  // rad of phase per second
  for (Eigen::Index k : {Eigen::Index{0}, Eigen::Index{1}, demo.hip.q.size() / 3, demo.hip.q.size() - 1}) {
    const double p = demo.hip.phase[k], h = 1e-6;
    const double analytic = (legAnglesAt(path, leg, p + h).hip - legAnglesAt(path, leg, p - h).hip) / (2 * h) * rate;
    EXPECT_NEAR(demo.hip.qd[k], analytic, 1e-3 * std::max(1.0, std::abs(analytic))) << "sample " << k;
  }
}

TEST(GaitDemo, PhaseWrappingHelpers) {
  EXPECT_DOUBLE_EQ(wrapPhase(-0.5), kTwoPi - 0.5);
  EXPECT_DOUBLE_EQ(wrapPhase(kTwoPi + 0.25), 0.25);
  EXPECT_LT(wrapPhase(std::nextafter(kTwoPi, 0.0)), kTwoPi);
  EXPECT_NEAR(wrappedDifference(0.1, kTwoPi - 0.1), 0.2, 1e-12);
  EXPECT_NEAR(wrappedDifference(kTwoPi - 0.1, 0.1), -0.2, 1e-12);
}

TEST(GaitDemo, APathOutOfReachIsAnErrorNotANaN) {
  FootPathParams path = FootPathParams::fromConfig(defaultConfig(), Gait::Tripod);
  path.stride_a_m = 0.5;  // far beyond the 0.3 m leg
  EXPECT_THROW(legAnglesAt(path, LegGeometry::fromConfig(defaultConfig().robot), 0.0), std::runtime_error);
}

}  // namespace
}  // namespace hexapod::motion::test
