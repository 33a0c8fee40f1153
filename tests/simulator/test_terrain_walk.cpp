// The shipped gaits over steps and seeded heightfields (issue 15, item 3),
// in-process rollouts of the lock-step run: each foot meets the tangent plane
// of the surface under it (Simulation::toFootPlanes), the links the surface
// under them (SimWorld::addLinkContacts). The library is the shipped one,
// trained on flat ground: the controller has no terrain input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "hexapod/motion/gait_library.hpp"
#include "hexapod/sim/rollout.hpp"
#include "shipped.hpp"

namespace hexapod::sim {
namespace {

using test::shippedConfig;
using test::shippedLibrary;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

struct Walk {
  bool completed = false;
  bool fell = false;
  int64_t link_contact_steps = 0;
  double final_x = 0;
  double max_tilt_deg = 0;  // largest |roll| or |pitch|
};

Walk walk(const Config& config, Gait gait, double seconds) {
  RolloutOptions options;
  options.gait = gait;
  options.duration_s = seconds;
  options.keep_states = true;
  const RolloutResult r = rollout(config, shippedLibrary(), options);
  Walk w;
  w.completed = r.completed;
  w.fell = r.falls.fell();
  w.link_contact_steps = r.falls.link_steps;
  w.final_x = r.states.back().body_pos[0];
  for (const SimState& s : r.states) {
    const double qw = s.body_quat[0], qx = s.body_quat[1], qy = s.body_quat[2], qz = s.body_quat[3];
    const double roll = std::atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy));
    const double pitch = std::asin(std::clamp(2 * (qw * qy - qz * qx), -1.0, 1.0));
    w.max_tilt_deg = std::max({w.max_tilt_deg, std::abs(roll) * kRadToDeg, std::abs(pitch) * kRadToDeg});
  }
  return w;
}

Config blocks(double height) {
  Config c = shippedConfig();
  c.terrain.kind = TerrainKind::Steps;
  c.terrain.steps_pattern = StepsPattern::Blocks;
  c.terrain.steps_height_m = height;
  c.terrain.steps_first_m = 0.3;   // the fore feet stand at x = 0.25
  c.terrain.steps_spacing_m = 0.6;
  c.terrain.steps_count = 2;
  c.terrain.steps_edge_m = 0.005;
  return c;
}

// A seeded heightfield of 1 cm RMS and 10 cm correlation length, flat where
// the robot starts (its fore feet at x = 0.25 m).
Config heightfield(int seed) {
  Config c = shippedConfig();
  c.terrain.kind = TerrainKind::Heightfield;
  c.terrain.heightfield_rms_m = 0.01;
  c.terrain.heightfield_correlation_m = 0.1;
  c.terrain.heightfield_seed = seed;
  c.terrain.heightfield_flat_until_m = 0.3;
  return c;
}

// Past the second edge (0.9 m) with every foot: the hind feet are 0.25 m
// behind the body's centre.
constexpr double kPastTheBlockM = 0.9 + 0.25 + 0.05;

TEST(TerrainWalk, TripodAndRippleCrossA3cmStepUpAndA3cmStepDown) {
  for (Gait gait : {Gait::Tripod, Gait::Ripple}) {
    const Walk w = walk(blocks(0.03), gait, gait == Gait::Tripod ? 10.0 : 14.0);
    SCOPED_TRACE(gaitName(gait));
    EXPECT_TRUE(w.completed);
    EXPECT_FALSE(w.fell);
    EXPECT_EQ(w.link_contact_steps, 0);
    EXPECT_GT(w.final_x, kPastTheBlockM);
    EXPECT_LT(w.max_tilt_deg, 10.0);
  }
}

// Built to fail: a block higher than the swing's 5 cm lift is a wall; the
// robot does not get past it.
TEST(TerrainWalk, ABlockHigherThanTheLiftIsNotCrossed) {
  const Walk w = walk(blocks(0.08), Gait::Tripod, 10.0);
  EXPECT_TRUE(w.fell || w.final_x < kPastTheBlockM);
}

TEST(TerrainWalk, TripodWalks3mOverSeededHeightfieldsOf1cmRms) {
  for (int seed : {1, 2, 3}) {
    const Config c = heightfield(seed);
    const Walk w = walk(c, Gait::Tripod, 18.0);
    SCOPED_TRACE(seed);
    EXPECT_TRUE(w.completed);
    EXPECT_FALSE(w.fell);
    EXPECT_GT(w.final_x, 3.0);
  }
}

// Issue 15's must-show: on seeded heightfields of 1 cm RMS at least 90 % of
// 20 seeds walk 3 m without a fall or a stuck leg (one in contact for more
// than two gait periods without a break), tripod and ripple, open loop (the
// shipped law). tools/hexapod terrain-bench measures the same with feedback
// too, and its figures (docs/terrain.md).
TEST(TerrainWalk, NinetyPercentOf20HeightfieldSeedsWalk3mWithoutAFallOrAStuckLeg) {
  for (Gait gait : {Gait::Tripod, Gait::Ripple}) {
    int walked = 0;
    for (int seed = 1; seed <= 20; ++seed) {
      const Config c = heightfield(seed);
      const double design = 2.0 * c.gait.stride_a_m / (c.gait.duty_factor[static_cast<int>(gait)] * c.gait.period_s);
      RolloutOptions options;
      options.gait = gait;
      options.duration_s = 4.5 + 3.0 / (0.7 * design);
      options.keep_states = true;
      const RolloutResult r = rollout(c, shippedLibrary(), options);
      // From 3 s (the start-up ramp over) to where the body has walked 3 m.
      const double x0 = r.states.front().body_pos[0];
      bool reached = false, stuck = false;
      std::array<double, kNumLegs> in_contact_since{};
      in_contact_since.fill(-1.0);
      for (const SimState& st : r.states) {
        if (st.body_pos[0] - x0 >= 3.0) {
          reached = true;
          break;
        }
        if (st.t < 3.0) continue;
        for (int leg = 0; leg < kNumLegs; ++leg) {
          if (!st.contact[leg]) {
            in_contact_since[leg] = -1.0;
          } else if (in_contact_since[leg] < 0.0) {
            in_contact_since[leg] = st.t;
          } else if (st.t - in_contact_since[leg] > 2.0 * c.gait.period_s + 1e-9) {
            stuck = true;
          }
        }
      }
      walked += r.completed && reached && !r.falls.fell() && !stuck;
    }
    EXPECT_GE(walked, 18) << gaitName(gait) << ": " << walked << " of 20 seeds walked 3 m";
  }
}

// A checkpoint on a heightfield resumes bit for bit: the feet's world anchors
// are part of the state (SimCheckpoint::anchor_world), their tangent planes
// are recomputed from it. Taken mid-walk, over the field (x > 0.3 m).
TEST(TerrainWalk, ACheckpointOnAHeightfieldResumesBitForBit) {
  Config c = heightfield(2);
  c.ground.mu = 0.5;  // slips re-anchor feet too
  RolloutOptions options;
  options.duration_s = 6.0;
  options.keep_states = true;
  const RolloutResult full = rollout(c, shippedLibrary(), options);
  ASSERT_TRUE(full.completed) << full.stopped;
  RolloutOptions stop = options;
  stop.checkpoint_at = 423;
  const RolloutResult first = rollout(c, shippedLibrary(), stop);
  ASSERT_TRUE(first.checkpointed);
  ASSERT_GT(first.states.back().body_pos[0], 0.4);
  RolloutOptions resume = options;
  resume.resume_from = &first.checkpoint;
  const RolloutResult second = rollout(c, shippedLibrary(), resume);
  ASSERT_TRUE(second.completed) << second.stopped;
  ASSERT_EQ(second.states.size() + 423, full.states.size());
  for (std::size_t k = 0; k < second.states.size(); ++k) {
    const SimState& a = second.states[k];
    const SimState& b = full.states[k + 423];
    ASSERT_EQ(std::memcmp(a.body_pos, b.body_pos, sizeof a.body_pos), 0) << "state " << k << " after it";
    ASSERT_EQ(std::memcmp(a.q, b.q, sizeof a.q), 0) << "state " << k << " after it";
    ASSERT_EQ(std::memcmp(a.grf, b.grf, sizeof a.grf), 0) << "state " << k << " after it";
  }
}

}  // namespace
}  // namespace hexapod::sim
