// The controller's model/state split (issue 16, item 1): a LocomotionState
// copied between two ticks and restored, into the same controller or into
// another built from the same config and library, continues bit for bit as
// the controller went on from it, through gait transitions, stride changes
// and each feedback law's memory.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "hexapod/motion/locomotion_controller.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

// What the window's ticks feed the controller: a gait request at one tick, a
// stride change at another, and a sensed state made from the controller's own
// phases (a leg in stance carries load and touches down at phase 0), so that
// phase_reset sees touchdowns and tegotae loads.
struct Inputs {
  long ripple_at = -1, wave_at = -1, stride_at = -1;
};

SensedState sensedFrom(const LocomotionState& s) {
  SensedState sensed;
  sensed.valid = true;
  const double stance_end = kTwoPi * s.current.duty_factor;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    // A little after the path's touchdown, so that phase_reset moves the phase.
    const double phase = s.cpg.phase[leg];
    sensed.contact[leg] = phase > 0.1 && phase < stance_end;
    sensed.normal_force_n[leg] = sensed.contact[leg] ? 10.0 + 3.0 * std::sin(phase) : 0.0;
  }
  return sensed;
}

// Ticks from `first` to `last` (exclusive), every output as doubles.
std::vector<double> tick(LocomotionController& controller, long first, long last, const Inputs& in) {
  std::vector<double> out;
  JointTargets targets;
  CpgOutput cpg;
  for (long k = first; k < last; ++k) {
    if (k == in.ripple_at) {
      EXPECT_TRUE(controller.requestGait(Gait::Ripple, 0.0, 0.0));
    }
    if (k == in.wave_at) {
      EXPECT_TRUE(controller.requestGait(Gait::Wave, 0.8, 0.5));
    }
    if (k == in.stride_at) controller.setStrideScale(0.7);
    controller.setSensedState(sensedFrom(controller.state()));
    controller.step(targets, cpg);
    out.insert(out.end(), targets.q.begin(), targets.q.end());
    out.insert(out.end(), targets.qd.begin(), targets.qd.end());
    out.insert(out.end(), cpg.phase.begin(), cpg.phase.end());
    out.insert(out.end(), cpg.alpha.begin(), cpg.alpha.end());
    out.insert(out.end(), cpg.omega.begin(), cpg.omega.end());
    out.push_back(cpg.duty_factor);
    out.push_back(static_cast<double>(cpg.gait));
    out.push_back(controller.time());
  }
  return out;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

class ControllerCheckpoint : public ::testing::TestWithParam<FeedbackLaw> {};

TEST_P(ControllerCheckpoint, RestoredStateContinuesBitForBitInTheSameAndInAFreshController) {
  Config config = defaultConfig();
  config.controller.feedback.law = GetParam();
  config.controller.feedback.tegotae_sigma_rad_per_s = 0.75;
  config.controller.feedback.phase_reset_gain = 0.15;
  // Checkpoints at ticks 137 to 176 fall inside the transition to ripple that
  // starts at tick 100 (gait.transition_s, 1 s); each window after one holds
  // a stride change and a request for wave at another period. Forty of them,
  // so that some first ticks after a restore see a touchdown, which only
  // phase_reset's memory of the last contacts tells from a stance.
  const long first_checkpoint = 137, checkpoints = 40, window = 300;
  const Inputs in{100, first_checkpoint + 160, first_checkpoint + 70};
  int touchdowns_at_restore = 0;
  for (long checkpoint_at = first_checkpoint; checkpoint_at < first_checkpoint + checkpoints; ++checkpoint_at) {
    SCOPED_TRACE("checkpoint at tick " + std::to_string(checkpoint_at));
    LocomotionController controller(config, defaultLibrary());
    controller.reset();
    tick(controller, 0, checkpoint_at, in);
    ASSERT_TRUE(controller.inTransition()) << "the checkpoint must fall inside a transition";
    const LocomotionState saved = controller.state();
    const SensedState next = sensedFrom(saved);
    for (int leg = 0; leg < kNumLegs; ++leg) {
      touchdowns_at_restore += next.contact[leg] && !saved.feedback.last_contact[leg];
    }
    const std::vector<double> reference = tick(controller, checkpoint_at, checkpoint_at + window, in);
    ASSERT_EQ(controller.gait(), Gait::Wave);

    controller.restore(saved);
    EXPECT_TRUE(controller.inTransition());
    EXPECT_EQ(controller.time(), saved.time);
    EXPECT_TRUE(sameBits(tick(controller, checkpoint_at, checkpoint_at + window, in), reference))
        << "restored into the same controller";

    LocomotionController fresh(config, defaultLibrary());
    fresh.reset();
    fresh.restore(saved);
    EXPECT_TRUE(sameBits(tick(fresh, checkpoint_at, checkpoint_at + window, in), reference))
        << "restored into a controller built from the same config and library";
  }
  EXPECT_GT(touchdowns_at_restore, 0);
}

TEST_P(ControllerCheckpoint, AStateFromElsewhereInTheRunContinuesDifferently) {
  // The comparison above can fail: the state at another tick gives other targets.
  Config config = defaultConfig();
  config.controller.feedback.law = GetParam();
  const Inputs in{100, -1, -1};
  LocomotionController controller(config, defaultLibrary());
  controller.reset();
  tick(controller, 0, 137, in);
  const LocomotionState at137 = controller.state();
  tick(controller, 137, 138, in);
  const LocomotionState at138 = controller.state();
  controller.restore(at137);
  const std::vector<double> from137 = tick(controller, 138, 238, in);
  controller.restore(at138);
  EXPECT_FALSE(sameBits(tick(controller, 138, 238, in), from137));
}

INSTANTIATE_TEST_SUITE_P(EachFeedbackLaw, ControllerCheckpoint,
                         ::testing::Values(FeedbackLaw::OpenLoop, FeedbackLaw::Tegotae, FeedbackLaw::PhaseReset,
                                           FeedbackLaw::Surface),
                         [](const ::testing::TestParamInfo<FeedbackLaw>& info) {
                           switch (info.param) {
                             case FeedbackLaw::OpenLoop: return "OpenLoop";
                             case FeedbackLaw::Tegotae: return "Tegotae";
                             case FeedbackLaw::PhaseReset: return "PhaseReset";
                             case FeedbackLaw::Surface: return "Surface";
                           }
                           return "Unknown";
                         });

}  // namespace
}  // namespace hexapod::motion::test
