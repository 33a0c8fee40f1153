// Section 4.1's command interpolation: the zero-velocity cubic (Eq 4.1-4.2) is
// continuous in position only when a segment starts mid-way (C0); the Hermite
// cubic is continuous in position and velocity (C1). And the PD law's limit.
#include <gtest/gtest.h>

#include <cmath>

#include "hexapod/sim/interpolation.hpp"

namespace hexapod::sim {
namespace {

constexpr double T = 0.01;

TEST(Interpolation, BothCubicsHitTheirEndPoints) {
  for (Interpolation k : {Interpolation::ZeroVelocityCubic, Interpolation::Hermite}) {
    const CubicSegment s = makeSegment(k, 1.0, T, 0.2, 3.0, -0.1, -2.0);
    double q, qd;
    evaluate(s, 1.0, q, qd);
    EXPECT_DOUBLE_EQ(q, 0.2);
    EXPECT_NEAR(qd, k == Interpolation::Hermite ? 3.0 : 0.0, 1e-12);
    evaluate(s, 1.0 + T, q, qd);
    EXPECT_NEAR(q, -0.1, 1e-12);
    EXPECT_NEAR(qd, k == Interpolation::Hermite ? -2.0 : 0.0, 1e-9);
  }
}

// Runs a chain of segments taken at arbitrary times (as in real-time mode, where
// a target can arrive mid-segment) and returns the largest jump of position and
// of velocity across the switching instants.
struct Jumps {
  double q = 0, qd = 0;
};
Jumps chainJumps(Interpolation kind) {
  // Targets from a smooth trajectory, taken at uneven times.
  const double take[] = {0.0, 0.01, 0.016, 0.027, 0.041, 0.05, 0.058};
  CubicSegment seg = holdSegment(0.0, 0.0);
  Jumps j;
  for (double t : take) {
    double q_before, qd_before;
    evaluate(seg, t, q_before, qd_before);
    const double target_q = std::sin(20 * (t + T)), target_qd = 20 * std::cos(20 * (t + T));
    seg = makeSegment(kind, t, T, q_before, qd_before, target_q, target_qd);
    double q_after, qd_after;
    evaluate(seg, t, q_after, qd_after);
    j.q = std::max(j.q, std::abs(q_after - q_before));
    j.qd = std::max(j.qd, std::abs(qd_after - qd_before));
  }
  return j;
}

TEST(Interpolation, ZeroVelocityCubicIsC0) {
  const Jumps j = chainJumps(Interpolation::ZeroVelocityCubic);
  EXPECT_LT(j.q, 1e-12);   // position continuous
  EXPECT_GT(j.qd, 1.0);    // velocity jumps to zero at every mid-segment start (rad/s)
}

TEST(Interpolation, HermiteIsC1) {
  const Jumps j = chainJumps(Interpolation::Hermite);
  EXPECT_LT(j.q, 1e-12);
  EXPECT_LT(j.qd, 1e-9);
}

TEST(Interpolation, ZeroVelocityCubicStopsAtEverySample) {
  // Eq 4.1-4.2 "for simplicity": the joint stands still 100 times a second.
  CubicSegment seg = holdSegment(0.0, 0.0);
  for (int k = 0; k < 5; ++k) {
    const double t = k * T;
    double q, qd;
    evaluate(seg, t, q, qd);
    EXPECT_NEAR(qd, 0.0, 1e-12);
    seg = makeSegment(Interpolation::ZeroVelocityCubic, t, T, q, qd, 0.1 * (k + 1), 10.0);
  }
}

TEST(Interpolation, HermiteReproducesACubicExactly) {
  // A cubic trajectory sampled with its true velocity is interpolated exactly.
  auto f = [](double t) { return 1 + 2 * t - 30 * t * t + 400 * t * t * t; };
  auto df = [](double t) { return 2 - 60 * t + 1200 * t * t; };
  const CubicSegment s = makeSegment(Interpolation::Hermite, 0.0, T, f(0), df(0), f(T), df(T));
  for (double t = 0; t <= T; t += T / 7) {
    double q, qd;
    evaluate(s, t, q, qd);
    EXPECT_NEAR(q, f(t), 1e-12);
    EXPECT_NEAR(qd, df(t), 1e-9);
  }
}

// A late target: for one more period the joint goes on at the segment's end
// velocity (no stop), then it holds where that took it.
TEST(Interpolation, AfterTheEndTheCommandGoesOnAtItsEndVelocityForOnePeriodThenHolds) {
  const CubicSegment s = makeSegment(Interpolation::Hermite, 0.0, T, 0.0, 0.0, 0.5, 3.0);
  double q, qd;
  evaluate(s, 1.5 * T, q, qd);
  EXPECT_NEAR(q, 0.5 + 3.0 * 0.5 * T, 1e-12);
  EXPECT_NEAR(qd, 3.0, 1e-12);
  evaluate(s, 2 * T, q, qd);
  EXPECT_NEAR(q, 0.5 + 3.0 * T, 1e-12);
  EXPECT_NEAR(qd, 3.0, 1e-12);
  evaluate(s, 3 * T, q, qd);
  EXPECT_NEAR(q, 0.5 + 3.0 * T, 1e-12);
  EXPECT_EQ(qd, 0.0);
  // Continuous at the end: the cubic's last value and velocity.
  double q_end, qd_end;
  evaluate(s, T, q_end, qd_end);
  evaluate(s, T + 1e-6, q, qd);
  EXPECT_NEAR(q, q_end, 1e-5);
  EXPECT_NEAR(qd, qd_end, 1e-9);
  // A zero-velocity cubic ends at rest (to rounding), so it stays where it ended.
  const CubicSegment z = makeSegment(Interpolation::ZeroVelocityCubic, 0.0, T, 0.0, 0.0, 0.5, 3.0);
  evaluate(z, 1.5 * T, q, qd);
  EXPECT_NEAR(q, 0.5, 1e-12);
  EXPECT_NEAR(qd, 0.0, 1e-9);
}

TEST(PdLaw, TorqueIsClampedAtTheLimit) {
  EXPECT_DOUBLE_EQ(pdTorque(80, 2, 20, 0.1, 0, 0, 0), 8.0);
  EXPECT_DOUBLE_EQ(pdTorque(80, 2, 20, 1.0, 0, 0, 0), 20.0);
  EXPECT_DOUBLE_EQ(pdTorque(80, 2, 20, -1.0, 0, 0, 0), -20.0);
  EXPECT_DOUBLE_EQ(pdTorque(80, 2, 20, 0, 1.0, 0, 0.5), 1.0);
}

}  // namespace
}  // namespace hexapod::sim
