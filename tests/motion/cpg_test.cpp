// The coupled CPG (Eq 4.7-4.10, Table 4.1).
#include "hexapod/motion/cpg.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <random>

#include "hexapod/motion/gait_demo.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

TEST(Cpg, CouplingMatrixIsEq48) {
  const CouplingMatrix& c = couplingMatrix();
  for (int i = 0; i < kNumLegs; ++i) {
    for (int j = 0; j < kNumLegs; ++j) {
      const double expected = i == j ? 0.0 : ((i < 3) == (j < 3) ? 1.0 : -1.0);
      EXPECT_EQ(c[i][j], expected) << i << "," << j;
    }
  }
}

TEST(Cpg, EquilibriumPhasesAreFixedPointsOfEq410) {
  for (Gait gait : kWalkingGaits) {
    const LegArray alpha = gaitPhaseOffsets(gait);
    CpgState s{equilibriumPhases(alpha, 1.0)};
    LegArray rate{};
    const double tau = 0.2;
    stepCpg(CpgParams{}, alpha, tau, 0.01, s, rate);
    for (double r : rate) EXPECT_NEAR(r, 1.0 / tau, 1e-12) << gaitName(gait);
  }
}

// Simulates from a random start; returns the time after which every lag stays
// within 1 degree of Table 4.1 until t_end (infinity if it never settles).
double timeToConverge(Gait gait, const LegArray& start, double k, double dt, double t_end) {
  const LegArray alpha = gaitPhaseOffsets(gait);
  CpgParams params;
  params.coupling_k = k;
  CpgState s{start};
  LegArray rate{};
  double settled_since = 0;
  bool settled = maxLagError(s.phase, alpha) < 1.0 * kDeg;
  const long ticks = std::lround(t_end / dt);
  for (long n = 1; n <= ticks; ++n) {
    stepCpg(params, alpha, 1.0 / kTwoPi, dt, s, rate);
    const bool now = maxLagError(s.phase, alpha) < 1.0 * kDeg;
    if (now && !settled) settled_since = n * dt;
    settled = now;
  }
  return settled ? settled_since : std::numeric_limits<double>::infinity();
}

TEST(Cpg, HundredRandomStartsConvergeToTableFourOneLagsWithinOneDegree) {
  const Config& config = defaultConfig();
  const double dt = 1.0 / config.controller.rate_hz;
  for (Gait gait : kWalkingGaits) {
    std::mt19937 generator(2024 + static_cast<int>(gait));
    std::uniform_real_distribution<double> uniform(0.0, kTwoPi);
    std::vector<double> times;
    for (int run = 0; run < 100; ++run) {
      LegArray start{};
      for (double& p : start) p = uniform(generator);
      const double t = timeToConverge(gait, start, config.gait.coupling_k, dt, 20.0);
      EXPECT_TRUE(std::isfinite(t)) << gaitName(gait) << " run " << run;
      times.push_back(t);
    }
    std::sort(times.begin(), times.end());
    std::cout << "[ " << gaitName(gait) << " k=" << config.gait.coupling_k << ": time to 1 deg, median "
              << times[49] << " s, 95th " << times[94] << " s, max " << times[99] << " s ]\n";
    ::testing::Test::RecordProperty(std::string(gaitName(gait)) + "_max_converge_s", std::to_string(times[99]));
  }
}

TEST(Cpg, TripodFormsTwoAntiPhaseGroupsAndRippleFourQuarterCycleGroups) {
  const LegArray tri = equilibriumPhases(gaitPhaseOffsets(Gait::Tripod));
  // {fore-left, hind-left, middle-right} and {middle-left, fore-right, hind-right}.
  EXPECT_NEAR(wrappedDifference(tri[0], tri[2]), 0, 1e-12);
  EXPECT_NEAR(wrappedDifference(tri[0], tri[4]), 0, 1e-12);
  EXPECT_NEAR(wrappedDifference(tri[1], tri[3]), 0, 1e-12);
  EXPECT_NEAR(wrappedDifference(tri[1], tri[5]), 0, 1e-12);
  EXPECT_NEAR(std::abs(wrappedDifference(tri[0], tri[1])), kPi, 1e-12);
  const LegArray rip = equilibriumPhases(gaitPhaseOffsets(Gait::Ripple));
  std::vector<double> distinct;
  for (double p : rip) {
    if (std::none_of(distinct.begin(), distinct.end(), [p](double d) { return std::abs(wrappedDifference(p, d)) < 1e-9; }))
      distinct.push_back(p);
  }
  ASSERT_EQ(distinct.size(), 4u);
  std::sort(distinct.begin(), distinct.end());
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(wrappedDifference(distinct[(i + 1) % 4], distinct[i]), kPi / 2, 1e-9);
}

// Touchdown is phase 0 (the wrap). With Table 4.1's offsets each side's fore
// leg touches down first, then the middle, then the hind leg, 1/6 cycle apart:
// the wave runs from front to back.
TEST(Cpg, WaveGaitRunsFrontToBack) {
  const LegArray alpha = gaitPhaseOffsets(Gait::Wave);
  CpgState s{equilibriumPhases(alpha, 0.3)};
  LegArray rate{};
  const double dt = 0.001, tau = 1.0 / kTwoPi;  // 1 s period
  std::array<double, kNumLegs> touchdown{};
  touchdown.fill(-1);
  for (int n = 1; n <= 1000; ++n) {
    const LegArray before = s.phase;
    stepCpg(CpgParams{}, alpha, tau, dt, s, rate);
    for (int i = 0; i < kNumLegs; ++i) {
      if (s.phase[i] < before[i] && touchdown[i] < 0) touchdown[i] = n * dt;  // wrapped: touchdown
    }
  }
  for (int side : {0, 3}) {
    const double fore = touchdown[side], middle = touchdown[side + 1], hind = touchdown[side + 2];
    auto later = [](double a, double b) { return std::fmod(b - a + 1.0, 1.0); };  // in cycles
    EXPECT_NEAR(later(fore, middle), 1.0 / 6.0, 2e-3) << "side " << side;
    EXPECT_NEAR(later(middle, hind), 1.0 / 6.0, 2e-3) << "side " << side;
  }
}

TEST(Cpg, AZeroFeedbackRateLeavesEq410BitForBit) {
  // The feedback overload with nothing to add is the thesis's CPG exactly.
  CpgParams params;
  const LegArray alpha = gaitPhaseOffsets(Gait::Wave);
  CpgState a, b;
  a.phase = {0.1, 1.2, 2.3, 3.4, 4.5, 5.6};
  b = a;
  LegArray rate_a{}, rate_b{}, zero{};
  for (int k = 0; k < 1000; ++k) {
    stepCpg(params, alpha, 1.0 / kTwoPi, 0.01, a, rate_a);
    stepCpg(params, alpha, 1.0 / kTwoPi, 0.01, b, rate_b, zero);
    ASSERT_EQ(a.phase, b.phase);
    ASSERT_EQ(rate_a, rate_b);
  }
  LegArray push{};
  push[2] = 1.0;
  stepCpg(params, alpha, 1.0 / kTwoPi, 0.01, b, rate_b, push);
  stepCpg(params, alpha, 1.0 / kTwoPi, 0.01, a, rate_a);
  EXPECT_NEAR(wrappedDifference(b.phase[2], a.phase[2]), 0.01, 1e-12);
  EXPECT_EQ(rate_b[2], rate_a[2] + 1.0);
}

}  // namespace
}  // namespace hexapod::motion::test
