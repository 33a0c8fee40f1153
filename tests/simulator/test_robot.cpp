// The thesis robot in ODE: the model matches the shared kinematics; it stands
// on the CVODE ground force with the right load and penetration; ODE's own soft
// contact with the same k and b agrees; PD tracking meets its spec.
// (Bit-for-bit repeatability: test_determinism.cpp.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "hexapod/kinematics.hpp"
#include "hexapod/sim/simulation.hpp"

namespace hexapod::sim {
namespace {

Config defaultConfig() { return loadConfig(defaultConfigPath()); }

struct StandResult {
  double force_sum = 0;       // N, sum of the normal forces
  double mean_pen = 0;        // m
  double max_pen_err = 0;     // relative: |pen_i - F_i / Ky| / (F_i / Ky)
  double z_range = 0;         // m, body height range over the last 0.5 s
  double z_end = 0;
  int64_t late_touchdowns = 0, failures = 0;
};

StandResult stand(const Config& cfg, double seconds) {
  const SimModel model = SimModel::fromConfig(cfg);
  Simulation sim(model);
  const int n = static_cast<int>(std::lround(seconds / model.physics_dt_s));
  const int tail = static_cast<int>(std::lround(0.5 / model.physics_dt_s));
  double zmin = 1e9, zmax = -1e9;
  SimState s;
  for (int i = 0; i < n; ++i) {
    sim.step();
    if (i >= n - tail) {
      sim.snapshot(s);
      zmin = std::min(zmin, s.body_pos[2]);
      zmax = std::max(zmax, s.body_pos[2]);
    }
  }
  sim.snapshot(s);
  StandResult r;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double fz = s.grf[leg][2], pen = -s.foot_pos[leg][2];
    r.force_sum += fz;
    r.mean_pen += pen / kNumLegs;
    const double expected = fz / cfg.ground.ky_n_per_m;
    r.max_pen_err = std::max(r.max_pen_err, std::abs(pen - expected) / expected);
  }
  r.z_range = zmax - zmin;
  r.z_end = s.body_pos[2];
  r.late_touchdowns = sim.groundStats().late_touchdowns;
  r.failures = sim.groundStats().cvode_failures;
  return r;
}

TEST(RobotModel, FeetOfTheOdeModelMatchTheSharedKinematics) {
  const Config cfg = defaultConfig();
  const SimModel model = SimModel::fromConfig(cfg);
  SimWorld world(model);
  const LegGeometry geo = LegGeometry::fromConfig(cfg.robot);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> hip(cfg.robot.hip_min_rad, cfg.robot.hip_max_rad);
  std::uniform_real_distribution<double> knee(cfg.robot.knee_min_rad, cfg.robot.knee_max_rad);
  for (int trial = 0; trial < 20; ++trial) {
    std::array<double, kNumJoints> q;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      q[hipIndex(leg)] = hip(rng);
      q[kneeIndex(leg)] = knee(rng);
    }
    const double body_z = 0.5;
    world.setPose(body_z, q);
    std::array<double, kNumJoints> q_ode, qd_ode;
    world.jointState(q_ode, qd_ode);
    for (int leg = 0; leg < kNumLegs; ++leg) {
      EXPECT_NEAR(q_ode[hipIndex(leg)], q[hipIndex(leg)], 1e-9);   // ODE's hinge angle = the project's angle
      EXPECT_NEAR(q_ode[kneeIndex(leg)], q[kneeIndex(leg)], 1e-9);
      const FootPoint fk = forwardKinematics(geo, {q[hipIndex(leg)], q[kneeIndex(leg)]});
      FootPointState foot;
      world.footState(leg, foot);
      const auto& hb = model.hip_body_m[leg];
      EXPECT_NEAR(foot.p[0], hb[0] + fk.x, 1e-9);
      EXPECT_NEAR(foot.p[1], hb[1], 1e-9);
      EXPECT_NEAR(foot.p[2], body_z + hb[2] + fk.z, 1e-9);
    }
  }
}

TEST(RobotModel, StartsStandingWithTheFeetOnTheGround) {
  const Config cfg = defaultConfig();
  const SimModel model = SimModel::fromConfig(cfg);
  SimWorld world(model);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    FootPointState foot;
    world.footState(leg, foot);
    EXPECT_NEAR(foot.p[0], model.hip_body_m[leg][0], 1e-12);  // straight below the hip
    EXPECT_NEAR(foot.p[2], cfg.simulator.initial_drop_m, 1e-12);
  }
}

TEST(RobotModel, MobilityOfAFreeFootIsTheInverseOfItsMass) {
  // Body welded, every joint at 0 (both links straight down). The hinges turn
  // about y, so a foot cannot move along y, and at the straight knee it cannot
  // move along z either (both links' lever arms are vertical): zero mobility.
  // Along x the foot is the tip of a two-link pendulum, and its mobility is
  // the inverse of its effective mass, G M^-1 G^T, from the closed-form 2x2
  // joint mass matrix of two uniform boxes (centres at mid-length, inertia
  // m (w^2 + l^2) / 12 about the hinge axis) and the foot's joint columns
  // G = (l1 + l2, l2). No foot moves under a force on another (welded base).
  const Config cfg = defaultConfig();
  const SimModel model = SimModel::fromConfig(cfg);
  WorldOptions opt;
  opt.fixed_base = true;
  SimWorld world(model, opt);
  // The knee 1e-10 rad off its stop at 0, which would hold it
  // (SimWorld::jointOnStop): its x-z coupling, linear in that angle, stays
  // under the 1e-9 below.
  std::array<double, kNumJoints> q{};
  for (int leg = 0; leg < kNumLegs; ++leg) q[kneeIndex(leg)] = cfg.robot.knee_max_rad - 1e-10;
  world.setPose(1.0, q);
  for (int j = 0; j < kNumJoints; ++j) ASSERT_FALSE(world.jointOnStop(j)) << "joint " << j;
  GroundProblem p;
  world.footMobility({}, p);

  const BoxLink& thigh = cfg.robot.thigh;
  const BoxLink& shank = cfg.robot.shank;
  const double l1 = thigh.length_m, l2 = shank.length_m, c1 = 0.5 * l1, c2 = 0.5 * l2;
  const double i1 = thigh.mass_kg * (thigh.width_m * thigh.width_m + l1 * l1) / 12;
  const double i2 = shank.mass_kg * (shank.width_m * shank.width_m + l2 * l2) / 12;
  const double m11 = i1 + thigh.mass_kg * c1 * c1 + i2 + shank.mass_kg * (l1 + c2) * (l1 + c2);
  const double m12 = i2 + shank.mass_kg * c2 * (l1 + c2);
  const double m22 = i2 + shank.mass_kg * c2 * c2;
  const double g1 = l1 + l2, g2 = l2;
  const double det = m11 * m22 - m12 * m12;
  const double mobility_x = (g1 * g1 * m22 - 2 * g1 * g2 * m12 + g2 * g2 * m11) / det;  // G M^-1 G^T
  std::printf("free foot, straight leg: x mobility %.9g 1/kg (closed form %.9g, effective mass %.4g kg)\n",
              p.A(0, 0), mobility_x, 1 / mobility_x);

  ASSERT_EQ(p.num_feet, kNumLegs);
  const double scale = mobility_x;  // the largest entry: the zeros are judged against it
  for (int i = 0; i < kNumLegs; ++i) {
    for (int j = 0; j < kNumLegs; ++j) {
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          const double expected = (i == j && a == 0 && b == 0) ? mobility_x : 0.0;
          EXPECT_NEAR(p.A(3 * i + a, 3 * j + b), expected, 1e-9 * scale)
              << "foot " << i << " axis " << a << " per force on foot " << j << " axis " << b;
        }
      }
    }
  }
}

TEST(RobotStanding, SettlesWithWeightOnTheFeetAndPenetrationLoadOverKy) {
  const Config cfg = defaultConfig();
  const SimModel model = SimModel::fromConfig(cfg);
  const StandResult r = stand(cfg, 5.0);  // the slow mode by/ky = 0.7 s: 7 time constants
  const double weight = model.total_mass_kg * cfg.simulator.gravity_m_per_s2;
  const double pen_expected = weight / kNumLegs / cfg.ground.ky_n_per_m;
  std::printf("standing (CVODE): force sum %.5f N vs weight %.5f N (%.3g%%); mean penetration %.6g m vs "
              "W/6/Ky %.6g m (%.3g%%); per-foot pen vs own load/Ky max %.3g%%; body z range %.3g m\n",
              r.force_sum, weight, 100 * (r.force_sum / weight - 1), r.mean_pen, pen_expected,
              100 * (r.mean_pen / pen_expected - 1), 100 * r.max_pen_err, r.z_range);
  EXPECT_NEAR(r.force_sum, weight, 0.01 * weight);
  EXPECT_NEAR(r.mean_pen, pen_expected, 0.05 * pen_expected);
  EXPECT_LT(r.max_pen_err, 0.05);
  EXPECT_LT(r.z_range, 1e-5);  // steady: under 10 um over the last 0.5 s
  EXPECT_EQ(r.failures, 0);
}

// On a slope (terrain.kind slope, docs/terrain.md): the simulator works in the
// slope's frame, where gravity tilts. Standing, the feet carry the whole
// weight, the closed form rotated to the surface normal: along the normal
// m g cos(pitch) cos(roll), along the slope the rest of m g, and each foot
// sinks its share of the normal load over Ky.
struct Slope {
  double pitch_deg, roll_deg;
};

class RobotStandingOnASlope : public ::testing::TestWithParam<Slope> {};

TEST_P(RobotStandingOnASlope, CarriesTheWeightRotatedToTheSurfaceNormal) {
  Config cfg = defaultConfig();
  cfg.terrain.kind = TerrainKind::Slope;
  cfg.terrain.slope_pitch_deg = GetParam().pitch_deg;
  cfg.terrain.slope_roll_deg = GetParam().roll_deg;
  const SimModel model = SimModel::fromConfig(cfg);
  Simulation sim(model);
  sim.advance(static_cast<int>(std::lround(5.0 / model.physics_dt_s)));
  SimState s;
  sim.snapshot(s);
  const double p = GetParam().pitch_deg * 3.14159265358979323846 / 180.0;
  const double r = GetParam().roll_deg * 3.14159265358979323846 / 180.0;
  const double weight = model.total_mass_kg * cfg.simulator.gravity_m_per_s2;
  const double expected[3] = {weight * std::sin(p), weight * std::cos(p) * std::sin(r),
                              weight * std::cos(p) * std::cos(r)};
  double force[3] = {0, 0, 0}, pen = 0;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    for (int a = 0; a < 3; ++a) force[a] += s.grf[leg][a];
    pen -= s.foot_pos[leg][2] / kNumLegs;
  }
  const double pen_expected = expected[2] / kNumLegs / cfg.ground.ky_n_per_m;
  std::printf("standing on a slope of pitch %.1f, roll %.1f deg: feet carry (%.4f, %.4f, %.4f) N vs (%.4f, %.4f, "
              "%.4f) N; mean penetration %.6g m vs the normal load / 6 / Ky %.6g m\n",
              GetParam().pitch_deg, GetParam().roll_deg, force[0], force[1], force[2], expected[0], expected[1],
              expected[2], pen, pen_expected);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(force[a], expected[a], 0.01 * weight) << "axis " << a;
  EXPECT_NEAR(pen, pen_expected, 0.05 * pen_expected);
  EXPECT_FALSE(sim.fallStats().fell());
  EXPECT_EQ(sim.groundStats().cvode_failures, 0);
}

INSTANTIATE_TEST_SUITE_P(Slopes, RobotStandingOnASlope,
                         ::testing::Values(Slope{10.0, 0.0}, Slope{-10.0, 0.0}, Slope{0.0, 10.0}, Slope{10.0, -5.0}));

TEST(RobotStanding, OdeSoftContactWithTheSameKAndBGivesTheSamePenetration) {
  Config cfg = defaultConfig();
  const StandResult cvode = stand(cfg, 3.0);
  cfg.ground.model = "ode_soft_contact";
  const SimModel model = SimModel::fromConfig(cfg);
  const StandResult ode = stand(cfg, 3.0);
  const double weight = model.total_mass_kg * cfg.simulator.gravity_m_per_s2;
  const double pen_expected = weight / kNumLegs / cfg.ground.ky_n_per_m;
  std::printf("standing (ODE soft contact, ERP/CFM from k, b): mean penetration %.6g m vs W/6/Ky %.6g m "
              "(%.3g%%), vs CVODE %.6g m (%.3g%%); force sum %.5f N\n",
              ode.mean_pen, pen_expected, 100 * (ode.mean_pen / pen_expected - 1), cvode.mean_pen,
              100 * (ode.mean_pen / cvode.mean_pen - 1), ode.force_sum);
  EXPECT_NEAR(ode.mean_pen, pen_expected, 0.05 * pen_expected);
  EXPECT_NEAR(ode.mean_pen, cvode.mean_pen, 0.05 * cvode.mean_pen);
}

TEST(RobotStanding, ExplicitGroundForceAt1msDoesNotStand) {
  // The same robot with the force at the step start: the stiff damper makes
  // the feet chatter and the body does not settle, where CVODE is steady.
  Config cfg = defaultConfig();
  cfg.simulator.physics_dt_s = 0.001;  // the name's step, whatever the configured one
  Config cvode = cfg;
  cfg.ground.model = "explicit";
  const StandResult r = stand(cfg, 2.0);
  const StandResult ok = stand(cvode, 2.0);
  std::printf("standing (explicit force at 1 ms): body z range over the last 0.5 s %.3g m (CVODE %.3g m), "
              "z end %.4g m\n", r.z_range, ok.z_range, r.z_end);
  EXPECT_TRUE(!std::isfinite(r.z_range) || r.z_range > 100 * ok.z_range);
}

// PD step response of one hip, body welded in the air, through the configured
// interpolation: the hip's angle after every physics step, and the figures of
// the spec (docs/simulator.md): 10-90 % rise <= 40 ms, overshoot <= 15 %,
// within 5 % of the step around the target from 0.25 s on, steady-state error
// <= 0.01 rad (gravity on a PD without integral action leaves about 3 % of
// this step).
struct StepResponse {
  std::vector<double> t, q;  // s, rad: after each physics step
  double rise = -1, overshoot = 0, settling = 0, steady_error = 0;
  double final_range = 0;    // rad, the hip's range over the last 0.1 s
  double knee_final_range = 0;  // rad, the same leg's knee's
  int limit_reversals = 0;      // steps whose torque is at the limit opposite to the step before's
  double work = 0;              // J, sum |tau qd| h of the stepped joint (what the cost of transport sums)
};

StepResponse jointStepResponse(SimModel model, int joint, double step, double seconds) {
  WorldOptions opt;
  opt.fixed_base = true;
  Simulation sim(model, opt);
  sim.world().setPose(1.0, model.stand_q);
  const double q0 = model.stand_q[joint];
  std::array<double, kNumJoints> target = model.stand_q, zero{};
  target[joint] = q0 + step;
  sim.setTargets(target, zero);
  StepResponse r;
  double t10 = -1, t90 = -1, peak = 0, lo = 1e9, hi = -1e9, klo = 1e9, khi = -1e9;
  std::array<double, kNumJoints> q, qd;
  SimState state;
  double last_tau = 0;
  const int n = static_cast<int>(std::lround(seconds / model.physics_dt_s));
  for (int i = 1; i <= n; ++i) {
    sim.step();
    sim.world().jointState(q, qd);
    sim.snapshot(state);
    const double limit = model.torque_limit_n_m, tau = state.tau[joint];
    if (std::abs(tau) >= limit && std::abs(last_tau) >= limit && tau * last_tau < 0) ++r.limit_reversals;
    last_tau = tau;
    r.work += std::abs(tau * state.qd[joint]) * model.physics_dt_s;
    const double y = (q[joint] - q0) / step, t = sim.time();
    r.t.push_back(t);
    r.q.push_back(q[joint]);
    if (t10 < 0 && y >= 0.1) t10 = t;
    if (t90 < 0 && y >= 0.9) t90 = t;
    peak = std::max(peak, y);
    if (std::abs(y - 1) > 0.05) r.settling = t;
    if (t > seconds - 0.1) {
      lo = std::min(lo, q[joint]);
      hi = std::max(hi, q[joint]);
      klo = std::min(klo, q[kneeIndex(0)]);
      khi = std::max(khi, q[kneeIndex(0)]);
    }
  }
  if (t10 > 0 && t90 > 0) r.rise = t90 - t10;
  r.overshoot = peak - 1;
  r.steady_error = std::abs(q[joint] - target[joint]);
  r.final_range = hi - lo;
  r.knee_final_range = khi - klo;
  return r;
}

StepResponse hipStepResponse(SimModel model, double seconds = 0.5) {
  return jointStepResponse(model, hipIndex(0), 0.3, seconds);
}

void expectPdSpec(const StepResponse& r, const char* what) {
  std::printf("%s: hip step 0.3 rad: rise 10-90%% %.1f ms, overshoot %.2f%%, 5%% settling %.1f ms, "
              "steady error %.4f rad\n", what, 1e3 * r.rise, 100 * r.overshoot, 1e3 * r.settling, r.steady_error);
  ASSERT_GT(r.rise, 0);
  EXPECT_LE(r.rise, 0.040);
  EXPECT_LE(r.overshoot, 0.15);
  EXPECT_LE(r.settling, 0.25);
  EXPECT_LE(r.steady_error, 0.01);
}

TEST(JointControl, HipStepResponseMeetsTheSpec) {
  expectPdSpec(hipStepResponse(SimModel::fromConfig(defaultConfig())), "explicit spring (shipped)");
}

TEST(JointControl, ImplicitSpringMeetsTheSpecAtTheConfiguredStep) {
  SimModel model = SimModel::fromConfig(defaultConfig());
  model.pd_spring_theta = 1.0;
  expectPdSpec(hipStepResponse(model), "implicit spring");
}

// Both forms of the PD spring are first order in the step and converge to the
// same motion: at 0.25 ms the hip's step responses agree to 1 % of the step
// at every instant (at the configured step they differ by more, printed).
TEST(JointControl, ImplicitSpringMatchesTheExplicitOneAtASmallStep) {
  Config cfg = defaultConfig();
  auto largestDifference = [&](double h) {
    cfg.simulator.physics_dt_s = h;
    SimModel explicit_model = SimModel::fromConfig(cfg);
    SimModel implicit_model = explicit_model;
    implicit_model.pd_spring_theta = 1.0;
    const StepResponse a = hipStepResponse(explicit_model), b = hipStepResponse(implicit_model);
    double d = 0;
    for (std::size_t i = 0; i < a.q.size(); ++i) d = std::max(d, std::abs(a.q[i] - b.q[i]));
    return d;
  };
  const double configured = cfg.simulator.physics_dt_s;
  const double small = largestDifference(0.00025), at_configured = largestDifference(configured);
  std::printf("hip step 0.3 rad, implicit against explicit spring: largest difference %.4f rad at 0.25 ms, "
              "%.4f rad at %.4g ms\n", small, at_configured, 1e3 * configured);
  EXPECT_LT(small, 0.01 * 0.3);
}

// Where the spring is taken (joint_control.pd_spring): the work the PD does
// on the hip over a step response (sum |tau qd| h, what the cost of transport
// sums; the figure the explicit spring's lag inflates in walking,
// docs/simulator.md) is nearer a 0.25 ms reference with the trapezoidal
// spring than with either end at the configured step, and its angle nearer
// than the explicit one's (the implicit one follows the angle closer: the
// command it aims at is the step's end).
TEST(JointControl, TheTrapezoidalSpringDoesTheWorkOfAFineStepBetterThanEitherEnd) {
  Config cfg = defaultConfig();
  const double configured = cfg.simulator.physics_dt_s;
  auto run = [&](PdSpring spring, double h) {
    cfg.simulator.physics_dt_s = h;
    cfg.simulator.contact_event_step_s = h;  // a fixed base: no contact events anyway
    cfg.joint_control.pd_spring = spring;
    return jointStepResponse(SimModel::fromConfig(cfg), hipIndex(0), 0.3, 0.3);
  };
  const StepResponse fine = run(PdSpring::Explicit, 0.00025);
  auto errors = [&](const StepResponse& r) {
    double e = 0;
    for (std::size_t i = 0; i < r.t.size(); ++i) {
      const std::size_t k = static_cast<std::size_t>(std::lround(r.t[i] / 0.00025)) - 1;
      e = std::max(e, std::abs(r.q[i] - fine.q[k]));
    }
    return std::pair<double, double>{e, std::abs(r.work / fine.work - 1.0)};
  };
  const auto [e_exp, w_exp] = errors(run(PdSpring::Explicit, configured));
  const auto [e_trap, w_trap] = errors(run(PdSpring::Trapezoidal, configured));
  const auto [e_imp, w_imp] = errors(run(PdSpring::Implicit, configured));
  std::printf("hip step 0.3 rad at %.4g ms against 0.25 ms: largest angle error explicit %.4f, trapezoidal %.4f, "
              "implicit %.4f rad; work error %.2f %%, %.2f %%, %.2f %%\n",
              1e3 * configured, e_exp, e_trap, e_imp, 100 * w_exp, 100 * w_trap, 100 * w_imp);
  EXPECT_LT(e_trap, e_exp);
  EXPECT_LT(w_trap, w_exp);
  EXPECT_LT(w_trap, w_imp);
}

// The explicit spring with the implicit damper is stable for
// kp < (4 I + 2 h kd) / h^2 (I the joint's inertia): at the configured 5 ms and
// kd 2.5, about 1700 N m/rad for a knee (I ~ 0.004 kg m^2 about its hinge).
// At kp = 3000 on both joints (the torque limit lifted, so the PD is linear)
// the explicit spring lets the knee oscillate without bound while the hip
// steps; the implicit spring is stable at any kp and settles both.
TEST(JointControl, ImplicitSpringIsStableWhereTheExplicitOneIsNot) {
  Config cfg = defaultConfig();
  cfg.joint_control.hip_kp_n_m_per_rad = cfg.joint_control.knee_kp_n_m_per_rad = 3000.0;
  cfg.joint_control.torque_limit_n_m = 1e6;
  // At the step h throughout: substeps at a foot's touchdown or lift-off
  // (simulator.contact_event_step_s) would take the explicit spring below its
  // limit there.
  cfg.simulator.contact_event_step_s = cfg.simulator.physics_dt_s;
  cfg.joint_control.pd_spring = PdSpring::Explicit;
  SimModel model = SimModel::fromConfig(cfg);
  const StepResponse expl = hipStepResponse(model, 1.0);
  model.pd_spring_theta = 1.0;
  const StepResponse impl = hipStepResponse(model, 1.0);
  std::printf("kp 3000 at %.4g ms: knee's range over the last 0.1 s explicit %.3g rad, implicit %.3g rad; hip's %.3g, "
              "%.3g rad; implicit hip error %.4f rad\n", 1e3 * model.physics_dt_s, expl.knee_final_range,
              impl.knee_final_range, expl.final_range, impl.final_range, impl.steady_error);
  EXPECT_FALSE(expl.knee_final_range < 0.1);  // NaN counts as unstable
  EXPECT_LT(impl.knee_final_range, 1e-4);
  EXPECT_LT(impl.final_range, 1e-4);
  EXPECT_LT(impl.steady_error, 0.01);
}

// A joint whose PD torque at the step's start is beyond the limit but would
// be within it at the step's end keeps its damper. With a stiff damper (kd 6)
// on a light shank at 5 ms, holding such a joint at the limit with no damper
// swung it from one limit to the other, step after step, on its way to the
// target.
TEST(JointControl, AStiffDamperAtTheTorqueLimitKeepsItsDamper) {
  for (PdSpring spring : {PdSpring::Explicit, PdSpring::Trapezoidal, PdSpring::Implicit}) {
    Config cfg = defaultConfig();
    cfg.joint_control.hip_kd_n_m_s_per_rad = cfg.joint_control.knee_kd_n_m_s_per_rad = 6.0;
    cfg.joint_control.pd_spring = spring;
    const SimModel model = SimModel::fromConfig(cfg);
    ASSERT_GT(cfg.joint_control.knee_kp_n_m_per_rad * 0.8, cfg.joint_control.torque_limit_n_m);  // starts beyond it
    const StepResponse r = jointStepResponse(model, kneeIndex(0), -0.8, 1.0);
    std::printf("knee step -0.8 rad, kd 6 at %.4g ms, limit %.0f N m, spring theta %.2g: %d reversals from one limit "
                "to the other, overshoot %.2f %%, range over the last 0.1 s %.3g rad, error %.4f rad\n",
                1e3 * model.physics_dt_s, cfg.joint_control.torque_limit_n_m, model.pd_spring_theta,
                r.limit_reversals, 100 * r.overshoot, r.final_range, r.steady_error);
    // The chaos this guards against reversed every step. The trapezoidal
    // spring brakes once from one limit to the other as the knee closes on
    // its target (at 15 ms, two thirds of the way; measured); the explicit
    // and the implicit springs never do.
    EXPECT_LE(r.limit_reversals, spring == PdSpring::Trapezoidal ? 1 : 0);
    EXPECT_LT(r.final_range, 1e-3);
    EXPECT_LT(r.steady_error, 0.02);
    EXPECT_LT(r.overshoot, 0.15);
  }
}

}  // namespace
}  // namespace hexapod::sim
