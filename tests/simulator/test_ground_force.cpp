// The ground-force unit on its own (no ODE): a point mass dropped on Table
// 2.2's spring-damper, against the closed form; the explicit force at the same
// step diverging; touchdown located inside the step; Coulomb re-anchoring.
#include <gtest/gtest.h>

#include <cmath>

#include "hexapod/config.hpp"
#include "hexapod/sim/ground_force.hpp"
#include "hexapod/sim/sim_model.hpp"

namespace hexapod::sim {
namespace {

constexpr double kG = 9.81;

GroundParams thesisGround(bool clamp = true) {
  const Config c = loadConfig(defaultConfigPath());
  GroundParams g = c.ground;
  g.clamp_normal = clamp;
  return g;
}

// m z'' = -k z - b z' - m g below ground, free fall above, from rest at z0.
struct DropClosedForm {
  double m, k, b, z0, g;
  double t_td, v_td, z_eq, r1, r2, c1, c2;
  DropClosedForm(double m_, double k_, double b_, double z0_, double g_ = kG) : m(m_), k(k_), b(b_), z0(z0_), g(g_) {
    t_td = std::sqrt(2 * z0 / g);
    v_td = -g * t_td;
    z_eq = -m * g / k;
    const double disc = std::sqrt(b * b - 4 * m * k);  // overdamped at Table 2.2's gains
    r1 = (-b + disc) / (2 * m);
    r2 = (-b - disc) / (2 * m);
    // z(0) = 0 -> c1 + c2 = -z_eq; z'(0) = v_td -> r1 c1 + r2 c2 = v_td.
    c2 = (v_td + r1 * z_eq) / (r2 - r1);
    c1 = -z_eq - c2;
  }
  double z(double t) const {
    if (t < t_td) return z0 - 0.5 * g * t * t;
    const double s = t - t_td;
    return z_eq + c1 * std::exp(r1 * s) + c2 * std::exp(r2 * s);
  }
};

GroundProblem pointMass(double m) {
  GroundProblem p;
  p.num_feet = 1;
  for (int a = 0; a < 3; ++a) p.A(a, a) = 1.0 / m;
  p.accel_ext[2] = -kG;
  return p;
}

// A foot's share of the robot: (2 + 12 * 0.5) kg / 6.
constexpr double kFootMass = 8.0 / 6.0;

// Drops the foot-sized mass from 5 cm for 1 s in steps of h; the largest
// error against the closed form over the largest penetration.
double dropError(double h) {
  const GroundParams g = thesisGround();
  const double z0 = 0.05;
  DropClosedForm exact(kFootMass, g.ky_n_per_m, g.by_n_s_per_m, z0);
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(kFootMass);
  prob.feet[0].p[2] = z0;
  std::array<FootContact, kMaxFeet> contacts{};
  GroundResult res;
  double max_err = 0, max_pen = 0;
  const int n = static_cast<int>(std::lround(1.0 / h));
  for (int step = 1; step <= n; ++step) {
    integ.integrate(prob, h, contacts, res);
    prob.feet[0] = res.end_state[0];  // re-initialised from its own state every step, as in the simulator
    const double t = step * h;
    max_err = std::max(max_err, std::abs(prob.feet[0].p[2] - exact.z(t)));
    max_pen = std::max(max_pen, -exact.z(t));
  }
  EXPECT_EQ(integ.stats().touchdowns, 1);
  EXPECT_EQ(integ.stats().cvode_failures, 0);
  std::printf("drop test at %.4g ms: max |z - z_exact| = %.3g m, max penetration %.3g m, ratio %.3g\n", 1e3 * h,
              max_err, max_pen, max_err / max_pen);
  return max_err / max_pen;
}

// The simulator's split: the ground model gives the end velocity, and the
// rigid-body step moves the foot by h v_end (ODE's first-order update). The
// foot-sized mass dropped from 5 cm lands at 1 m/s; over 1 s in steps of h,
// the touchdowns the ground model counts, with or without the splitting's
// offset carried from step to step (GroundResult::height_offset_m), and the
// height it comes to rest at.
struct SplitDrop {
  int64_t touchdowns = 0;
  double rest_height = 0;
};

SplitDrop dropAsTheSimulatorSplitsIt(double h, bool carry_offset) {
  const GroundParams g = thesisGround();
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(kFootMass);
  prob.feet[0].p[2] = 0.05;
  std::array<FootContact, kMaxFeet> contacts{};
  GroundResult res;
  const int n = static_cast<int>(std::lround(1.0 / h));
  for (int step = 0; step < n; ++step) {
    integ.integrate(prob, h, contacts, res);
    for (int a = 0; a < 3; ++a) {
      prob.feet[0].v[a] = res.end_state[0].v[a];
      prob.feet[0].p[a] += h * prob.feet[0].v[a];
    }
    if (carry_offset) contacts[0].height_offset_m = res.height_offset_m[0];
  }
  return {integ.stats().touchdowns + integ.stats().late_touchdowns, prob.feet[0].p[2] + contacts[0].height_offset_m};
}

TEST(GroundForceSplitting, ALandingFootMovedByTheRigidBodysUpdateTouchesDownOnceWithTheOffsetCarried) {
  const GroundParams g = thesisGround();
  const DropClosedForm exact(kFootMass, g.ky_n_per_m, g.by_n_s_per_m, 0.05);
  const double rest = exact.z(1.0);  // still creeping down: the slow mode by / ky is 0.7 s
  for (double h : {0.005, 0.0025}) {
    const SplitDrop carried = dropAsTheSimulatorSplitsIt(h, true);
    const SplitDrop dropped = dropAsTheSimulatorSplitsIt(h, false);
    std::printf("split drop at %.4g ms: %lld touchdowns with the offset carried (rest %.4g m), %lld without (rest "
                "%.4g m); closed form %.4g m\n", 1e3 * h, static_cast<long long>(carried.touchdowns), carried.rest_height,
                static_cast<long long>(dropped.touchdowns), dropped.rest_height, rest);
    EXPECT_EQ(carried.touchdowns, 1) << h;
    EXPECT_NEAR(carried.rest_height, rest, 0.02 * std::abs(rest)) << h;
    // Built to fail: without the offset the foot is left above the ground it
    // landed in, released, and lands again.
    EXPECT_GT(dropped.touchdowns, 1) << h;
  }
}

TEST(GroundForceDrop, MatchesClosedFormDampedSpringWithin1PercentOver1sAt1ms) {
  const double ratio = dropError(1e-3);
  // Error relative to the largest penetration (mm), far stricter than the drop height.
  RecordProperty("max_error_over_max_penetration", std::to_string(ratio));
  EXPECT_LT(ratio, 0.01);
}

TEST(GroundForceDrop, MatchesClosedFormDampedSpringWithin1PercentOver1sAtTheConfiguredStep) {
  const double h = loadConfig(defaultConfigPath()).simulator.physics_dt_s;
  const double ratio = dropError(h);
  RecordProperty("physics_dt_s", std::to_string(h));
  RecordProperty("max_error_over_max_penetration", std::to_string(ratio));
  EXPECT_LT(ratio, 0.01);
}

// On a slope (terrain.kind slope, docs/terrain.md) the simulator works in the
// slope's frame, where gravity tilts: the same drop along the surface normal
// follows the closed form with g cos(slope), and the tangential spring comes
// to rest holding the mass's weight along the slope, m g sin(slope) / kx from
// the touchdown point.
TEST(GroundForceDrop, OnASlopeTheClosedFormIsRotatedToTheSurfaceNormal) {
  Config c = loadConfig(defaultConfigPath());
  c.terrain.kind = TerrainKind::Slope;
  c.terrain.slope_pitch_deg = 10.0;
  c.simulator.gravity_m_per_s2 = kG;
  const std::array<double, 3> gs = SimModel::fromConfig(c).gravity;
  const double slope = 10.0 * 3.14159265358979323846 / 180.0;
  ASSERT_NEAR(gs[0], -kG * std::sin(slope), 1e-12);
  ASSERT_NEAR(gs[2], -kG * std::cos(slope), 1e-12);
  const GroundParams g = thesisGround();
  const double z0 = 0.05, h = c.simulator.physics_dt_s;
  DropClosedForm exact(kFootMass, g.ky_n_per_m, g.by_n_s_per_m, z0, -gs[2]);
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(kFootMass);
  for (int a = 0; a < 3; ++a) prob.accel_ext[a] = gs[a];
  prob.feet[0].p[2] = z0;
  std::array<FootContact, kMaxFeet> contacts{};
  GroundResult res;
  double max_err = 0, max_pen = 0;
  // 4 s: the tangential spring-damper's slow mode, kx / bx = 2 per second, has settled to 0.04 %.
  const int n = static_cast<int>(std::lround(4.0 / h));
  for (int step = 1; step <= n; ++step) {
    integ.integrate(prob, h, contacts, res);
    prob.feet[0] = res.end_state[0];
    max_err = std::max(max_err, std::abs(prob.feet[0].p[2] - exact.z(step * h)));
    max_pen = std::max(max_pen, -exact.z(step * h));
  }
  const double along = prob.feet[0].p[0] - contacts[0].anchor[0];
  const double along_expected = kFootMass * gs[0] / g.kx_n_per_m;  // the spring holds the weight along the slope
  std::printf("drop on a 10 degree slope at %.4g ms: normal error %.3g of the penetration; rest %.5g m along the "
              "slope from the touchdown point vs m g sin / kx %.5g m\n", 1e3 * h, max_err / max_pen, along,
              along_expected);
  EXPECT_LT(max_err / max_pen, 0.01);
  EXPECT_NEAR(along, along_expected, 0.01 * std::abs(along_expected));
  EXPECT_TRUE(contacts[0].anchored);
  EXPECT_EQ(integ.stats().cvode_failures, 0);
}

TEST(GroundForceDrop, ImpulseAveragedForceReproducesTheMomentumChange) {
  const GroundParams g = thesisGround();
  const double h = 1e-3;
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(kFootMass);
  prob.feet[0].p[2] = -0.001;
  prob.feet[0].v[2] = -0.3;
  std::array<FootContact, kMaxFeet> contacts{};
  contacts[0].anchored = true;
  GroundResult res;
  integ.integrate(prob, h, contacts, res);
  // m dv = (F_mean - m g) h: what ODE will see with the averaged force.
  const double dv = res.end_state[0].v[2] - prob.feet[0].v[2];
  // Gauss quadrature on CVODE's interpolant: consistent to the integration tolerance.
  EXPECT_NEAR(kFootMass * dv, (res.mean_force[2] - kFootMass * kG) * h, 5e-4 * std::abs(kFootMass * dv));
}

// The same drop with the force evaluated at the step's start (symplectic Euler).
// In contact the velocity error is multiplied by |1 - b h / m| every step:
// b h / m = 2.06 at 1 ms (unstable), 1.03 at 0.5 ms (stable). The thesis's
// unclamped law; contact ends when z >= 0, so the unstable run cannot grow
// without bound: it is thrown off the ground, which the exact solution never is.
struct ExplicitRun {
  double max_err = 0;     // m
  double max_rebound = 0; // m, height reached after the first touchdown
};
ExplicitRun runExplicit(const GroundParams& g, double m, double h, const DropClosedForm& exact) {
  GroundProblem prob = pointMass(m);
  prob.feet[0].p[2] = exact.z0;
  std::array<FootContact, kMaxFeet> contacts{};
  GroundResult res;
  ExplicitRun out;
  bool touched = false;
  const int steps = static_cast<int>(std::lround(1.0 / h));
  for (int step = 1; step <= steps; ++step) {
    explicitGroundForce(g, prob, contacts, res);
    FootPointState& s = prob.feet[0];
    s.v[2] += h * (res.mean_force[2] / m - kG);
    s.p[2] += h * s.v[2];
    touched = touched || s.p[2] < 0;
    if (touched) out.max_rebound = std::max(out.max_rebound, s.p[2]);
    out.max_err = std::max(out.max_err, std::abs(s.p[2] - exact.z(step * h)));
  }
  return out;
}

TEST(GroundForceExplicit, DivergesAt1msWhereCvodeIsStable) {
  const GroundParams g = thesisGround(/*clamp=*/false);
  const double h = 1e-3, z0 = 0.05, m = kFootMass;
  ASSERT_GT(g.by_n_s_per_m * h / m, 2.0);
  DropClosedForm exact(m, g.ky_n_per_m, g.by_n_s_per_m, z0);
  const double pen = -exact.z_eq;

  const ExplicitRun bad = runExplicit(g, m, h, exact);
  const ExplicitRun fine = runExplicit(g, m, h / 2, exact);  // below the limit 2 m / b

  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(m);
  prob.feet[0].p[2] = z0;
  std::array<FootContact, kMaxFeet> contacts{};
  GroundResult res;
  double stiff_err = 0, stiff_rebound = -1;
  for (int step = 1; step <= 1000; ++step) {
    integ.integrate(prob, h, contacts, res);
    prob.feet[0] = res.end_state[0];
    stiff_err = std::max(stiff_err, std::abs(prob.feet[0].p[2] - exact.z(step * h)));
    if (integ.stats().touchdowns > 0) stiff_rebound = std::max(stiff_rebound, prob.feet[0].p[2]);
  }
  std::printf("explicit 1 ms: error %.3g x penetration, rebound %.3g m; explicit 0.5 ms: %.3g x; "
              "CVODE 1 ms: %.3g x, rebound %.3g m\n",
              bad.max_err / pen, bad.max_rebound, fine.max_err / pen, stiff_err / pen, stiff_rebound);
  EXPECT_GT(bad.max_err, 10 * pen);      // unstable: thrown off, far from the solution
  EXPECT_GT(bad.max_rebound, 1e-3);      // the exact solution never leaves the ground
  EXPECT_LT(fine.max_rebound, 1e-6);     // half the step: stable, stays down
  EXPECT_LT(stiff_err, 0.01 * pen);      // CVODE at the unstable step: within 1%
  EXPECT_LT(stiff_rebound, 1e-9);
}

TEST(GroundForceEvents, TouchdownIsLocatedInsideTheStepAndAnchored) {
  const GroundParams g = thesisGround();
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(kFootMass);
  prob.accel_ext[2] = 0;
  prob.feet[0].p[0] = 0.1;
  prob.feet[0].p[2] = 0.0004;  // reaches z = 0 at t = 0.4 ms at 1 m/s
  prob.feet[0].v[0] = 0.5;
  prob.feet[0].v[2] = -1.0;
  std::array<FootContact, kMaxFeet> contacts{};
  GroundResult res;
  integ.integrate(prob, 1e-3, contacts, res);
  ASSERT_TRUE(contacts[0].anchored);
  EXPECT_EQ(integ.stats().touchdowns, 1);
  // Anchored where the foot crossed z = 0: x = 0.1 + 0.5 * 0.4 ms.
  EXPECT_NEAR(contacts[0].anchor[0], 0.1 + 0.5 * 0.0004, 1e-7);
  // Only 0.6 ms of the step is in contact: the averaged normal force is below
  // what a whole step of contact from z = 0 would give.
  EXPECT_GT(res.mean_force[2], 0);
}

TEST(GroundForceEvents, LiftOffReleasesTheAnchor) {
  const GroundParams g = thesisGround();
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(0.1);
  prob.accel_ext[2] = 0;
  prob.feet[0].p[2] = -1e-5;
  prob.feet[0].v[2] = 2.0;  // rising fast: the clamped normal force is zero
  std::array<FootContact, kMaxFeet> contacts{};
  contacts[0].anchored = true;
  GroundResult res;
  integ.integrate(prob, 1e-3, contacts, res);
  EXPECT_FALSE(contacts[0].anchored);
  EXPECT_EQ(integ.stats().liftoffs, 1);
  EXPECT_GE(res.mean_force[2], 0.0);  // never pulls
}

TEST(GroundForceLaw, TangentialSpringActsInXAndYAndNormalIsClamped) {
  const GroundParams g = thesisGround();
  FootContact c;
  c.anchored = true;
  const double p[3] = {0.01, -0.02, -0.001}, v[3] = {0, 0, 0};
  double f[3];
  groundForce(g, c, p, v, f);
  EXPECT_DOUBLE_EQ(f[0], -g.kx_n_per_m * 0.01);
  EXPECT_DOUBLE_EQ(f[1], g.kx_n_per_m * 0.02);
  EXPECT_DOUBLE_EQ(f[2], g.ky_n_per_m * 0.001);
  const double v_up[3] = {0, 0, 1.0};  // -by vz dominates: would pull
  groundForce(g, c, p, v_up, f);
  EXPECT_EQ(f[2], 0.0);
  GroundParams thesis = g;
  thesis.clamp_normal = false;
  groundForce(thesis, c, p, v_up, f);
  EXPECT_LT(f[2], 0.0);  // the document's exact form pulls
}

TEST(GroundForceCoulomb, SlidingFootIsLimitedAndReAnchored) {
  GroundParams g = thesisGround();
  g.mu = 0.5;
  GroundForceIntegrator integ(g, 1);
  GroundProblem prob = pointMass(kFootMass);
  prob.accel_ext[2] = -kG;
  prob.accel_ext[0] = 20.0;  // a strong push along x
  prob.feet[0].p[2] = -kFootMass * kG / g.ky_n_per_m;
  std::array<FootContact, kMaxFeet> contacts{};
  contacts[0].anchored = true;
  GroundResult res;
  for (int i = 0; i < 200; ++i) {
    integ.integrate(prob, 1e-3, contacts, res);
    prob.feet[0] = res.end_state[0];
    ASSERT_LE(std::abs(res.end_force[0]), g.mu * res.end_force[2] + 1e-9);
  }
  EXPECT_GT(integ.stats().slips, 0);
  EXPECT_GT(prob.feet[0].p[0], 0.01);  // it slid
  // The anchor follows the foot: the spring stays on the friction cone.
  EXPECT_LE(g.kx_n_per_m * std::abs(prob.feet[0].p[0] - contacts[0].anchor[0]),
            g.mu * std::max(res.end_force[2], 0.0) * 1.0001 + 1e-9);
}

}  // namespace
}  // namespace hexapod::sim
