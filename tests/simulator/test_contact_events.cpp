// Every touchdown the physics makes is one step of the gait: at the shipped
// 5 ms step, a step in which a foot touches down or lifts off is taken again
// in substeps (Simulation::step, simulator.contact_event_step_s), and an
// anchored foot starts each step at the ground model's own height
// (FootContact::height_m). Before, the rigid-body step's first-order update
// left a landing foot up to 1.3 mm above the ground the ground model had it
// in; the next step released it and it landed again: the wave's hind legs
// touched down 3 times a cycle (docs/simulator.md "Contact events").
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <ostream>

#include "hexapod/motion/gait_library.hpp"
#include "hexapod/sim/rollout.hpp"
#include "shipped.hpp"

namespace hexapod::sim {
namespace {

using test::shippedConfig;
using test::shippedLibrary;

constexpr double kSeconds = 14.0;
// The controller starts in the config's gait and blends to the one walked
// over a transition; the count starts once it has settled.
constexpr double kSettleS = 3.0;

// Per leg, its touchdowns after kSettleS: the rising edges of the contact
// flag of the states (HEXAPOD_STATE's, one per control period), as the gait
// metrics count them. Also the steps retaken in substeps, over the run.
struct Events {
  std::array<int, kNumLegs> touchdowns{};
  int64_t retaken_steps = 0;
};

Events walk(const Config& config, Gait gait) {
  RolloutOptions options;
  options.gait = gait;
  options.duration_s = kSeconds;
  options.keep_states = true;
  const RolloutResult result = rollout(config, shippedLibrary(), options);
  EXPECT_TRUE(result.completed) << result.stopped;
  EXPECT_FALSE(result.falls.fell());
  Events e;
  e.retaken_steps = result.retaken_steps;
  for (std::size_t k = 1; k < result.states.size(); ++k) {
    if (result.states[k].t < kSettleS) continue;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      if (result.states[k].contact[leg] && !result.states[k - 1].contact[leg]) ++e.touchdowns[leg];
    }
  }
  return e;
}

// Whole cycles after kSettleS; a leg touches down once in each, and once more
// or once fewer by where the window's ends fall in its cycle.
int cycles(const Config& config) { return static_cast<int>(std::floor((kSeconds - kSettleS) / config.gait.period_s)); }

class ContactEvents : public ::testing::TestWithParam<Gait> {};

TEST_P(ContactEvents, EachLegTouchesDownOncePerCycle) {
  const Config& config = shippedConfig();
  ASSERT_GT(SimModel::fromConfig(config).contact_event_substeps, 1) << "the shipped step is retaken at events";
  const Events e = walk(config, GetParam());
  const int n = cycles(config);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    EXPECT_GE(e.touchdowns[leg], n - 1) << "leg " << leg + 1;
    EXPECT_LE(e.touchdowns[leg], n + 1) << "leg " << leg + 1 << ": a foot released and landed again";
  }
  // Only steps with an event are retaken: a touchdown and a lift-off per leg
  // per cycle (and the start-up's).
  EXPECT_GT(e.retaken_steps, 0);
  EXPECT_LE(e.retaken_steps, 2 * kNumLegs * (kSeconds / config.gait.period_s + 2));
}

// The case the test exists for, built to fail: without the substeps, on the
// explicit PD spring, the wave's hind legs land, are released and land again
// (the test above would fail on it).
TEST(ContactEventsWithoutSubsteps, TheWavesHindLegsTouchDownMoreThanOncePerCycle) {
  Config config = shippedConfig();
  config.simulator.contact_event_step_s = config.simulator.physics_dt_s;
  // On the explicit PD spring, where the defect was found: the shipped
  // trapezoidal spring lands the wave once a cycle even without the substeps
  // (11 touchdowns in 11 cycles, measured 2026-12-24).
  config.joint_control.pd_spring = PdSpring::Explicit;
  ASSERT_EQ(SimModel::fromConfig(config).contact_event_substeps, 1);
  const Events e = walk(config, Gait::Wave);
  EXPECT_EQ(e.retaken_steps, 0);
  const int most = *std::max_element(e.touchdowns.begin(), e.touchdowns.end());
  EXPECT_GT(most, cycles(config) + 1);
}

TEST(ContactEventSubsteps, AreTheStepOverTheEventStepRoundedUp) {
  Config config = shippedConfig();
  config.simulator.physics_dt_s = 0.005;
  for (const auto& [event_step, substeps] : {std::pair{0.00125, 4}, std::pair{0.001, 5}, std::pair{0.0015, 4},
                                             std::pair{0.005, 1}, std::pair{0.01, 1}}) {
    config.simulator.contact_event_step_s = event_step;
    EXPECT_EQ(SimModel::fromConfig(config).contact_event_substeps, substeps) << event_step;
  }
}

INSTANTIATE_TEST_SUITE_P(Gaits, ContactEvents, ::testing::Values(Gait::Tripod, Gait::Ripple, Gait::Wave),
                         [](const ::testing::TestParamInfo<Gait>& info) { return std::string(gaitName(info.param)); });

}  // namespace
}  // namespace hexapod::sim
