// The controller step allocates nothing. Two independent checks:
//  - Eigen's own: built against hexapod_motion_checked (assertions on), with
//    EIGEN_RUNTIME_NO_MALLOC armed, an Eigen heap allocation aborts;
//  - a counting global operator new catches every other C++ allocation.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "hexapod/motion/locomotion_controller.hpp"
#include "test_support.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

// Out of line on purpose: inlined into a test, GCC 12 (-O2, the asan
// preset) sees free() on what it takes for operator new's memory and warns
// -Wmismatched-new-delete, though this new is malloc.
__attribute__((noinline)) void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return ::operator new(size); }
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace hexapod::motion::test {
namespace {

// Arms both checks for its lifetime.
class NoAllocationScope {
 public:
  NoAllocationScope() {
    g_allocations = 0;
    g_counting = true;
    Eigen::internal::set_is_malloc_allowed(false);
  }
  ~NoAllocationScope() {
    Eigen::internal::set_is_malloc_allowed(true);
    g_counting = false;
  }
};

TEST(MotionRealTime, ControllerStepAllocatesNothingThroughWalkingTransitionsAndStand) {
  LocomotionController controller(defaultConfig(), defaultLibrary());
  JointTargets out;
  CpgOutput cpg;
  long allocations = 0;
  {
    NoAllocationScope armed;
    for (int k = 0; k < 300; ++k) controller.step(out, cpg);
    controller.requestGait(Gait::Wave, 0.0, 0.5);  // blending two gaits' forcing terms
    for (int k = 0; k < 100; ++k) controller.step(out, cpg);
    controller.requestGait(Gait::Ripple, 1.5, 0.5);  // three at once, new period
    controller.setStrideScale(0.7);
    for (int k = 0; k < 200; ++k) controller.step(out, cpg);
    controller.requestGait(Gait::Tripod, 0.3, 0.5);  // the fastest period: 4 DMP sub-steps a tick
    for (int k = 0; k < 200; ++k) controller.step(out, cpg);
    controller.setStrideScale(-1.0);  // through 0 on to the backward DMPs, and back
    for (int k = 0; k < 250; ++k) controller.step(out, cpg);
    controller.setStrideScale(1.0);
    for (int k = 0; k < 50; ++k) controller.step(out, cpg);
    controller.requestGait(Gait::Stand, 0.0, 0.0);
    for (int k = 0; k < 300; ++k) controller.step(out, cpg);
    allocations = g_allocations;
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(controller.time(), 13.9);
}

TEST(MotionRealTime, ApproximatorRealTimePredictionAllocatesNothing) {
  const FunctionApproximator& f = defaultLibrary().dmps(Gait::Tripod).joint(kHip).forcingTerm();
  double sum = 0;
  long allocations = 0;
  {
    NoAllocationScope armed;
    for (int k = 0; k < 1000; ++k) sum += f.predictRealTime(0.01 * k);
    allocations = g_allocations;
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

// The harness itself can fail: an allocation inside the armed scope is seen.
TEST(MotionRealTime, TheChecksCatchAnAllocation) {
  long allocations = 0;
  {
    NoAllocationScope armed;
    auto* p = new std::array<double, 4>{};
    allocations = g_allocations;
    delete p;
  }
  EXPECT_EQ(allocations, 1);
  EXPECT_DEATH(
      {
        NoAllocationScope armed;
        Eigen::VectorXd v(64);
        v.setZero();
      },
      "heap allocation is forbidden");
}

}  // namespace
}  // namespace hexapod::motion::test
