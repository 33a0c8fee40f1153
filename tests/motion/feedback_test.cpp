// The sensory-feedback laws (sensory_feedback.hpp, docs/motion.md "Sensory
// feedback"): Owaki 2013's Tegotae load term in this project's phase
// convention, phase resetting at touchdown, and the surface law's estimate,
// weight and stance press (its effect on the targets is in controller_test.cpp).
#include "hexapod/motion/sensory_feedback.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "hexapod/motion/gait_demo.hpp"

namespace hexapod::motion::test {
namespace {

constexpr double kWeight = 80.0;  // N

FeedbackParams params(FeedbackLaw law, double sigma = 3.0, double gain = 0.5) {
  FeedbackParams p;
  p.law = law;
  p.tegotae_sigma_rad_per_s = sigma;
  p.phase_reset_gain = gain;
  return p;
}

TEST(SensoryFeedback, StanceSwingPhaseIsTheFootPathsPiecewiseLinearPhase) {
  for (double beta : {0.5, 0.75, 5.0 / 6.0}) {
    EXPECT_DOUBLE_EQ(stanceSwingPhase(0.0, beta), 0.0);
    EXPECT_NEAR(stanceSwingPhase(kTwoPi * beta, beta), kPi, 1e-12);          // lift-off
    EXPECT_NEAR(stanceSwingPhase(kPi * beta, beta), kPi / 2, 1e-12);         // mid-stance
    EXPECT_NEAR(stanceSwingPhase(kTwoPi - 1e-9, beta), kTwoPi, 1e-6);        // touchdown again
    EXPECT_NEAR(stanceSwingPhase(kTwoPi * (1 + beta) / 2, beta), 1.5 * kPi, 1e-12);  // mid-swing
  }
}

TEST(SensoryFeedback, TegotaeAdvancesALegLoadedInLateSwingAndHoldsOneLoadedInLateStance) {
  for (double beta : {0.5, 0.75, 5.0 / 6.0}) {
    const double late_swing = kTwoPi - 0.02, late_stance = kTwoPi * beta - 0.02, mid_stance = kPi * beta;
    EXPECT_GT(tegotaeRate(3.0, 1.0, late_swing, beta), 2.9);    // pushed on to touchdown
    EXPECT_LT(tegotaeRate(3.0, 1.0, late_stance, beta), -2.9);  // held in stance while loaded
    EXPECT_NEAR(tegotaeRate(3.0, 1.0, mid_stance, beta), 0.0, 1e-12);
    EXPECT_EQ(tegotaeRate(3.0, 0.0, late_swing, beta), 0.0);   // no load, no feedback
    // Linear in load and sigma (Owaki 2013 Eq 2.4).
    EXPECT_DOUBLE_EQ(tegotaeRate(3.0, 2.0, late_swing, beta), 2.0 * tegotaeRate(3.0, 1.0, late_swing, beta));
  }
}

TEST(SensoryFeedback, ALegLoadedEarlyInLateSwingReachesStanceSoonerThanOpenLoop) {
  // One leg, no coupling: load arrives at phase 2 pi - 0.5 (an early touchdown).
  CpgParams cpg;
  cpg.coupling_k = 0.0;
  const LegArray alpha{};
  const double tau = 1.0 / kTwoPi, dt = 0.01;
  SensoryFeedback feedback(params(FeedbackLaw::Tegotae), kWeight);
  SensedState sensed;
  sensed.valid = true;
  sensed.normal_force_n.fill(kWeight / (6 * 0.5));  // the mean stance load at beta 0.5
  CpgState open, closed;
  open.phase.fill(kTwoPi - 0.5);
  closed.phase = open.phase;
  LegArray rate{}, extra{};
  int open_ticks = 0, closed_ticks = 0;
  for (int k = 0; k < 100 && open.phase[0] > kPi; ++k, ++open_ticks) stepCpg(cpg, alpha, tau, dt, open, rate);
  for (int k = 0; k < 100 && closed.phase[0] > kPi; ++k, ++closed_ticks) {
    ASSERT_TRUE(feedback.apply(sensed, 0.5, 1.0, closed, extra));
    stepCpg(cpg, alpha, tau, dt, closed, rate, extra);
  }
  EXPECT_EQ(open_ticks, 8);             // 0.5 rad at 2 pi rad/s
  EXPECT_LE(closed_ticks, open_ticks - 2);  // sigma 3 rad/s on top of 6.3 rad/s
}

TEST(SensoryFeedback, PhaseResetMovesTheGainsFractionToTouchdownOnlyNearATouchdown) {
  const double beta = 0.5;
  EXPECT_NEAR(resetPhaseAtTouchdown(kTwoPi - 0.4, 1.0, beta), 0.0, 1e-12);  // early contact: to 0
  EXPECT_NEAR(resetPhaseAtTouchdown(kTwoPi - 0.4, 0.5, beta), kTwoPi - 0.2, 1e-12);
  EXPECT_NEAR(resetPhaseAtTouchdown(0.4, 0.5, beta), 0.2, 1e-12);  // late contact: back towards 0
  EXPECT_EQ(resetPhaseAtTouchdown(0.4, 0.0, beta), 0.4);
  // A bounce in mid-stance (more than half a swing from touchdown) resets nothing.
  EXPECT_EQ(resetPhaseAtTouchdown(kPi / 2 + 0.1, 1.0, beta), kPi / 2 + 0.1);
  EXPECT_EQ(resetPhaseAtTouchdown(kPi / 6 + 0.1, 1.0, 5.0 / 6.0), kPi / 6 + 0.1);
}

TEST(SensoryFeedback, PhaseResetActsOnRisingEdgesOnly) {
  SensoryFeedback feedback(params(FeedbackLaw::PhaseReset, 0.0, 1.0), kWeight);
  SensedState sensed;
  sensed.valid = true;
  CpgState state;
  state.phase.fill(kTwoPi - 0.3);
  LegArray extra{};
  ASSERT_TRUE(feedback.apply(sensed, 0.5, 1.0, state, extra));  // no contact yet
  EXPECT_EQ(state.phase[0], kTwoPi - 0.3);
  sensed.contact[0] = true;
  ASSERT_TRUE(feedback.apply(sensed, 0.5, 1.0, state, extra));  // leg 0 touches down
  EXPECT_NEAR(state.phase[0], 0.0, 1e-12);
  EXPECT_EQ(state.phase[1], kTwoPi - 0.3);
  state.phase[0] = 0.3;
  ASSERT_TRUE(feedback.apply(sensed, 0.5, 1.0, state, extra));  // still in contact: no edge
  EXPECT_EQ(state.phase[0], 0.3);
  for (double r : extra) EXPECT_EQ(r, 0.0);
  // Strength 0 (standing): an edge resets nothing.
  sensed.contact[1] = true;
  ASSERT_TRUE(feedback.apply(sensed, 0.5, 0.0, state, extra));
  EXPECT_EQ(state.phase[1], kTwoPi - 0.3);
}

TEST(SensoryFeedback, OpenLoopAndAnInvalidStateTouchNothing) {
  SensedState sensed;
  sensed.valid = true;
  sensed.contact.fill(true);
  sensed.normal_force_n.fill(50.0);
  CpgState state;
  state.phase.fill(kTwoPi - 0.3);
  LegArray extra;
  extra.fill(7.0);
  SensoryFeedback open(params(FeedbackLaw::OpenLoop), kWeight);
  EXPECT_FALSE(open.apply(sensed, 0.5, 1.0, state, extra));
  SensoryFeedback tegotae(params(FeedbackLaw::Tegotae), kWeight);
  sensed.valid = false;
  EXPECT_FALSE(tegotae.apply(sensed, 0.5, 1.0, state, extra));
  for (int i = 0; i < kNumLegs; ++i) {
    EXPECT_EQ(state.phase[i], kTwoPi - 0.3);
    EXPECT_EQ(extra[i], 7.0);
  }
}

TEST(SensoryFeedback, TegotaeLoadSaturatesAndScalesWithStrength) {
  SensoryFeedback feedback(params(FeedbackLaw::Tegotae, 3.0), kWeight);
  SensedState sensed;
  sensed.valid = true;
  sensed.normal_force_n = {0.0, kWeight / 3, 100 * kWeight, -5.0, kWeight / 3, kWeight / 3};
  CpgState state;
  state.phase.fill(kTwoPi - 1e-3);  // cos psi ~ 1
  LegArray extra{};
  ASSERT_TRUE(feedback.apply(sensed, 0.5, 0.5, state, extra));
  EXPECT_EQ(extra[0], 0.0);
  EXPECT_NEAR(extra[1], 0.5 * 3.0, 1e-5);                       // the mean stance load m g / 3
  EXPECT_NEAR(extra[2], 0.5 * 3.0 * kMaxNormalisedLoad, 1e-5);  // an impact saturates
  EXPECT_EQ(extra[3], 0.0);                                     // a pull is no load
}

// The surface law's weight: 1 through late swing and touchdown, 0 from the
// end of the release through lift-off (the trained lift), continuous, and its
// slope is the derivative of it.
TEST(SensoryFeedback, TheSurfaceWeightHoldsTouchdownAndLeavesLiftOffAsTrained) {
  for (double beta : {0.5, 0.75, 5.0 / 6.0}) {
    const double release = 0.15 * kTwoPi * beta, lift = kTwoPi * beta;
    EXPECT_DOUBLE_EQ(surfaceOffsetWeight(0.0, beta, release), 1.0);                  // touchdown
    EXPECT_DOUBLE_EQ(surfaceOffsetWeight(kTwoPi - 0.3, beta, release), 1.0);         // late swing
    EXPECT_DOUBLE_EQ(surfaceOffsetWeight(release, beta, release), 0.0);              // released
    EXPECT_DOUBLE_EQ(surfaceOffsetWeight(lift - 1e-6, beta, release), 0.0);          // lift-off: the trained path
    EXPECT_DOUBLE_EQ(surfaceOffsetWeight(lift, beta, release), 0.0);                 // eases in from 0
    EXPECT_DOUBLE_EQ(surfaceOffsetWeight(lift + 0.5 * (kTwoPi - lift), beta, release), 1.0);  // mid-swing
    double previous = surfaceOffsetWeight(0.0, beta, release);
    for (int k = 1; k <= 4000; ++k) {
      const double phase = kTwoPi * k / 4000.0, h = 1e-6;
      const double w = surfaceOffsetWeight(phase, beta, release);
      ASSERT_LE(std::abs(w - previous), 0.01) << "a jump at phase " << phase;
      ASSERT_GE(w, 0.0);
      ASSERT_LE(w, 1.0);
      previous = w;
      if (phase + h < kTwoPi) {
        const double numeric =
            (surfaceOffsetWeight(phase + h, beta, release) - surfaceOffsetWeight(phase - h, beta, release)) / (2 * h);
        ASSERT_NEAR(surfaceOffsetWeightSlope(phase, beta, release), numeric, 1e-4) << "at phase " << phase;
      }
    }
  }
}

// The stance press: down at v times the load deficit over its threshold,
// back up at v when loaded or out of its window, never above the path nor
// more than the cap below it; its window is the stance less its last
// release fraction.
TEST(SensoryFeedback, TheStancePressCreepsDownOnlyWhileUnloadedAndNeverPastItsCap) {
  const double v = 0.01, dt = 0.01, below = 0.3, cap = 0.002;
  EXPECT_DOUBLE_EQ(stancePressStep(0.0, 0.0, true, below, v, cap, dt), -v * dt);           // no load: full speed
  EXPECT_DOUBLE_EQ(stancePressStep(0.0, 0.15, true, below, v, cap, dt), -0.5 * v * dt);    // half the deficit
  EXPECT_DOUBLE_EQ(stancePressStep(0.0, 0.3, true, below, v, cap, dt), 0.0);               // loaded: stays on the path
  EXPECT_DOUBLE_EQ(stancePressStep(-0.001, 1.0, true, below, v, cap, dt), -0.001 + v * dt);  // loaded: rises at v
  EXPECT_DOUBLE_EQ(stancePressStep(-0.001, 0.0, false, below, v, cap, dt), -0.001 + v * dt);  // out of its window
  EXPECT_DOUBLE_EQ(stancePressStep(-0.00005, 1.0, true, below, v, cap, dt), 0.0);          // never above the path
  EXPECT_DOUBLE_EQ(stancePressStep(-0.00195, 0.0, true, below, v, cap, dt), -cap);          // never past the cap
  EXPECT_DOUBLE_EQ(stancePressStep(0.0, 2.0, false, below, 0.0, cap, dt), 0.0);             // speed 0: no press
  for (double beta : {0.5, 0.75, 5.0 / 6.0}) {
    const double end = kTwoPi * beta * (1.0 - 0.15);
    EXPECT_TRUE(stancePressWindow(0.0, beta, 0.15));
    EXPECT_TRUE(stancePressWindow(end - 1e-9, beta, 0.15));
    EXPECT_FALSE(stancePressWindow(end + 1e-9, beta, 0.15));
    EXPECT_FALSE(stancePressWindow(kTwoPi - 0.1, beta, 0.15));  // swing
  }
  // v = kappa m g / (6 beta B_y): kappa mean stance loads of the ground's damper.
  FeedbackParams p = params(FeedbackLaw::Surface);
  p.surface_press_speed_damper_loads = 1.5;
  const SensoryFeedback with_damper(p, kWeight, LegGeometry{}, 2000.0), without(p, kWeight);
  EXPECT_DOUBLE_EQ(with_damper.meanStanceLoad(0.5), kWeight / 3.0);
  EXPECT_DOUBLE_EQ(with_damper.stancePressSpeed(0.5), 1.5 * kWeight / 3.0 / 2000.0);
  EXPECT_DOUBLE_EQ(without.stancePressSpeed(0.5), 0.0);
}

SensedState standingOn(double foot_z_m, const LegGeometry& leg, bool contact) {
  SensedState sensed;
  sensed.valid = true;
  LegAngles q;
  EXPECT_EQ(inverseKinematics(leg, {0.0, foot_z_m}, q), IkStatus::Ok);
  for (int i = 0; i < kNumLegs; ++i) {
    sensed.q[hipIndex(i)] = q.hip;
    sensed.q[kneeIndex(i)] = q.knee;
    sensed.contact[i] = contact;
  }
  return sensed;
}

// At a touchdown the estimate takes surface_gain of the foot's measured height
// (forward kinematics of the measured angles); a bounce in the same step, or a
// contact in late stance, measures nothing; the CPG is left to Eq 4.10.
TEST(SensoryFeedback, TheSurfaceLawMeasuresEachStepsFirstTouchdownOnly) {
  const LegGeometry leg{0.15, 0.15};
  FeedbackParams p = params(FeedbackLaw::Surface);
  p.surface_gain = 0.5;
  SensoryFeedback feedback(p, kWeight, leg);
  FeedbackMemory memory;
  CpgState state;
  state.phase.fill(kTwoPi - 0.05);  // just before touchdown
  state.phase[5] = kPi * 0.6;       // past mid-stance of a tripod leg: not a touchdown of the path
  LegArray extra{};
  const CpgState before = state;
  EXPECT_FALSE(feedback.apply(standingOn(-0.230, leg, false), 0.5, 1.0, memory, state, extra));
  EXPECT_FALSE(feedback.apply(standingOn(-0.230, leg, true), 0.5, 1.0, memory, state, extra));
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(memory.have_surface[i]);
    EXPECT_NEAR(memory.surface_z_m[i], -0.230, 1e-9);  // the first touchdown sets it
  }
  EXPECT_FALSE(memory.have_surface[5]);
  EXPECT_EQ(state.phase, before.phase);  // the CPG is not this law's
  // A bounce: off and on again in the same step, 4 mm lower. Not measured.
  feedback.apply(standingOn(-0.234, leg, false), 0.5, 1.0, memory, state, extra);
  feedback.apply(standingOn(-0.234, leg, true), 0.5, 1.0, memory, state, extra);
  EXPECT_NEAR(memory.surface_z_m[0], -0.230, 1e-9);
  // The next step (the controller clears the flag once the step is released): half the way.
  memory.surface_measured.fill(false);
  feedback.apply(standingOn(-0.234, leg, false), 0.5, 1.0, memory, state, extra);
  feedback.apply(standingOn(-0.234, leg, true), 0.5, 1.0, memory, state, extra);
  EXPECT_NEAR(memory.surface_z_m[0], -0.232, 1e-9);
  // No walking amplitude (standing): no measurement.
  memory.surface_measured.fill(false);
  feedback.apply(standingOn(-0.240, leg, false), 0.5, 0.0, memory, state, extra);
  feedback.apply(standingOn(-0.240, leg, true), 0.5, 0.0, memory, state, extra);
  EXPECT_NEAR(memory.surface_z_m[0], -0.232, 1e-9);
}

}  // namespace
}  // namespace hexapod::motion::test
