#include "hexapod/motion/gait_demo.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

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

// Walking backward is the forward path mirrored about the hip's vertical and
// moved forward by gait.foot_path.backward.stance_shift_m, the foot moving
// forward in stance, from shift - A at touchdown to shift + A at lift-off, at
// the forward ground speed. Its lift is the forward one's but for the
// backward walk's own surface offset and lift ramp (gait.foot_path.backward):
// with those set to the forward values, the heights are the forward ones at
// every phase (the same touchdown, lift-off and duty factor).
TEST(GaitDemo, TheBackwardPathIsTheForwardOneMirroredSoTheFootMovesForwardInStance) {
  Config same_lift = defaultConfig();
  FootPathShapeParams& shape = same_lift.gait.foot_path;
  shape.backward.surface_offset_fraction = shape.surface_offset_fraction;
  shape.backward.lift_ramp_cycle_fraction = shape.lift_ramp_cycle_fraction;
  const double shift = shape.backward.stance_shift_m;
  ASSERT_GT(shift, 0.0);
  for (Gait gait : kWalkingGaits) {
    const FootPathParams forward = FootPathParams::fromConfig(same_lift, gait);
    const FootPathParams backward = FootPathParams::fromConfig(same_lift, gait, WalkDirection::Backward);
    EXPECT_EQ(backward.direction, WalkDirection::Backward);
    for (int k = 0; k < 1000; ++k) {
      const double phase = kTwoPi * k / 1000.0;
      const FootPoint f = footPosition(forward, phase), b = footPosition(backward, phase);
      EXPECT_EQ(b.x, shift - f.x) << phase;
      EXPECT_EQ(b.z, f.z) << phase;
    }
    EXPECT_NEAR(footPosition(backward, 0.0).x, shift - backward.stride_a_m, 1e-12);
    EXPECT_NEAR(footPosition(backward, kTwoPi * backward.duty_factor).x, shift + backward.stride_a_m, 1e-12);
    // The shipped backward lift: its own surface offset and lift ramp.
    const FootPathParams shipped = FootPathParams::fromConfig(defaultConfig(), gait, WalkDirection::Backward);
    const FootPathShapeParams& s = defaultConfig().gait.foot_path;
    EXPECT_DOUBLE_EQ(shipped.surface_offset_m,
                     forward.surface_offset_m * s.backward.surface_offset_fraction / s.surface_offset_fraction);
    EXPECT_DOUBLE_EQ(shipped.lift_ramp_rad, kTwoPi * s.backward.lift_ramp_cycle_fraction);
    const double mid = kPi * backward.duty_factor;  // mid-stance
    const double speed = (footPosition(backward, mid + 1e-6).x - footPosition(backward, mid - 1e-6).x) / 2e-6;
    EXPECT_NEAR(speed, 2.0 * backward.stride_a_m / (kTwoPi * backward.duty_factor), 1e-6) << gaitName(gait);
    // The joints differ (the knee-forward leg is not symmetric front to back),
    // and stay inside the limits (training checks that, refusing otherwise).
    const LegGeometry leg = LegGeometry::fromConfig(defaultConfig().robot);
    EXPECT_NE(legAnglesAt(forward, leg, 0.3).hip, legAnglesAt(backward, leg, 0.3).hip);
  }
}

// The backward stance's shift gives way where the mirrored path would pass
// a joint limit (a higher lift or longer stride than the shipped one), so
// that a config that walks forward is never refused for its backward set.
TEST(GaitDemo, TheBackwardShiftGivesWayWhereTheMirroredPathWouldPassTheHipLimit) {
  const double configured = defaultConfig().gait.foot_path.backward.stance_shift_m;
  const LegGeometry leg = LegGeometry::fromConfig(defaultConfig().robot);
  auto hipSpan = [&](const FootPathParams& path) {
    double hi = -1e9;
    for (int k = 0; k < 400; ++k) hi = std::max(hi, legAnglesAt(path, leg, kTwoPi * k / 400.0).hip);
    return hi;
  };
  for (Gait gait : kWalkingGaits) {
    EXPECT_EQ(FootPathParams::fromConfig(defaultConfig(), gait, WalkDirection::Backward).backward_shift_m, configured);
  }
  Config high = defaultConfig();
  high.gait.swing_height_b_m = 0.06;
  high.robot.hip_max_rad = 1.2;  // a narrower hip than the shipped one, where the configured shift would not fit
  const FootPathParams fitted = FootPathParams::fromConfig(high, Gait::Tripod, WalkDirection::Backward);
  EXPECT_GT(fitted.backward_shift_m, 0.0);
  EXPECT_LT(fitted.backward_shift_m, configured);
  EXPECT_LE(hipSpan(fitted), high.robot.hip_max_rad);
  FootPathParams unfitted = fitted;  // the configured shift would pass the limit: the case the fit is for
  unfitted.backward_shift_m = configured;
  EXPECT_GT(hipSpan(unfitted), high.robot.hip_max_rad);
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
  // 4000 samples a cycle: a central difference is second order in the
  // spacing, and the shipped 0.11-cycle touchdown ramp bends the path more
  // sharply than the 0.15 one that 1000 samples sufficed for.
  const LegDemonstration demo = sampleDemonstration(path, leg, config.gait.period_s, 4000.0);
  const double rate = kTwoPi / config.gait.period_s;  // rad of phase per second
  for (Eigen::Index k : {Eigen::Index{0}, Eigen::Index{1}, demo.hip.q.size() / 3, demo.hip.q.size() - 1}) {
    const double p = demo.hip.phase[k], h = 1e-6;
    const double analytic = (legAnglesAt(path, leg, p + h).hip - legAnglesAt(path, leg, p - h).hip) / (2 * h) * rate;
    EXPECT_NEAR(demo.hip.qd[k], analytic, 1e-3 * std::max(1.0, std::abs(analytic))) << "sample " << k;
  }
}

// Every quantity of the path comes from the config by the formula in
// gait_demo.hpp; at the shipped config they are the values the walk was tuned
// at (docs/tuning.md), so the shipped walk did not change when they became
// config fields.
TEST(GaitDemo, FootPathParametersFollowTheConfigByTheStatedFormulas) {
  const Config& config = defaultConfig();
  const FootPathShapeParams& shape = config.gait.foot_path;
  const RobotParams& r = config.robot;
  const double mass_kg = totalMassKg(r);
  EXPECT_EQ(mass_kg, 8.0);  // Table 2.1
  for (Gait gait : kWalkingGaits) {
    const int g = static_cast<int>(gait);
    const double beta = config.gait.duty_factor[g];
    const FootPathParams p = FootPathParams::fromConfig(config, gait);
    const double static_sinkage_m = mass_kg * config.simulator.gravity_m_per_s2 / (6.0 * beta * config.ground.ky_n_per_m);
    EXPECT_DOUBLE_EQ(p.surface_offset_m, shape.surface_offset_fraction * static_sinkage_m) << gaitName(gait);
    EXPECT_DOUBLE_EQ(p.swing_height_b_m,
                     config.gait.swing_height_b_m * std::min(1.0, (1.0 - beta) / shape.full_lift_swing_fraction));
    EXPECT_DOUBLE_EQ(p.landing_m_per_rad, shape.landing_speed_m_per_s * config.gait.period_s / kTwoPi);
    EXPECT_DOUBLE_EQ(p.lift_ramp_rad, kTwoPi * shape.lift_ramp_cycle_fraction);
    EXPECT_DOUBLE_EQ(p.touchdown_ramp_rad, kTwoPi * shape.touchdown_ramp_cycle_fraction);
    EXPECT_DOUBLE_EQ(p.landing_dip_rad, kTwoPi * shape.early_stance_dip_cycle_fraction);
    EXPECT_EQ(p.lift_shape, shape.lift_shape_b);
    EXPECT_EQ(p.landing_dip_m, shape.early_stance_dip_m[g]);
  }
  // The values of the compile-time constants they replace, bit for bit.
  const FootPathParams wave = FootPathParams::fromConfig(config, Gait::Wave);
  const FootPathParams tripod = FootPathParams::fromConfig(config, Gait::Tripod);
  EXPECT_EQ(tripod.surface_offset_m, 0.6 * 8.0 * 9.81 / (6.0 * 0.5 * 3910.0));
  EXPECT_EQ(tripod.landing_m_per_rad, 0.1 / kTwoPi);
  EXPECT_EQ(tripod.lift_ramp_rad, kTwoPi * 0.2);
  EXPECT_EQ(tripod.touchdown_ramp_rad, kTwoPi * 0.11);  // docs/tuning.md, 2026-12-24
  EXPECT_EQ(tripod.lift_shape, 8);
  EXPECT_EQ(tripod.swing_height_b_m, 0.05);
  EXPECT_EQ(tripod.landing_dip_m, 0.0);
  EXPECT_EQ(FootPathParams::fromConfig(config, Gait::Ripple).landing_dip_m, 0.0);
  EXPECT_EQ(wave.landing_dip_m, 0.0018);
  EXPECT_EQ(wave.landing_dip_rad, kTwoPi * 0.2);
  EXPECT_EQ(wave.swing_height_b_m, 0.05 * std::min(1.0, (1.0 - config.gait.duty_factor[2]) / 0.25));
}

// Below gait.foot_path.ramp_floor_period_s the lift and touchdown ramps last
// as many seconds as at the floor period; at and above it they are their
// cycle fractions. The swing's height and the landing speed do not move.
TEST(GaitDemo, BelowTheRampFloorPeriodTheRampsKeepTheirDurationsInSeconds) {
  const FootPathShapeParams& shape = defaultConfig().gait.foot_path;
  const double floor_s = shape.ramp_floor_period_s;
  ASSERT_GT(floor_s, 0.0);
  auto seconds = [](double rad, double period_s) { return rad / kTwoPi * period_s; };
  for (const double period_s : {0.3, 0.7, 0.95}) {
    Config fast = defaultConfig();
    fast.gait.period_s = period_s;
    ASSERT_LT(period_s, floor_s);
    for (Gait gait : kWalkingGaits) {
      const FootPathParams p = FootPathParams::fromConfig(fast, gait);
      EXPECT_NEAR(seconds(p.touchdown_ramp_rad, period_s), shape.touchdown_ramp_cycle_fraction * floor_s, 1e-15);
      EXPECT_NEAR(seconds(p.lift_ramp_rad, period_s), shape.lift_ramp_cycle_fraction * floor_s, 1e-15);
      const FootPathParams back = FootPathParams::fromConfig(fast, gait, WalkDirection::Backward);
      EXPECT_NEAR(seconds(back.lift_ramp_rad, period_s), shape.backward.lift_ramp_cycle_fraction * floor_s, 1e-15);
      EXPECT_EQ(p.swing_height_b_m, FootPathParams::fromConfig(defaultConfig(), gait).swing_height_b_m);
    }
  }
  for (const double period_s : {floor_s, 1.5, 5.0}) {
    Config slow = defaultConfig();
    slow.gait.period_s = period_s;
    const FootPathParams p = FootPathParams::fromConfig(slow, Gait::Tripod);
    EXPECT_EQ(p.touchdown_ramp_rad, kTwoPi * shape.touchdown_ramp_cycle_fraction);
    EXPECT_EQ(p.lift_ramp_rad, kTwoPi * shape.lift_ramp_cycle_fraction);
  }
  // 0 turns the floor off: the fractions at every period.
  Config off = defaultConfig();
  off.gait.period_s = 0.7;
  off.gait.foot_path.ramp_floor_period_s = 0.0;
  EXPECT_EQ(FootPathParams::fromConfig(off, Gait::Tripod).touchdown_ramp_rad,
            kTwoPi * shape.touchdown_ramp_cycle_fraction);
}

// The ground and the mass move the lift timing: half the Ky, twice the sinkage.
TEST(GaitDemo, TheSurfaceOffsetFollowsTheGroundStiffnessAndTheMass) {
  const double shipped = FootPathParams::fromConfig(defaultConfig(), Gait::Tripod).surface_offset_m;
  Config soft = defaultConfig();
  soft.ground.ky_n_per_m *= 0.5;
  EXPECT_NEAR(FootPathParams::fromConfig(soft, Gait::Tripod).surface_offset_m, 2.0 * shipped, 1e-15);
  Config heavy = defaultConfig();
  heavy.robot.body.mass_kg += 2.0;  // 8 -> 10 kg in all
  EXPECT_NEAR(FootPathParams::fromConfig(heavy, Gait::Tripod).surface_offset_m, 1.25 * shipped, 1e-15);
  // And the foot then meets the moved surface at touchdown.
  const FootPathParams path = FootPathParams::fromConfig(soft, Gait::Tripod);
  EXPECT_NEAR(footPosition(path, 0.0).z, surfaceZ(path), 1e-12);
}

// The landing speed is in m/s at the trained period: the foot goes through the
// surface at that speed whatever the period.
TEST(GaitDemo, TheFootLandsAtTheConfiguredSpeedInMetresPerSecondAtAnyPeriod) {
  for (double period_s : {0.5, 1.0, 2.0}) {
    for (double landing : {0.05, 0.1}) {
      Config config = defaultConfig();
      config.gait.period_s = period_s;
      config.gait.foot_path.landing_speed_m_per_s = landing;
      const FootPathParams path = FootPathParams::fromConfig(config, Gait::Tripod);
      const double h = 1e-7;
      const double dz_per_rad = (footPosition(path, h).z - footPosition(path, -h).z) / (2 * h);
      const double dz_per_s = dz_per_rad * kTwoPi / period_s;
      EXPECT_NEAR(dz_per_s, -landing, 1e-6) << "period " << period_s;
    }
  }
}

// The early-stance dip is the config's, per gait: the foot sits exactly that
// far below the stance line at the middle of the dip (B' = 0, and the landing
// has come to rest on the stance line before then).
TEST(GaitDemo, TheEarlyStanceDipIsTheConfiguredDepthForEachGait) {
  for (double dip_m : {0.0, 0.0018, 0.003}) {
    for (Gait gait : kWalkingGaits) {
      Config config = defaultConfig();
      config.gait.foot_path.early_stance_dip_m[static_cast<int>(gait)] = dip_m;
      const FootPathParams path = FootPathParams::fromConfig(config, gait);
      const double mid = 0.5 * path.landing_dip_rad;
      const double sink_rad = 2.0 * std::min(path.surface_offset_m, 0.5 * path.swing_height_b_m) / path.landing_m_per_rad;
      ASSERT_LT(sink_rad, mid) << gaitName(gait);
      EXPECT_NEAR(footPosition(path, mid).z, -path.stand_height_m - dip_m, 1e-12) << gaitName(gait) << " " << dip_m;
    }
  }
}

TEST(GaitDemo, ALandingTooSlowToEndInTheStanceIsRefusedNamingTheField) {
  Config config = defaultConfig();
  config.gait.foot_path.landing_speed_m_per_s = 0.001;
  try {
    FootPathParams::fromConfig(config, Gait::Tripod);
    ADD_FAILURE() << "a 1 mm/s landing was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("gait.foot_path.landing_speed_m_per_s"), std::string::npos) << e.what();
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
