// Nothing allocates in the step loop: once warmed up, physics steps on the
// CVODE ground (touchdowns, lift-offs and the restarts they make, the
// mobility, ODE's step) and taking targets call neither operator new nor
// malloc (counted by tests/controller/allocation_counter.cpp, which replaces
// both for this binary).
#include <gtest/gtest.h>

#include <cmath>

#include "allocation_counter.hpp"
#include "tripod_drive.hpp"

namespace hexapod::sim {
namespace {

void expectNoAllocations(const SimModel& model, bool tripod) {
  Simulation sim(model);
  motion::LocomotionController ctl(model.config, tripodLibrary(model.config));
  ctl.reset();
  motion::JointTargets targets;
  motion::CpgOutput cpg;
  SimState s{};
  long allocations = 0, touchdowns_before = 0;
  const int ticks = static_cast<int>(std::lround(3.0 / model.control_period_s));
  const int warm = ticks / 3;
  for (int k = 0; k < ticks; ++k) {
    std::array<double, kNumJoints> q = model.stand_q, qd{};
    if (tripod) {
      ctl.step(targets, cpg);  // the controller's own test counts its allocations
      q = targets.q;
      qd = targets.qd;
    } else {
      const double t = k * model.control_period_s;
      for (int leg = 0; leg < kNumLegs; ++leg) {
        const double ph = 2 * M_PI * t + (leg % 2) * M_PI;
        q[hipIndex(leg)] += 0.2 * std::sin(ph);
        qd[hipIndex(leg)] = 0.2 * 2 * M_PI * std::cos(ph);
      }
    }
    if (k == warm) touchdowns_before = sim.groundStats().touchdowns + sim.groundStats().late_touchdowns;
    if (k >= warm) test::armAllocationCounter();
    sim.setTargets(q, qd);
    sim.advance(model.steps_per_control);
    sim.snapshot(s);
    if (k >= warm) allocations += test::disarmAllocationCounter();
  }
  const GroundStats& g = sim.groundStats();
  EXPECT_GT(g.touchdowns + g.late_touchdowns, touchdowns_before);  // the feet landed while counted
  EXPECT_EQ(allocations, 0) << (test::countsMalloc() ? "operator new and malloc" : "operator new only");
}

TEST(SimulatorAllocations, WalkingTripodStepsAllocateNothing) {
  expectNoAllocations(SimModel::fromConfig(loadConfig(defaultConfigPath())), true);
}

TEST(SimulatorAllocations, HipSwingStepsAllocateNothingWithEitherSpring) {
  SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  expectNoAllocations(model, false);
  model.pd_spring_theta = 1.0;
  expectNoAllocations(model, false);
}

}  // namespace
}  // namespace hexapod::sim
