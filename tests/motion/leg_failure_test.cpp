// Leg failure, the controller's side (issue 15, item 4; docs/leg-failure.md):
// the five-leg gait's offsets, the blend to it and back, the refusals, and the
// schedule's leg items. The walking figures (speed kept, heading drift, no
// fall, the lags back after a restore) are tests/python/test_leg_failure.py's,
// on the simulator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "hexapod/motion/cpg.hpp"
#include "hexapod/motion/gait_schedule.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

double wrap(double a) {
  a = std::fmod(a, kTwoPi);
  return a < 0 ? a + kTwoPi : a;
}

// The working legs' phases on the limit cycle, in the order they touch down
// (a larger phase is further through its cycle: it touches down sooner).
std::vector<int> touchdownOrder(const LegArray& phase, int skip) {
  std::vector<int> legs;
  for (int i = 0; i < kNumLegs; ++i) {
    if (i != skip) legs.push_back(i);
  }
  std::sort(legs.begin(), legs.end(), [&phase](int a, int b) { return wrap(phase[a]) > wrap(phase[b]); });
  return legs;
}

// Rotated so that it starts at `first` (a cyclic order compared as a list).
std::vector<int> startingAt(std::vector<int> order, int first) {
  std::rotate(order.begin(), std::find(order.begin(), order.end(), first), order.end());
  return order;
}

TEST(FiveLegGait, TheFiveWorkingLegsAreEvenlySpacedInTheWavesOrder) {
  const LegArray wave = equilibriumPhases(gaitPhaseOffsets(Gait::Wave));
  for (int failed = 0; failed < kNumLegs; ++failed) {
    const LegArray phase = equilibriumPhases(fiveLegPhaseOffsets(failed));
    const std::vector<int> order = touchdownOrder(phase, failed);
    ASSERT_EQ(order.size(), 5u);
    for (std::size_t k = 0; k < order.size(); ++k) {
      const double gap = wrap(phase[order[k]] - phase[order[(k + 1) % order.size()]]);
      EXPECT_NEAR(gap, kTwoPi / 5, 1e-12) << "failed leg " << failed << ", after leg " << order[k];
    }
    // The same cyclic order as the wave's with the failed leg left out.
    EXPECT_EQ(startingAt(order, order.front()), startingAt(touchdownOrder(wave, failed), order.front()))
        << "failed leg " << failed;
  }
  EXPECT_THROW(fiveLegPhaseOffsets(-1), std::invalid_argument);
  EXPECT_THROW(fiveLegPhaseOffsets(kNumLegs), std::invalid_argument);
}

// With the wave's duty factor (5/6) and the legs 2 pi / 5 apart, one working
// leg at most is in swing at any point of the cycle: four or five stand.
TEST(FiveLegGait, AtMostOneWorkingLegSwingsAtATime) {
  const double duty = defaultConfig().gait.duty_factor[static_cast<int>(Gait::Wave)];
  for (int failed = 0; failed < kNumLegs; ++failed) {
    const LegArray phase = equilibriumPhases(fiveLegPhaseOffsets(failed));
    for (int k = 0; k < 3600; ++k) {
      const double theta = kTwoPi * k / 3600.0;
      int swinging = 0;
      for (int leg = 0; leg < kNumLegs; ++leg) {
        if (leg != failed && wrap(phase[leg] + theta) >= kTwoPi * duty) ++swinging;
      }
      EXPECT_LE(swinging, 1) << "failed leg " << failed << " at " << theta;
    }
  }
}

std::array<double, 4> level() { return {1.0, 0.0, 0.0, 0.0}; }

void stepFor(LocomotionController& c, double seconds) {
  JointTargets targets;
  CpgOutput cpg;
  SensedState sensed;
  sensed.valid = true;
  sensed.body_quat = level();
  for (int k = 0; k < static_cast<int>(std::lround(seconds / c.dt())); ++k) {
    c.setSensedState(sensed);
    c.step(targets, cpg);
  }
}

TEST(LegFailure, TheControllerBlendsToTheFiveLegGaitAndBack) {
  LocomotionController c(defaultConfig(), defaultLibrary());
  stepFor(c, 2.0);
  ASSERT_TRUE(c.setLegFailure(1, LegFailure::Limp));
  EXPECT_EQ(c.failedLeg(), 1);
  EXPECT_TRUE(c.inTransition());
  EXPECT_EQ(c.steering().mode, SteeringMode::TurnRate) << "the heading is held: a turn rate of 0";
  EXPECT_EQ(c.steering().turn_rate_rad_s, 0.0);
  stepFor(c, defaultConfig().gait.transition_s + 0.05);
  const LocomotionState& s = c.state();
  EXPECT_FALSE(c.inTransition());
  EXPECT_EQ(s.current.alpha, fiveLegPhaseOffsets(1));
  EXPECT_EQ(s.current.forcing_weight[static_cast<int>(Gait::Wave)], 1.0);
  EXPECT_EQ(s.current.duty_factor, defaultConfig().gait.duty_factor[static_cast<int>(Gait::Wave)]);
  EXPECT_EQ(c.gait(), Gait::Tripod) << "the commanded gait is kept, to return to";

  ASSERT_TRUE(c.setLegFailure(1, LegFailure::None));
  EXPECT_EQ(c.failedLeg(), -1);
  stepFor(c, defaultConfig().gait.transition_s + 0.05);
  EXPECT_EQ(c.state().current.alpha, gaitPhaseOffsets(Gait::Tripod));
  EXPECT_EQ(c.state().current.forcing_weight[static_cast<int>(Gait::Tripod)], 1.0);
}

// The heading hold is the five legs': restoring the leg returns to the
// commanded state, no steering (with it on, the restored tripod's middle leg
// touched down 11.5 deg late against 7.6 deg for a tripod never failed,
// tests/python/test_leg_failure.py). A steering the user commanded stays.
TEST(LegFailure, RestoringTheLegStopsTheHeadingHoldTheFailureStarted) {
  LocomotionController c(defaultConfig(), defaultLibrary());
  stepFor(c, 1.0);
  ASSERT_TRUE(c.setLegFailure(1, LegFailure::Limp));
  ASSERT_EQ(c.steering().mode, SteeringMode::TurnRate);
  stepFor(c, 1.0);
  ASSERT_TRUE(c.setLegFailure(1, LegFailure::None));
  EXPECT_EQ(c.steering().mode, SteeringMode::Off);
  EXPECT_EQ(c.state().steering_held_for_failure, false);

  // Commanded while the leg is out: the user's, kept after the restore.
  ASSERT_TRUE(c.setLegFailure(4, LegFailure::Locked));
  ASSERT_TRUE(c.setTurnRate(0.05));
  stepFor(c, 1.0);
  ASSERT_TRUE(c.setLegFailure(4, LegFailure::None));
  EXPECT_EQ(c.steering().mode, SteeringMode::TurnRate);
  EXPECT_EQ(c.steering().turn_rate_rad_s, 0.05);

  // Commanded before the failure: the failure starts no hold, the restore stops nothing.
  c.stopSteering();
  ASSERT_TRUE(c.setHeading(0.3));
  ASSERT_TRUE(c.setLegFailure(2, LegFailure::Limp));
  EXPECT_EQ(c.steering().mode, SteeringMode::Heading);
  ASSERT_TRUE(c.setLegFailure(2, LegFailure::None));
  EXPECT_EQ(c.steering().mode, SteeringMode::Heading);
}

TEST(LegFailure, AGaitRequestedOnFiveLegsIsTheOneReturnedTo) {
  LocomotionController c(defaultConfig(), defaultLibrary());
  ASSERT_TRUE(c.setLegFailure(4, LegFailure::Locked));
  ASSERT_TRUE(c.requestGait(Gait::Ripple, 0.0, 0.0));
  stepFor(c, defaultConfig().gait.transition_s + 0.05);
  EXPECT_EQ(c.state().current.alpha, fiveLegPhaseOffsets(4)) << "still on five legs";
  ASSERT_TRUE(c.setLegFailure(4, LegFailure::None));
  stepFor(c, defaultConfig().gait.transition_s + 0.05);
  EXPECT_EQ(c.state().current.alpha, gaitPhaseOffsets(Gait::Ripple));
}

TEST(LegFailure, RefusalsChangeNothingAndRepeatsAreNoOps) {
  LocomotionController c(defaultConfig(), defaultLibrary());
  EXPECT_FALSE(c.setLegFailure(-1, LegFailure::Limp));
  EXPECT_FALSE(c.setLegFailure(kNumLegs, LegFailure::Limp));
  EXPECT_TRUE(c.setLegFailure(2, LegFailure::None)) << "restoring a working leg is a no-op";
  EXPECT_EQ(c.failedLeg(), -1);
  EXPECT_EQ(c.state().to.alpha, gaitPhaseOffsets(Gait::Tripod)) << "the start-up blend, untouched";

  ASSERT_TRUE(c.setLegFailure(1, LegFailure::Limp));
  stepFor(c, 0.3);
  const double progress = c.state().progress;
  EXPECT_FALSE(c.setLegFailure(4, LegFailure::Limp)) << "one leg at a time";
  EXPECT_TRUE(c.setLegFailure(1, LegFailure::Limp)) << "a repeat (the node hears its own command)";
  EXPECT_EQ(c.state().progress, progress) << "a repeat does not restart the blend";
  EXPECT_EQ(c.failedLeg(), 1);
}

TEST(LegFailure, ALibraryWithoutTheWaveCannotWalkOnFiveLegs) {
  GaitSelection tripod_only{};
  tripod_only[static_cast<int>(Gait::Tripod)] = true;
  const GaitLibrary partial = GaitLibrary::train(defaultConfig(), {}, tripod_only);
  LocomotionController c(defaultConfig(), partial);
  EXPECT_FALSE(c.setLegFailure(1, LegFailure::Limp));
  EXPECT_EQ(c.failedLeg(), -1);
}

TEST(LegFailureSchedule, LegItemsParseAndBadOnesAreRefused) {
  const GaitSchedule s = GaitSchedule::parse("0:tripod,5:limp=2,8:lock=5,12:restore=5");
  ASSERT_EQ(s.entries().size(), 4u);
  EXPECT_TRUE(s.entries()[1].has_leg_failure);
  EXPECT_EQ(s.entries()[1].leg, 1);
  EXPECT_EQ(s.entries()[1].leg_failure, LegFailure::Limp);
  EXPECT_EQ(s.entries()[2].leg_failure, LegFailure::Locked);
  EXPECT_EQ(s.entries()[3].leg_failure, LegFailure::None);
  EXPECT_EQ(describe(s.entries()[1]), "leg 2 limp");
  EXPECT_EQ(describe(s.entries()[3]), "leg 5 restored");
  for (const char* bad : {"5:limp=0", "5:limp=7", "5:limp=1.5", "5:lock=x", "5:limp=2:restore=2", "5:limp="}) {
    EXPECT_THROW(GaitSchedule::parse(bad), std::invalid_argument) << bad;
  }
}

TEST(LegFailureSchedule, AnEntryIsAppliedToTheController) {
  LocomotionController c(defaultConfig(), defaultLibrary());
  GaitSchedule s = GaitSchedule::parse("0:limp=6,1:restore=6");
  ASSERT_TRUE(applyScheduleEntry(*s.takeDue(0.0), c));
  EXPECT_EQ(c.failedLeg(), 5);
  ASSERT_TRUE(applyScheduleEntry(*s.takeDue(1.0), c));
  EXPECT_EQ(c.failedLeg(), -1);
}

}  // namespace
}  // namespace hexapod::motion::test
