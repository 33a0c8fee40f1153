// The simulator node over LCM in one process (memq://, no network): the
// lock-step protocol with a fake controller, its determinism, message
// validation on a live run, the re-publish for a late controller, and the
// real-time watchdog.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>
#include <vector>

#include "hexapod/sim/sim_node.hpp"

namespace hexapod::sim {
namespace {

// Answers every state with a target for the state's time (the lock-step
// contract), a gentle open-loop swing of the hips.
class FakeController {
 public:
  FakeController(lcm::LCM& lcm, const SimModel& model, double stop_answering_at = 1e9)
      : lcm_(lcm), model_(model), stop_at_(stop_answering_at) {
    sub_ = lcm_.subscribe(kStateChannel, &FakeController::onState, this);
    stats_sub_ = lcm_.subscribe(kStatsChannel, &FakeController::onStats, this);
  }
  ~FakeController() {
    lcm_.unsubscribe(sub_);
    lcm_.unsubscribe(stats_sub_);
  }
  std::vector<robot_state_t> states;
  std::vector<loop_stats_t> stats;
  // Extra (bad) messages to send before the good one, per state index.
  std::function<void(int, const robot_state_t&)> inject;

  joint_targets_t targetFor(double t) {
    joint_targets_t m{};
    m.utime = wallClockUs();
    m.seq = seq_++;
    m.t = t;
    for (int j = 0; j < kNumJoints; ++j) m.q[j] = model_.stand_q[j];
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double ph = 2 * M_PI * (t + model_.control_period_s) + (leg % 2) * M_PI;
      m.q[hipIndex(leg)] += 0.15 * std::sin(ph);
      m.qd[hipIndex(leg)] = 0.15 * 2 * M_PI * std::cos(ph);
    }
    m.gait = joint_targets_t::TRIPOD;
    return m;
  }

 private:
  void onState(const lcm::ReceiveBuffer*, const std::string&, const robot_state_t* s) {
    states.push_back(*s);
    if (s->t >= stop_at_) return;
    if (inject) inject(static_cast<int>(states.size()) - 1, *s);
    joint_targets_t m = targetFor(s->t);
    lcm_.publish(kTargetsChannel, &m);
  }
  void onStats(const lcm::ReceiveBuffer*, const std::string&, const loop_stats_t* s) { stats.push_back(*s); }

  lcm::LCM& lcm_;
  const SimModel& model_;
  double stop_at_;
  int64_t seq_ = 0;
  lcm::Subscription* sub_ = nullptr;
  lcm::Subscription* stats_sub_ = nullptr;
};

SimModel defaultModel() { return SimModel::fromConfig(loadConfig(defaultConfigPath())); }

bool sameState(const robot_state_t& a, const robot_state_t& b) {
  return a.t == b.t && !std::memcmp(a.body_pos, b.body_pos, sizeof a.body_pos) &&
         !std::memcmp(a.body_quat, b.body_quat, sizeof a.body_quat) && !std::memcmp(a.q, b.q, sizeof a.q) &&
         !std::memcmp(a.qd, b.qd, sizeof a.qd) && !std::memcmp(a.tau, b.tau, sizeof a.tau) &&
         !std::memcmp(a.grf, b.grf, sizeof a.grf) && !std::memcmp(a.foot_pos, b.foot_pos, sizeof a.foot_pos);
}

std::vector<robot_state_t> lockstepRun(const SimModel& model, double duration,
                                       std::function<void(int, const robot_state_t&)> inject = {},
                                       NodeCounters* counters = nullptr) {
  lcm::LCM lcm("memq://");
  EXPECT_TRUE(lcm.good());
  SimulatorNode node(model, lcm);
  FakeController ctrl(lcm, model);
  ctrl.inject = std::move(inject);
  std::atomic<bool> stop{false};
  node.runLockstep(duration, stop);
  if (counters) *counters = node.counters();
  while (lcm.handleTimeout(0) > 0) {  // deliver the last state and stats
  }
  return ctrl.states;
}

TEST(LockstepLcm, AdvancesOneControlPeriodPerTargetWithConsecutiveSeq) {
  const SimModel model = defaultModel();
  NodeCounters c;
  const auto states = lockstepRun(model, 0.5, {}, &c);
  const int periods = static_cast<int>(std::lround(0.5 / model.control_period_s));
  ASSERT_EQ(static_cast<int>(states.size()), periods + 1);  // t = 0, then one per period
  for (std::size_t i = 0; i < states.size(); ++i) {
    EXPECT_EQ(states[i].seq, static_cast<int64_t>(i));
    EXPECT_NEAR(states[i].t, i * model.control_period_s, 1e-12);
  }
  EXPECT_EQ(c.messages_received, periods);
  EXPECT_EQ(c.rejected_messages, 0);
  EXPECT_EQ(c.states_republished, 0);
  EXPECT_EQ(c.control_periods, periods);
  // The robot moved its hips as commanded. All feet stay anchored, so the
  // anti-phase swing (0.15 rad) is mostly resisted by the ground springs.
  double swing = 0;
  for (const auto& s : states) swing = std::max(swing, std::abs(s.q[0] - model.stand_q[0]));
  EXPECT_GT(swing, 0.01);
}

TEST(LockstepLcm, TwoRunsWithTheSameInputsAreBitIdentical) {
  const SimModel model = defaultModel();
  const auto a = lockstepRun(model, 0.5);
  const auto b = lockstepRun(model, 0.5);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(sameState(a[i], b[i])) << "state " << i;
}

TEST(LockstepLcm, InvalidAndWrongTypeMessagesAreCountedAndNeverApplied) {
  const SimModel model = defaultModel();
  const auto clean = lockstepRun(model, 0.3);
  lcm::LCM* lcm_ptr = nullptr;
  NodeCounters c;
  int injected = 0, wrong_type = 0, injected_during_run = 0, wrong_type_during_run = 0;
  std::vector<robot_state_t> dirty;
  {
    lcm::LCM lcm("memq://");
    lcm_ptr = &lcm;
    SimulatorNode node(model, lcm);
    FakeController ctrl(lcm, model);
    ctrl.inject = [&](int i, const robot_state_t& s) {
      joint_targets_t m = ctrl.targetFor(s.t);
      switch (i % 6) {
        case 0: m.q[3] = std::nan(""); break;                   // NaN
        case 1: m.qd[5] = INFINITY; break;                      // Inf
        case 2: m.q[1] = model.q_max[1] + 0.5; break;           // outside the knee limit
        case 3: m.t = s.t - model.control_period_s; break;      // stale (and t backwards)
        case 4: m.seq = -5; break;                              // seq backwards
        case 5: {                                               // wrong type on the channel
          robot_state_t wrong = s;
          lcm_ptr->publish(kTargetsChannel, &wrong);
          ++wrong_type;
          return;
        }
      }
      lcm_ptr->publish(kTargetsChannel, &m);
      ++injected;
    };
    std::atomic<bool> stop{false};
    node.runLockstep(0.3, stop);
    c = node.counters();
    injected_during_run = injected;
    wrong_type_during_run = wrong_type;
    while (lcm.handleTimeout(0) > 0) {
    }
    dirty = ctrl.states;
  }
  EXPECT_GE(injected_during_run, 20);
  EXPECT_EQ(c.rejected_messages, injected_during_run);
  EXPECT_EQ(c.wrong_type_messages, wrong_type_during_run);
  ASSERT_EQ(dirty.size(), clean.size());
  for (std::size_t i = 0; i < clean.size(); ++i) EXPECT_TRUE(sameState(dirty[i], clean[i])) << "state " << i;
}

// Issue 15, item 4: a leg command sent before a tick's targets fails the leg
// from that control period on: the limp leg's torque is 0 in every state
// after it, a restore gives it back, and bad commands are counted, not applied.
TEST(LockstepLcm, ALegCommandBeforeTheTargetsMakesTheLegLimpFromThatPeriod) {
  const SimModel model = defaultModel();
  constexpr int kFailAt = 10, kRestoreAt = 30, kLeg = 4;
  NodeCounters c;
  lcm::LCM* lcm_ptr = nullptr;
  auto send = [&](int leg, int action) {
    leg_command_t m{};
    m.leg_index = static_cast<int8_t>(leg);
    m.action = static_cast<int8_t>(action);
    lcm_ptr->publish(kLegCommandChannel, &m);
  };
  std::vector<robot_state_t> states;
  {
    lcm::LCM lcm("memq://");
    lcm_ptr = &lcm;
    SimulatorNode node(model, lcm);
    FakeController ctrl(lcm, model);
    ctrl.inject = [&](int i, const robot_state_t&) {
      if (i == kFailAt) {
        send(kLeg, leg_command_t::ACTION_LIMP);
        send(kLeg, leg_command_t::ACTION_LIMP);  // a repeat changes nothing
        send(kNumLegs, leg_command_t::ACTION_LIMP);
        send(0, 7);
      }
      if (i == kRestoreAt) send(kLeg, leg_command_t::ACTION_RESTORE);
    };
    std::atomic<bool> stop{false};
    node.runLockstep(0.5, stop);
    c = node.counters();
    while (lcm.handleTimeout(0) > 0) {
    }
    states = ctrl.states;
  }
  EXPECT_EQ(c.leg_commands, 3);
  EXPECT_EQ(c.rejected_messages, 2);
  for (int i = 0; i < static_cast<int>(states.size()); ++i) {
    const bool limp = i > kFailAt && i <= kRestoreAt;  // state i is after period i - 1's physics
    const double hip = states[i].tau[hipIndex(kLeg)], knee = states[i].tau[kneeIndex(kLeg)];
    if (limp) {
      EXPECT_EQ(hip, 0.0) << "state " << i;
      EXPECT_EQ(knee, 0.0) << "state " << i;
    } else if (i > 0) {
      EXPECT_NE(hip, 0.0) << "state " << i;
    }
  }
}

// A 3 cm block from x = 0.3 m to 0.9 m, each riser 5 mm wide (docs/terrain.md).
SimModel stepsModel() {
  Config c = loadConfig(defaultConfigPath());
  c.terrain.kind = TerrainKind::Steps;
  c.terrain.steps_pattern = StepsPattern::Blocks;
  c.terrain.steps_height_m = 0.03;
  c.terrain.steps_first_m = 0.3;
  c.terrain.steps_spacing_m = 0.6;
  c.terrain.steps_count = 2;
  c.terrain.steps_edge_m = 0.005;
  return SimModel::fromConfig(c);
}

// HEXAPOD_TERRAIN's mapping: the surface under each foot tip's (x, y), its
// normal, and the tip's height above it along the normal.
TEST(TerrainMessage, CarriesTheHeightNormalAndClearanceUnderEachFoot) {
  const SimModel model = stepsModel();
  SimState s;
  s.t = 1.25;
  // before the block, on its tread, halfway up the first riser, at the foot of
  // the far riser, past the block, and 1 cm into the tread
  const double x[kNumLegs] = {0.1, 0.6, 0.3025, 0.905, 1.2, 0.5};
  const double z[kNumLegs] = {0.02, 0.05, 0.015, 0.0, 0.01, 0.02};
  for (int leg = 0; leg < kNumLegs; ++leg) {
    s.foot_pos[leg][0] = x[leg];
    s.foot_pos[leg][1] = 0.1 * leg - 0.25;
    s.foot_pos[leg][2] = z[leg];
  }
  terrain_under_feet_t m{};
  toTerrainMessage(terrainUnderFeet(model.terrain, s), model.terrain.params().kind, m);
  EXPECT_EQ(m.t, 1.25);
  EXPECT_EQ(m.kind, terrain_under_feet_t::KIND_STEPS);
  const double expected_height[kNumLegs] = {0.0, 0.03, 0.015, 0.0, 0.0, 0.03};
  for (int leg = 0; leg < kNumLegs; ++leg) {
    EXPECT_NEAR(m.height[leg], expected_height[leg], 1e-12) << "leg " << leg;
    const double* n = m.normal[leg];
    EXPECT_NEAR(n[0] * n[0] + n[1] * n[1] + n[2] * n[2], 1.0, 1e-12) << "leg " << leg;
    EXPECT_EQ(n[1], 0.0) << "the edges run across x: leg " << leg;
  }
  // Level where the surface is flat: the clearance is the height above it.
  for (int leg : {0, 1, 4, 5}) {
    EXPECT_EQ(m.normal[leg][2], 1.0) << "leg " << leg;
    EXPECT_NEAR(m.clearance[leg], z[leg] - expected_height[leg], 1e-12) << "leg " << leg;
  }
  EXPECT_NEAR(m.clearance[5], -0.01, 1e-12) << "a tip in the ground is below the surface";
  // Halfway up the riser (its steepest, 84 degrees): the normal leans back
  // against the walk, and a tip at the surface's height is on the surface.
  EXPECT_LT(m.normal[2][0], -0.99);
  EXPECT_GT(m.normal[2][2], 0.0);
  EXPECT_NEAR(m.clearance[2], 0.0, 1e-12);
  EXPECT_NEAR(m.normal[3][0], 0.0, 1e-6) << "where the riser meets the ground again the quintic is level";
}

// Each state on steps is followed by its terrain message, with the state's
// seq, utime and t, the heights under its feet; on flat ground none is sent.
TEST(LockstepLcm, OnStepsEachStateHasItsTerrainUnderTheFeetAndOnFlatGroundNone) {
  struct Listener {
    std::vector<robot_state_t> states;
    std::vector<terrain_under_feet_t> terrain;
    void onState(const lcm::ReceiveBuffer*, const std::string&, const robot_state_t* s) { states.push_back(*s); }
    void onTerrain(const lcm::ReceiveBuffer*, const std::string&, const terrain_under_feet_t* t) {
      terrain.push_back(*t);
    }
  };
  for (const bool steps : {true, false}) {
    const SimModel model = steps ? stepsModel() : defaultModel();
    Listener seen;
    NodeCounters c;
    {
      lcm::LCM lcm("memq://");
      ASSERT_TRUE(lcm.good());
      SimulatorNode node(model, lcm);
      FakeController ctrl(lcm, model);
      lcm::Subscription* a = lcm.subscribe(kStateChannel, &Listener::onState, &seen);
      lcm::Subscription* b = lcm.subscribe(kTerrainChannel, &Listener::onTerrain, &seen);
      std::atomic<bool> stop{false};
      node.runLockstep(0.3, stop);
      c = node.counters();
      while (lcm.handleTimeout(0) > 0) {
      }
      lcm.unsubscribe(a);
      lcm.unsubscribe(b);
    }
    ASSERT_GT(seen.states.size(), 10u);
    if (!steps) {
      EXPECT_TRUE(seen.terrain.empty()) << "flat ground: HEXAPOD_TERRAIN stays silent";
      EXPECT_EQ(c.terrain_published, 0);
      continue;
    }
    ASSERT_EQ(seen.terrain.size(), seen.states.size());
    EXPECT_EQ(c.terrain_published, c.states_published);
    for (std::size_t i = 0; i < seen.states.size(); ++i) {
      const robot_state_t& s = seen.states[i];
      const terrain_under_feet_t& t = seen.terrain[i];
      EXPECT_EQ(t.seq, s.seq) << i;
      EXPECT_EQ(t.utime, s.utime) << i;
      EXPECT_EQ(t.t, s.t) << i;
      for (int leg = 0; leg < kNumLegs; ++leg) {
        EXPECT_EQ(t.height[leg], model.terrain.height(s.foot_pos[leg][0], s.foot_pos[leg][1])) << i << " " << leg;
      }
    }
  }
}

TEST(LockstepLcm, RepublishesTheStateWhileNoTargetArrives) {
  // No controller: the node must publish its first state again, same t and a
  // new seq, about every lockstepRepublishS() of wall time, and never advance.
  // The test stops the node on the second re-publish it receives rather than
  // after a fixed sleep, so how fast a loaded machine runs does not change the
  // count; only the spacing is wall time, and it is checked as a lower bound
  // (the node must not re-publish sooner), which load can only lengthen.
  const SimModel model = defaultModel();
  lcm::LCM lcm("memq://");
  SimulatorNode node(model, lcm);
  std::atomic<bool> stop{false};
  std::vector<robot_state_t> seen;
  constexpr int kRepublishes = 2;
  struct Watcher {
    std::vector<robot_state_t>& seen;
    std::atomic<bool>& stop;
    void onState(const lcm::ReceiveBuffer*, const std::string&, const robot_state_t* s) {
      seen.push_back(*s);
      if (static_cast<int>(seen.size()) == 1 + kRepublishes) stop.store(true);
    }
  } watcher{seen, stop};
  lcm::Subscription* sub = lcm.subscribe(kStateChannel, &Watcher::onState, &watcher);
  // A safety net only: with no re-publish at all the test must end, and fail.
  // 10 s is 50 x the two re-publish intervals it waits for.
  std::thread stopper([&] {
    for (int i = 0; i < 1000 && !stop.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    stop.store(true);
  });
  node.runLockstep(1.0, stop);
  stopper.join();
  while (lcm.handleTimeout(0) > 0) {  // the state published as the node stopped, if any
  }
  lcm.unsubscribe(sub);

  EXPECT_EQ(node.simulation().time(), 0.0);  // no target: no progress
  EXPECT_EQ(node.watchdogState(), WatchdogState::Waiting);
  // At least the two it waited for; one more if the node was kept off the CPU
  // for a whole interval between the stop and its next look at it.
  ASSERT_GE(static_cast<int>(seen.size()), 1 + kRepublishes) << "the first state and two re-publishes";
  EXPECT_EQ(node.counters().states_republished, static_cast<int64_t>(seen.size()) - 1);
  const double interval = node.lockstepRepublishS();
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].seq, static_cast<int64_t>(i));
    EXPECT_EQ(seen[i].t, 0.0);
    EXPECT_TRUE(!std::memcmp(seen[i].body_pos, seen[0].body_pos, sizeof seen[0].body_pos) &&
                !std::memcmp(seen[i].q, seen[0].q, sizeof seen[0].q))
        << "re-publish " << i << " is not the same state";
    if (i > 0) {
      // The node's own publish stamps (utime), not when this handler ran: a
      // handler delayed by load would shorten the next gap. 1 ms of slack for
      // utime being CLOCK_REALTIME where the node times the interval on
      // CLOCK_MONOTONIC.
      const double gap = 1e-6 * static_cast<double>(seen[i].utime - seen[i - 1].utime);
      EXPECT_GE(gap, interval - 1e-3) << "re-publish " << i << " came too soon";
    }
  }
}

TEST(RealtimeLcm, WatchdogHoldsThenRampsToStandWhenTargetsStop) {
  const SimModel model = defaultModel();
  lcm::LCM lcm("memq://");
  SimulatorNode node(model, lcm);
  FakeController ctrl(lcm, model, /*stop_answering_at=*/0.2);
  std::atomic<bool> stop{false};
  const double hold = model.config.simulator.target_timeout_s + model.config.simulator.hold_before_ramp_s;
  const double duration = 0.2 + hold + 0.15;
  node.runRealtime(duration, stop);
  while (lcm.handleTimeout(0) > 0) {
  }
  EXPECT_GT(node.counters().messages_received, 10);
  EXPECT_EQ(node.watchdogState(), WatchdogState::Standing);
  ASSERT_FALSE(ctrl.stats.empty());
  EXPECT_EQ(ctrl.stats.back().watchdog, loop_stats_t::WATCHDOG_STANDING);
  EXPECT_EQ(ctrl.stats.back().messages_received, node.counters().messages_received);
  // The body stayed up (issue 9: never below 50 % of the standing height).
  for (const auto& s : ctrl.states) EXPECT_GT(s.body_pos[2], 0.5 * model.config.robot.stand_height_m);
}

}  // namespace
}  // namespace hexapod::sim
