// Skid-steering (steering.hpp, docs/steering.md): the heading's unwrapping,
// the reference's motion, the differential's bounds, and the controller's
// per-leg strides. The walking figures (turn rates tracked, a 90 degree turn,
// a square, backwards) are tests/python/test_steering.py's, on the simulator.
#include "hexapod/motion/steering.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>

#include "hexapod/motion/gait_schedule.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

std::array<double, 4> yawQuat(double yaw) { return {std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)}; }

SteeringParams params() {
  SteeringParams p;
  p.heading_gain_per_rad = 4.0;
  p.max_differential = 0.8;
  p.max_turn_rate_rad_s = 0.1;
  return p;
}

TEST(Steering, YawAndWrapAreThoseOfTheQuaternionAndTheCircle) {
  for (double yaw : {-3.1, -1.0, 0.0, 0.5, 3.1}) EXPECT_NEAR(yawOf(yawQuat(yaw)), yaw, 1e-12);
  EXPECT_NEAR(wrapToPi(3 * kPi / 2), -kPi / 2, 1e-12);
  EXPECT_NEAR(wrapToPi(-3 * kPi / 2), kPi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(wrapToPi(kPi), kPi);   // (-pi, pi]
  EXPECT_DOUBLE_EQ(wrapToPi(-kPi), kPi);
}

TEST(Steering, OffChangesNothingAndSensesNothing) {
  SteeringState s;
  stepSteering(params(), 0.01, true, yawQuat(1.0), s);
  EXPECT_EQ(s.mode, SteeringMode::Off);
  EXPECT_FALSE(s.heading_known);
  EXPECT_EQ(s.differential, 0.0);
}

// The measured heading is unwrapped across the +-pi seam, so a robot that
// turns through it keeps a continuous heading and a small error.
TEST(Steering, TheHeadingIsUnwrappedAcrossThePiSeam) {
  SteeringState s;
  ASSERT_TRUE(commandTurnRate(0.0, s));
  double yaw = 3.0;
  for (int k = 0; k < 100; ++k, yaw += 0.01) stepSteering(params(), 0.01, true, yawQuat(yaw), s);
  EXPECT_NEAR(s.heading_rad, yaw - 0.01, 1e-9);  // past pi, not wrapped to -pi
  EXPECT_GT(s.heading_rad, kPi);
}

// A heading the robot does not follow: the differential saturates at its
// bound (and within the headroom the stride leaves), and the reference does
// not run away from the heading (no wind-up).
TEST(Steering, TheDifferentialSaturatesAndTheReferenceDoesNotWindUp) {
  SteeringState s;
  ASSERT_TRUE(commandTurnRate(0.5, s));
  for (int k = 0; k < 1000; ++k) stepSteering(params(), 0.01, true, yawQuat(0.0), s);
  EXPECT_DOUBLE_EQ(s.differential, 0.8);
  EXPECT_NEAR(s.reference_rad - s.heading_rad, 0.8 / 4.0, 1e-12);
  ASSERT_TRUE(commandTurnRate(-0.5, s));
  for (int k = 0; k < 100; ++k) stepSteering(params(), 0.01, true, yawQuat(0.0), s);
  EXPECT_DOUBLE_EQ(s.differential, -0.8) << "a wound-up reference would still turn left";
}

// A heading target is reached the short way round at max_turn_rate_rad_s,
// with no error once the heading follows the reference.
TEST(Steering, AHeadingTargetIsApproachedTheShortWayAtTheRateLimit) {
  SteeringState s;
  const double start = 3.0;
  ASSERT_TRUE(commandHeading(-3.0, s));  // 0.28 rad to the left of 3.0, across the seam
  double heading = start;
  for (int k = 0; k < 2000; ++k) {
    stepSteering(params(), 0.01, true, yawQuat(heading), s);
    heading += 0.01 * 0.2 * s.differential / 0.8 * 4.0;  // a robot that turns 1 rad/s per unit d
  }
  EXPECT_NEAR(wrapToPi(heading - (-3.0)), 0.0, 1e-3);
  EXPECT_GT(s.heading_rad, start) << "turned the long way round";
  EXPECT_FALSE(commandHeading(std::nan(""), s));
  EXPECT_FALSE(commandTurnRate(INFINITY, s));
}

// The controller: with steering the left and right hips swing by s -/+ d
// (shifted so that the outer side walks at most stride 1) around the centre;
// stopped, steering is off with no differential.
TEST(Steering, TheControllerScalesEachSidesStrideAndStopsCleanly) {
  LocomotionController steered(defaultConfig(), defaultLibrary());
  LocomotionController plain(defaultConfig(), defaultLibrary());
  SensedState sensed;
  sensed.valid = true;
  sensed.body_quat = yawQuat(0.0);
  steered.setSensedState(sensed);
  plain.setSensedState(sensed);
  JointTargets a, b;
  CpgOutput ca, cb;
  for (int k = 0; k < 300; ++k) {  // walking, amplitude ramped in
    steered.step(a, ca);
    plain.step(b, cb);
  }
  ASSERT_EQ(std::memcmp(a.q.data(), b.q.data(), sizeof a.q), 0);
  ASSERT_TRUE(steered.setHeading(1.0));  // far to the left: d saturates at 0.8
  double left_span = 0, right_span = 0, plain_span = 0;
  for (int k = 0; k < 400; ++k) {
    steered.step(a, ca);
    plain.step(b, cb);
    if (k >= 200) {
      const double centre = defaultLibrary().dmps(Gait::Tripod).hip.goal();
      left_span = std::max(left_span, std::fabs(a.q[2 * 1 + kHip] - centre));
      right_span = std::max(right_span, std::fabs(a.q[2 * 4 + kHip] - centre));
      plain_span = std::max(plain_span, std::fabs(b.q[2 * 1 + kHip] - centre));
    }
  }
  EXPECT_DOUBLE_EQ(steered.steering().differential, 0.8);
  // At stride scale 1 the outer side stays at 1 and the inner one takes the
  // whole difference 2 d: leg 2 (left middle) 1 - 1.6 = -0.6, leg 5 (right middle) 1.
  EXPECT_NEAR(left_span / plain_span, 0.6, 0.03);
  EXPECT_NEAR(right_span / plain_span, 1.0, 0.03);
  steered.stopSteering();
  EXPECT_EQ(steered.steering().mode, SteeringMode::Off);
  EXPECT_EQ(steered.steering().differential, 0.0);
}

// Stride -1 walks the gait's backward DMPs: each leg's targets follow the
// mirrored demonstration (the foot moving forward in stance) at its CPG
// phase, as stride 1 follows the forward one. The old rule (the forward DMPs
// with the hip's forcing reversed) is far from it: the test tells them apart.
TEST(Steering, StrideMinusOneFollowsTheMirroredDemonstration) {
  const Config& config = defaultConfig();
  for (Gait gait : {Gait::Tripod, Gait::Ripple}) {
    Config c = config;
    c.gait.initial_gait = gait;
    LocomotionController controller(c, defaultLibrary());
    controller.setStrideScale(-1.0);
    JointTargets out;
    CpgOutput cpg;
    for (int k = 0; k < 400; ++k) controller.step(out, cpg);  // ramped in and settled
    double worst = 0, worst_old_rule = 0;
    const double hip_goal = defaultLibrary().dmps(gait).hip.goal();
    for (int k = 0; k < 100; ++k) {
      controller.step(out, cpg);
      for (int leg = 0; leg < kNumLegs; ++leg) {
        for (int joint : {kHip, kKnee}) {
          const double phase = cpg.phase[leg];
          const double want = demonstratedJointAngle(c, gait, joint, phase, WalkDirection::Backward);
          worst = std::max(worst, std::fabs(out.q[2 * leg + joint] - want));
          // The old rule's steady target: the forward hip mirrored about its centre, the forward knee.
          const double fwd = demonstratedJointAngle(c, gait, joint, phase);
          const double old_rule = joint == kHip ? 2.0 * hip_goal - fwd : fwd;
          worst_old_rule = std::max(worst_old_rule, std::fabs(old_rule - want));
        }
      }
    }
    std::cout << "[ " << gaitName(gait) << " at stride -1: largest target error against the mirrored demonstration "
              << worst / kDeg << " deg (the old rule's targets are " << worst_old_rule / kDeg << " deg from it) ]\n";
    // The DMPs reproduce their demonstrations within 0.34 deg at worst
    // (RhythmicDmp.ReproductionOfEveryGaitAndJoint...; measured here 0.07-0.12).
    EXPECT_LT(worst, 0.5 * kDeg) << gaitName(gait);
    EXPECT_GT(worst_old_rule, 5.0 * worst) << gaitName(gait);
  }
}

// From stride 1 to -1 and back (slewed at 1 / gait.transition_s per s): the
// targets never jump, each leg passing from the forward to the backward DMPs
// through the standing pose (its forcing s+ f_forward + s- f_backward is 0 at
// s = 0). The largest per-tick step stays within that of steady walking, as
// the gait transitions' do (docs/motion.md: bound 1.25x).
TEST(Steering, ReversingTheStrideBlendsTheDmpSetsWithoutATargetJump) {
  for (Gait gait : {Gait::Tripod, Gait::Ripple}) {
    Config c = defaultConfig();
    c.gait.initial_gait = gait;
    LocomotionController controller(c, defaultLibrary());
    JointTargets out, last;
    CpgOutput cpg;
    auto largestStep = [&](int ticks) {
      double largest = 0;
      for (int k = 0; k < ticks; ++k) {
        last = out;
        controller.step(out, cpg);
        for (int j = 0; j < kNumJoints; ++j) largest = std::max(largest, std::fabs(out.q[j] - last.q[j]));
      }
      return largest;
    };
    largestStep(300);
    const double steady_forward = largestStep(200);
    controller.setStrideScale(-1.0);
    const double reversing = largestStep(300);  // 2 s of slew at the shipped 1 s transition, then walking back
    const double steady_backward = largestStep(200);
    controller.setStrideScale(1.0);
    const double returning = largestStep(400);
    std::cout << "[ " << gaitName(gait) << ": largest target step per tick, forward " << steady_forward / kDeg
              << " deg, backward " << steady_backward / kDeg << ", reversing " << reversing / kDeg
              << ", returning " << returning / kDeg << " ]\n";
    // Steered through the crossing: a heading far to the left saturates the
    // differential (0.8), so at s = 0 the sides walk at -/+ 0.8 and the
    // forcing changes sets in one tick; the DMP's state keeps the target
    // continuous.
    SensedState sensed;
    sensed.valid = true;
    sensed.body_quat = {1.0, 0.0, 0.0, 0.0};
    controller.setSensedState(sensed);
    ASSERT_TRUE(controller.setHeading(1.0));
    largestStep(100);
    controller.setStrideScale(-1.0);
    const double steered_reversing = largestStep(300);
    controller.stopSteering();
    controller.setStrideScale(1.0);
    largestStep(300);
    std::cout << "[ " << gaitName(gait) << ": reversing while steered, largest step " << steered_reversing / kDeg
              << " deg ]\n";
    const double walking = std::max(steady_forward, steady_backward);
    EXPECT_LE(reversing, 1.25 * walking) << gaitName(gait);
    EXPECT_LE(returning, 1.25 * walking) << gaitName(gait);
    EXPECT_LE(steered_reversing, 1.25 * walking) << gaitName(gait);
    // Back at stride 1 the forward targets again (the backward DMPs have decayed).
    double worst = 0;
    for (int k = 0; k < 100; ++k) {
      controller.step(out, cpg);
      for (int leg = 0; leg < kNumLegs; ++leg) {
        worst = std::max(worst, std::fabs(out.q[2 * leg + kHip] -
                                          demonstratedJointAngle(c, gait, kHip, cpg.phase[leg])));
      }
    }
    EXPECT_LT(worst, 0.5 * kDeg) << gaitName(gait);
  }
}

TEST(Steering, TheScheduleCarriesTurnRatesHeadingsAndStrides) {
  const GaitSchedule s = GaitSchedule::parse("0:tripod,2:turn=0.05,4:ripple:heading=90,6:stride=-1:straight");
  ASSERT_EQ(s.entries().size(), 4u);
  EXPECT_TRUE(s.entries()[0].has_gait);
  EXPECT_FALSE(s.entries()[1].has_gait);
  EXPECT_DOUBLE_EQ(s.entries()[1].turn_rate_rad_s, 0.05);
  EXPECT_EQ(s.entries()[2].gait, Gait::Ripple);
  EXPECT_NEAR(s.entries()[2].heading_rad, kPi / 2, 1e-15);
  EXPECT_DOUBLE_EQ(s.entries()[3].stride_scale, -1.0);
  EXPECT_TRUE(s.entries()[3].straight);
  EXPECT_EQ(describe(s.entries()[2]), "ripple, heading 90.0 deg");
  for (const char* bad : {"0:turn=", "0:turn=x", "0:heading=1e999", "0:stride=2", "0:turn=1:heading=2",
                          "0:straight:turn=1", "0:tripod:wave", "0:turn=1:turn=2", "0:", "0:speed=1"}) {
    EXPECT_THROW(GaitSchedule::parse(bad), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace hexapod::motion::test
