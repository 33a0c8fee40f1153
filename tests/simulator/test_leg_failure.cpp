// Leg failure, the simulator's side (issue 15, item 4): a limp leg's joints
// get no torque, a locked leg's hold the angles they had when it locked
// whatever the targets say, a restored leg follows its targets again, and the
// failure is part of the checkpoint. The robot stands on the shipped config throughout.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "hexapod/sim/simulation.hpp"

namespace hexapod::sim {
namespace {

const SimModel& shippedModel() {
  static const SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  return model;
}

constexpr int kLeg = 1;  // leg 2, left middle
constexpr int kSettle = 400;  // physics steps standing before the failure (2 s at 5 ms)

// Targets that swing leg kLeg's hip and knee away from standing, every control period.
void swingTargets(Simulation& sim, int period) {
  std::array<double, kNumJoints> q = shippedModel().stand_q, qd{};
  q[hipIndex(kLeg)] += 0.3 * std::sin(0.2 * period);
  q[kneeIndex(kLeg)] += 0.3 * std::sin(0.2 * period);
  sim.setTargets(q, qd);
}

TEST(LegFailure, ALimpLegGetsNoTorqueWhateverItsTargets) {
  Simulation sim(shippedModel());
  sim.advance(kSettle);
  sim.setLegFailure(kLeg, LegFailure::Limp);
  SimState s;
  for (int period = 0; period < 200; ++period) {
    swingTargets(sim, period);
    sim.advance(shippedModel().steps_per_control);
    sim.snapshot(s);
    ASSERT_EQ(s.tau[hipIndex(kLeg)], 0.0) << "period " << period;
    ASSERT_EQ(s.tau[kneeIndex(kLeg)], 0.0) << "period " << period;
  }
  EXPECT_NE(s.tau[hipIndex(0)], 0.0) << "the other legs still carry the body";
  EXPECT_EQ(sim.legFailure(kLeg), LegFailure::Limp);
}

TEST(LegFailure, ALockedLegHoldsItsAnglesAndARestoredOneFollowsItsTargetsAgain) {
  Simulation sim(shippedModel());
  sim.advance(kSettle);
  SimState s;
  sim.snapshot(s);
  const double hip0 = s.q[hipIndex(kLeg)], knee0 = s.q[kneeIndex(kLeg)];
  sim.setLegFailure(kLeg, LegFailure::Locked);
  double worst = 0;
  for (int period = 0; period < 200; ++period) {
    swingTargets(sim, period);
    sim.advance(shippedModel().steps_per_control);
    sim.snapshot(s);
    worst = std::max({worst, std::fabs(s.q[hipIndex(kLeg)] - hip0), std::fabs(s.q[kneeIndex(kLeg)] - knee0)});
  }
  // The PD holds them against the leg's share of the weight (a few mrad at kp 150).
  EXPECT_LT(worst, 0.01) << "the targets swing 0.3 rad";

  sim.setLegFailure(kLeg, LegFailure::None);
  double swing = 0;
  for (int period = 0; period < 100; ++period) {
    swingTargets(sim, period);
    sim.advance(shippedModel().steps_per_control);
    sim.snapshot(s);
    swing = std::max(swing, std::fabs(s.q[hipIndex(kLeg)] - hip0));
  }
  EXPECT_GT(swing, 0.2) << "restored, the hip follows its targets";
}

TEST(LegFailure, TheFailureIsPartOfTheCheckpoint) {
  Simulation a(shippedModel());
  a.advance(kSettle);
  a.setLegFailure(kLeg, LegFailure::Locked);
  a.advance(20);
  SimCheckpoint c;
  a.checkpoint(c);
  Simulation b(shippedModel());
  b.restore(c);
  EXPECT_EQ(b.legFailure(kLeg), LegFailure::Locked);
  SimState sa, sb;
  for (int period = 0; period < 50; ++period) {
    swingTargets(a, period);
    swingTargets(b, period);
    a.advance(shippedModel().steps_per_control);
    b.advance(shippedModel().steps_per_control);
  }
  a.snapshot(sa);
  b.snapshot(sb);
  EXPECT_EQ(std::memcmp(sa.q, sb.q, sizeof sa.q), 0);
  EXPECT_EQ(std::memcmp(sa.body_pos, sb.body_pos, sizeof sa.body_pos), 0);
  EXPECT_THROW(a.setLegFailure(kNumLegs, LegFailure::Limp), std::invalid_argument);
}

}  // namespace
}  // namespace hexapod::sim
