// A fall is a fall (issue 14, item 5): the body and the leg links collide with
// the ground (ODE contacts against the plane), the feet keep the ground force
// of section 2.2 (Table 2.2), and a run counts every step in which anything but
// a foot touched the ground. Each case that expects a contact is also run with
// ground.link_collision off, where the same robot passes through the ground:
// the case's own bounds fail there.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/sim/simulation.hpp"
#include "layout_shift.hpp"

namespace hexapod::sim {
namespace {

Config shipped() { return loadConfig(defaultConfigPath()); }

double weightN(const SimModel& m) { return m.total_mass_kg * m.gravity_m_per_s2; }

// The lowest point of every collision box (body, thighs, shank upper halves).
double lowestLinkZ(const SimWorld& w) {
  double z = w.collisionBoxLowestZ(0);
  for (int k = 1; k < 1 + 2 * kNumLegs; ++k) z = std::min(z, w.collisionBoxLowestZ(k));
  return z;
}

// Holds the joints at q from the start: one control period to reach q, then the
// world re-posed at rest with the body centre at body_z.
void startInPose(Simulation& sim, double body_z, const std::array<double, kNumJoints>& q) {
  sim.setTargets(q, {});
  sim.advance(sim.model().steps_per_control);
  sim.world().setPose(body_z, q);
}

// The legs raised straight up, 20 degrees ahead of vertical (hip 2.8 rad, knee
// 0; the hip limits widened so that they may), so that the body is the lowest
// part, its bottom face `drop` above the ground.
struct RaisedDrop {
  double first_body_t = -1;  // s
  double final_lowest_z = 0, min_lowest_z = 0;  // body box, m
  double final_vz = 0;       // m/s
  FallStats falls;
  double t_start = 0;
};

RaisedDrop dropWithLegsRaised(bool link_collision, double drop_m, double seconds) {
  Config c = shipped();
  c.robot.hip_min_rad = -3.0;
  c.robot.hip_max_rad = 3.0;
  c.ground.link_collision = link_collision;
  const SimModel model = SimModel::fromConfig(c);
  Simulation sim(model);
  std::array<double, kNumJoints> q{};
  for (int leg = 0; leg < kNumLegs; ++leg) q[hipIndex(leg)] = 2.8;
  startInPose(sim, drop_m + 0.5 * c.robot.body.thickness_m, q);
  RaisedDrop r;
  r.t_start = sim.time();
  r.min_lowest_z = sim.world().bodyLowestZ();
  const int steps = static_cast<int>(std::lround(seconds / model.physics_dt_s));
  for (int i = 0; i < steps; ++i) {
    sim.step();
    r.min_lowest_z = std::min(r.min_lowest_z, sim.world().bodyLowestZ());
  }
  BodyState b;
  sim.world().bodyState(b);
  r.final_vz = b.vel[2];
  r.final_lowest_z = sim.world().bodyLowestZ();
  r.falls = sim.fallStats();
  r.first_body_t = r.falls.body_first_t_s;
  return r;
}

TEST(Falls, BodyDroppedWithItsLegsRaisedComesToRestOnTheGround) {
  const SimModel model = SimModel::fromConfig(shipped());
  // Each contact point is a spring of ky (Table 2.2): the whole weight on two
  // of the box's corners sinks them W / (2 ky) = 10 mm; the body lands level
  // on four, W / (4 ky) = 5.0 mm statically.
  const double deepest = weightN(model) / (2 * model.config.ground.ky_n_per_m);
  const double drop = 0.05;
  const RaisedDrop r = dropWithLegsRaised(true, drop, 3.0);
  std::printf("body: first contact %.4f s after the drop, lowest point %.5f m at the end (%.5f m over the run), "
              "vz %.2e m/s; %lld contact steps (body %lld)\n",
              r.first_body_t - r.t_start, r.final_lowest_z, r.min_lowest_z, r.final_vz,
              static_cast<long long>(r.falls.link_steps), static_cast<long long>(r.falls.body_steps));
  EXPECT_GE(r.min_lowest_z, -deepest);
  EXPECT_LE(r.final_lowest_z, 0.0);  // resting in the ground, not bounced off it
  EXPECT_LT(std::abs(r.final_vz), 1e-2);
  EXPECT_GT(r.falls.body_steps, 0);
  // It touched down when free fall says (sqrt(2 drop / g), to within the step).
  const double fall_s = std::sqrt(2 * drop / model.gravity_m_per_s2);
  EXPECT_NEAR(r.first_body_t - r.t_start, fall_s, model.physics_dt_s);
  EXPECT_DOUBLE_EQ(r.falls.first_t_s, r.first_body_t);  // the legs are up: the body is what touched
  EXPECT_DOUBLE_EQ(r.falls.body_lowest_z_m, r.min_lowest_z);
}

TEST(Falls, WithoutLinkCollisionTheSameDropPassesThroughTheGround) {
  const SimModel model = SimModel::fromConfig(shipped());
  const double deepest = weightN(model) / (2 * model.config.ground.ky_n_per_m);
  const RaisedDrop r = dropWithLegsRaised(false, 0.05, 3.0);
  EXPECT_LT(r.min_lowest_z, -deepest);  // the first case's bound fails here
  // It sinks until its raised feet, 0.28 m above the hips, reach the ground
  // and hold it up from there: the body hangs under the ground.
  EXPECT_LT(r.final_lowest_z, -0.25);
  EXPECT_EQ(0, r.falls.link_steps);     // nothing to count
}

// Joints that cannot carry the robot: at a torque limit of 0.2 N m (standing
// needs about 1.2 N m at each knee) the legs fold and the robot collapses onto
// its knees and shanks from the standing pose.
struct Collapse {
  double min_link_z = 0;   // lowest point of any collision box over the run
  double min_foot_z = 0;   // lowest foot
  FallStats falls;
  int thigh_or_shank_steps = 0;
  std::vector<SimState> states;  // per control period
};

Collapse collapse(bool link_collision, double seconds) {
  Config c = shipped();
  c.joint_control.torque_limit_n_m = 0.2;
  c.ground.link_collision = link_collision;
  const SimModel model = SimModel::fromConfig(c);
  Simulation sim(model);
  Collapse r;
  r.min_link_z = lowestLinkZ(sim.world());
  r.min_foot_z = 0;
  const int periods = static_cast<int>(std::lround(seconds / model.control_period_s));
  for (int k = 0; k < periods; ++k) {
    sim.setTargets(model.stand_q, {});
    for (int i = 0; i < model.steps_per_control; ++i) {
      sim.step();
      r.thigh_or_shank_steps += sim.linkContacts().thigh + sim.linkContacts().shank > 0;
      if (link_collision) r.min_link_z = std::min(r.min_link_z, lowestLinkZ(sim.world()));
      for (int leg = 0; leg < kNumLegs; ++leg) {
        FootPointState f;
        sim.world().footState(leg, f);
        r.min_foot_z = std::min(r.min_foot_z, f.p[2]);
      }
    }
    SimState s{};
    sim.snapshot(s);
    r.states.push_back(s);
  }
  if (!link_collision) r.min_link_z = r.states.back().body_pos[2];
  r.falls = sim.fallStats();
  return r;
}

TEST(Falls, RobotThatCannotCarryItsWeightCollapsesOntoItsLinksNotThroughTheGround) {
  const SimModel model = SimModel::fromConfig(shipped());
  const double deepest = weightN(model) / (2 * model.config.ground.ky_n_per_m);
  const Collapse r = collapse(true, 3.0);
  const SimState& end = r.states.back();
  std::printf("collapse: first contact at %.3f s, %lld contact steps (body %lld, thigh or shank %d), lowest link "
              "point %.5f m, lowest foot %.5f m, body centre at the end %.4f m\n",
              r.falls.first_t_s, static_cast<long long>(r.falls.link_steps),
              static_cast<long long>(r.falls.body_steps), r.thigh_or_shank_steps, r.min_link_z, r.min_foot_z,
              end.body_pos[2]);
  EXPECT_TRUE(r.falls.fell());
  EXPECT_GT(r.thigh_or_shank_steps, 0);  // the leg links, not only the body
  EXPECT_GE(r.min_link_z, -deepest);
  EXPECT_GE(r.min_foot_z, -deepest);     // the feet's own ground (Table 2.2) still holds them
  EXPECT_GT(end.body_pos[2], 0.0);
  EXPECT_LT(end.body_pos[2], 0.5 * model.config.robot.stand_height_m);  // it did collapse
}

TEST(Falls, WithoutLinkCollisionTheCollapsedRobotSinksThroughTheGround) {
  const Collapse r = collapse(false, 3.0);
  EXPECT_EQ(0, r.falls.link_steps);
  EXPECT_LT(r.states.back().body_pos[2], 0.0);  // the body centre below the ground
}

// The standing robot and the three shipped gaits, walked by the motion
// library's controller in-process (lock-step timing): nothing but the feet
// touches the ground, so nothing is counted.
FallStats walk(Gait gait, double seconds, double& lowest_link_z) {
  Config c = shipped();
  c.gait.initial_gait = gait;
  const SimModel model = SimModel::fromConfig(c);
  static const motion::GaitLibrary library = motion::GaitLibrary::train(shipped());
  motion::LocomotionController ctl(c, library);
  ctl.reset();
  Simulation sim(model);
  motion::JointTargets targets;
  motion::CpgOutput cpg;
  lowest_link_z = lowestLinkZ(sim.world());
  const int ticks = static_cast<int>(std::lround(seconds / model.control_period_s));
  for (int k = 0; k < ticks; ++k) {
    ctl.step(targets, cpg);
    sim.setTargets(targets.q, targets.qd);
    for (int i = 0; i < model.steps_per_control; ++i) {
      sim.step();
      lowest_link_z = std::min(lowest_link_z, lowestLinkZ(sim.world()));
    }
  }
  return sim.fallStats();
}

TEST(Falls, StandingAndEachShippedGaitTouchTheGroundOnlyWithTheFeet) {
  for (Gait g : {Gait::Stand, Gait::Tripod, Gait::Ripple, Gait::Wave}) {
    double lowest = 0;
    const FallStats f = walk(g, g == Gait::Stand ? 3.0 : 10.0, lowest);
    std::printf("%s: %lld contact steps, lowest collision-box point %.4f m, body's lowest point %.4f m\n", gaitName(g),
                static_cast<long long>(f.link_steps), lowest, f.body_lowest_z_m);
    EXPECT_EQ(0, f.link_steps) << gaitName(g) << " first at t = " << f.first_t_s;
    EXPECT_FALSE(f.fell()) << gaitName(g);
    EXPECT_LT(f.first_t_s, 0) << gaitName(g);
    // The shank's box ends half a shank above the foot (SimModel::shank_contact_margin_m):
    // its lowest point stays clear of the ground by more than a stance foot's penetration.
    EXPECT_GT(lowest, 0.01) << gaitName(g);
  }
}

// The shank's collision box and the foot: the box stops half a shank above the
// foot, so that a foot pressed into the ground (even the whole robot's weight
// on one foot, W / ky = 20 mm) is carried by the ground force alone.
TEST(Falls, ShankBoxStopsShortOfTheFoot) {
  const SimModel model = SimModel::fromConfig(shipped());
  SimWorld world(model);
  const double w = model.config.robot.shank.width_m, margin = model.shank_contact_margin_m;
  EXPECT_DOUBLE_EQ(margin, 0.5 * model.config.robot.shank.length_m);
  for (double tilt : {0.0, 0.3, 0.6, 0.87}) {  // shank from vertical, rad (0.87 = 50 deg)
    std::array<double, kNumJoints> q = model.stand_q;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      q[hipIndex(leg)] = 0.0;
      q[kneeIndex(leg)] = -tilt;
    }
    world.setPose(1.0, q);
    FootPointState f;
    world.footState(0, f);
    // The box's lowest vertex: margin up the shank, half its width across it.
    const double expected = f.p[2] + margin * std::cos(tilt) - 0.5 * w * std::sin(tilt);
    EXPECT_NEAR(world.collisionBoxLowestZ(1 + kNumLegs), expected, 1e-9) << tilt;
    EXPECT_GT(expected - f.p[2], weightN(model) / model.config.ground.ky_n_per_m) << tilt;
  }
}

// The fall is as deterministic as the walk: the collapse, with its link
// contacts, is bit-identical at 128 heap and stack layouts.
bool sameStates(const std::vector<SimState>& a, const std::vector<SimState>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const SimState &x = a[i], &y = b[i];
    if (std::memcmp(x.body_pos, y.body_pos, sizeof x.body_pos) || std::memcmp(x.body_quat, y.body_quat, sizeof x.body_quat) ||
        std::memcmp(x.body_vel, y.body_vel, sizeof x.body_vel) || std::memcmp(x.q, y.q, sizeof x.q) ||
        std::memcmp(x.qd, y.qd, sizeof x.qd) || std::memcmp(x.grf, y.grf, sizeof x.grf)) {
      return false;
    }
  }
  return true;
}

TEST(Falls, CollapseWithLinkContactsIsBitIdenticalWhereverTheHeapAndStackPutTheData) {
  const Collapse reference = collapse(true, 0.5);
  ASSERT_GT(reference.falls.link_steps, 0);  // the run has link contacts to repeat
  int layouts = 0;
  test::forEachLayoutShift([&](int heap, int stack) {
    ++layouts;
    const Collapse again = collapse(true, 0.5);
    EXPECT_TRUE(sameStates(reference.states, again.states)) << "heap shifted by " << heap << ", stack by " << stack;
    EXPECT_EQ(reference.falls.link_steps, again.falls.link_steps);
  });
  EXPECT_EQ(128, layouts);
}

}  // namespace
}  // namespace hexapod::sim
