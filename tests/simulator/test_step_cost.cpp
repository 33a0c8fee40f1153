// A physics step's cost is bounded: the stiff ground integrator's worst step
// takes a few dozen CVODE steps and a few roots, however the robot walks. The
// real-time simulator has one physics period for a step; before lift-off was
// moved to the position tolerance above ground (ground_force.cpp,
// liftoffHeight), a foot's shrinking bounces made a Zeno cascade: ripple
// turning at 0.1 rad/s took 99816 roots and 100000 CVODE calls in one 5 ms
// step, and the real-time simulator stalled for 228-345 ms in CI.
#include <gtest/gtest.h>

#include <ostream>
#include <string>

#include "hexapod/motion/gait_library.hpp"
#include "hexapod/sim/rollout.hpp"
#include "shipped.hpp"

namespace hexapod::sim {
namespace {

using test::shippedConfig;
using test::shippedLibrary;

struct Walk {
  Gait gait;
  const char* schedule;
};

void PrintTo(const Walk& walk, std::ostream* out) {
  *out << gaitName(walk.gait) << " schedule '" << walk.schedule << "'";
}

class StepCost : public ::testing::TestWithParam<Walk> {};

// Two crossings per foot (a touchdown and a lift-off) is what a step can need;
// twice that leaves room for a foot that lands, lifts and lands again.
constexpr int64_t kMaxRootsPerStep = 4 * kNumLegs;
// CVODE's steps grow back within a few after each root.
constexpr int64_t kMaxSolverCallsPerStep = 10 * kMaxRootsPerStep;

TEST_P(StepCost, TheWorstStepTakesFewRootsAndNoFallback) {
  const Walk& walk = GetParam();
  RolloutOptions options;
  options.gait = walk.gait;
  options.schedule = walk.schedule;
  options.duration_s = 14.0;
  const RolloutResult result = rollout(shippedConfig(), shippedLibrary(), options);
  ASSERT_TRUE(result.completed) << result.stopped;
  const GroundStats& g = result.ground;
  // The robot walked: each leg touched down at least once a cycle after the
  // first two (the start and the blend from the config's gait).
  EXPECT_GE(g.touchdowns + g.late_touchdowns,
            kNumLegs * static_cast<int64_t>(options.duration_s / shippedConfig().gait.period_s - 2))
      << "the robot walked";
  EXPECT_LE(g.max_roots_in_a_step, kMaxRootsPerStep);
  EXPECT_LE(g.max_solver_calls_in_a_step, kMaxSolverCallsPerStep);
  EXPECT_EQ(g.call_limit_fallbacks, 0);
  EXPECT_EQ(g.cvode_failures, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Walks, StepCost,
    ::testing::Values(Walk{Gait::Tripod, ""}, Walk{Gait::Ripple, ""}, Walk{Gait::Wave, ""},
                      Walk{Gait::Ripple, "3:turn=0.1"}, Walk{Gait::Ripple, "3:turn=-0.1"},
                      Walk{Gait::Tripod, "3:turn=0.1"}, Walk{Gait::Tripod, "3:turn=0.15"}),
    [](const ::testing::TestParamInfo<Walk>& info) {
      std::string name = std::string(gaitName(info.param.gait));
      const std::string s = info.param.schedule;
      if (!s.empty()) name += s.find('-') != std::string::npos ? "TurningRight" : "TurningLeft";
      return name + std::to_string(info.index);
    });

}  // namespace
}  // namespace hexapod::sim
