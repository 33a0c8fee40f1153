// Lock-step stepping is bit-for-bit repeatable: the same targets give the same
// states, and where the heap and the stack put the simulator's data does not
// change a bit of them (issue 13: an AVX-512 build diverged from the first
// control periods on, depending on the clone's path and the environment).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "hexapod/sim/simulation.hpp"
#include "layout_shift.hpp"

namespace hexapod::sim {
namespace {

// 1 s of hips swinging in anti-phase on the CVODE ground: touchdowns, slips
// and the full mobility computation every physics step.
std::vector<SimState> swingHips(const SimModel& model) {
  std::vector<SimState> out;
  Simulation sim(model);
  for (int k = 0; k < 100; ++k) {
    std::array<double, kNumJoints> q = model.stand_q, qd{};
    const double t = k * model.control_period_s;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double ph = 2 * M_PI * t + (leg % 2) * M_PI;
      q[hipIndex(leg)] += 0.2 * std::sin(ph);
      qd[hipIndex(leg)] = 0.2 * 2 * M_PI * std::cos(ph);
    }
    sim.setTargets(q, qd);
    sim.advance(model.steps_per_control);
    SimState s{};
    sim.snapshot(s);
    out.push_back(s);
  }
  return out;
}

// Index of the first state that differs in any physical field, or -1.
int firstDifference(const std::vector<SimState>& a, const std::vector<SimState>& b) {
  if (a.size() != b.size()) return 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const SimState &x = a[i], &y = b[i];
    if (std::memcmp(x.body_pos, y.body_pos, sizeof x.body_pos) || std::memcmp(x.body_quat, y.body_quat, sizeof x.body_quat) ||
        std::memcmp(x.body_vel, y.body_vel, sizeof x.body_vel) || std::memcmp(x.q, y.q, sizeof x.q) ||
        std::memcmp(x.qd, y.qd, sizeof x.qd) || std::memcmp(x.tau, y.tau, sizeof x.tau) ||
        std::memcmp(x.foot_pos, y.foot_pos, sizeof x.foot_pos) || std::memcmp(x.grf, y.grf, sizeof x.grf) ||
        std::memcmp(x.contact, y.contact, sizeof x.contact)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

TEST(Determinism, TwoRunsWithTheSameTargetsAreBitIdentical) {
  const SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  const auto a = swingHips(model);
  const auto b = swingHips(model);
  EXPECT_EQ(-1, firstDifference(a, b));
  // The run did something: the hips moved and feet were on the ground.
  EXPECT_GT(std::abs(a.back().q[hipIndex(0)] - model.stand_q[hipIndex(0)]) +
                std::abs(a[a.size() / 2].q[hipIndex(0)] - model.stand_q[hipIndex(0)]),
            1e-3);
  int touching = 0;
  for (const auto& s : a)
    for (bool c : s.contact) touching += c;
  EXPECT_GT(touching, 0);
}

// Before the fix, 4 of these 128 layouts differed from state 1 on, on an
// Intel Xeon with AVX-512 in a -march=native build.
TEST(Determinism, StatesAreBitIdenticalWhereverTheHeapAndStackPutTheData) {
  const SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  const auto reference = swingHips(model);
  int layouts = 0;
  test::forEachLayoutShift([&](int heap, int stack) {
    ++layouts;
    EXPECT_EQ(-1, firstDifference(reference, swingHips(model)))
        << "heap shifted by " << heap << " bytes, stack by " << stack << ": the first differing state";
  });
  EXPECT_EQ(layouts, (test::kHeapShiftEnd / test::kHeapShiftStep) * (test::kStackShiftEnd / test::kStackShiftStep));
}

// The project's N_Vector kernels (nvector_kernels.hpp) do SUNDIALS's serial
// kernels' arithmetic in the same order: the same states to the last bit as
// SUNDIALS's own kernels, with and without its fused operations.
TEST(Determinism, ProjectVectorKernelsGiveTheStatesOfSundialsOwn) {
  SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  const auto project = swingHips(model);
  model.vector_kernels = VectorKernels::SundialsFused;
  EXPECT_EQ(-1, firstDifference(project, swingHips(model)));
  model.vector_kernels = VectorKernels::Sundials;
  EXPECT_EQ(-1, firstDifference(project, swingHips(model)));
}

}  // namespace
}  // namespace hexapod::sim
