// The controller's half of issue 13's determinism: training the gait library
// and ticking the controller through a gait transition give the same bits
// wherever the heap and the stack put their data.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "hexapod/motion/locomotion_controller.hpp"
#include "layout_shift.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

// Trains from scratch (ELANFIS's least squares, the demonstrations), then
// 3 s of tripod, a transition to wave, 3 s more: every target and phase.
std::vector<double> trainAndWalk() {
  const GaitLibrary library = GaitLibrary::train(defaultConfig());
  LocomotionController controller(defaultConfig(), library);
  controller.reset();
  std::vector<double> out;
  JointTargets targets;
  CpgOutput cpg;
  const long ticks = std::lround(6.0 / controller.dt());
  for (long k = 0; k < ticks; ++k) {
    if (k == ticks / 2) controller.requestGait(Gait::Wave, 0, 0);
    controller.step(targets, cpg);
    out.insert(out.end(), targets.q.begin(), targets.q.end());
    out.insert(out.end(), targets.qd.begin(), targets.qd.end());
    out.insert(out.end(), cpg.phase.begin(), cpg.phase.end());
  }
  return out;
}

TEST(ControllerDeterminism, TrainingAndTicksAreBitIdenticalWhereverTheHeapAndStackPutTheData) {
  const std::vector<double> reference = trainAndWalk();
  ASSERT_FALSE(reference.empty());
  hexapod::test::forEachLayoutShift([&](int heap, int stack) {
    const std::vector<double> again = trainAndWalk();
    ASSERT_EQ(again.size(), reference.size());
    EXPECT_EQ(0, std::memcmp(again.data(), reference.data(), reference.size() * sizeof(double)))
        << "heap shifted by " << heap << " bytes, stack by " << stack;
  });
}

}  // namespace
}  // namespace hexapod::motion::test
