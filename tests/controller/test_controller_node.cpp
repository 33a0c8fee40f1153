// The controller process's core, without a network: lock-step ticks on the
// state's time, validation of what arrives, and no allocation per tick.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "allocation_counter.hpp"
#include "controller_node.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace hexapod {
namespace {

// Keeps the last message of each channel in fixed storage: recording must not
// allocate, or it would hide the node's own allocations.
class RecordingSink : public MessageSink {
 public:
  void publish(const char* channel, const uint8_t* data, int size) override {
    if (std::strcmp(channel, channels::kJointTargets) == 0) {
      ++targets;
      last_targets.decode(data, 0, size);
    } else if (std::strcmp(channel, channels::kCpg) == 0) {
      ++cpg;
      last_cpg.decode(data, 0, size);
    } else if (std::strcmp(channel, channels::kControllerStats) == 0) {
      ++stats;
      last_stats.decode(data, 0, size);
    } else if (std::strcmp(channel, channels::kLegCommand) == 0) {
      ++leg_commands;
      targets_before_leg_command = targets;
      last_leg.decode(data, 0, size);
      std::memcpy(last_leg_bytes.data(), data, std::min<std::size_t>(size, last_leg_bytes.size()));
      last_leg_size = size;
    }
  }
  int targets = 0, cpg = 0, stats = 0, leg_commands = 0;
  int targets_before_leg_command = -1;
  leg_command_t last_leg{};
  std::array<uint8_t, 64> last_leg_bytes{};
  int last_leg_size = 0;
  joint_targets_t last_targets{};
  cpg_state_t last_cpg{};
  loop_stats_t last_stats{};
};

template <typename Msg>
std::vector<uint8_t> bytesOf(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

class ControllerNodeTest : public ::testing::Test {
 protected:
  ControllerNodeTest()
      : config(loadConfig(defaultConfigPath())), library(motion::GaitLibrary::train(config)) {}

  std::unique_ptr<ControllerNode> makeNode(bool lockstep) {
    ControllerOptions options;
    options.lockstep = lockstep;
    options.initial_gait = Gait::Tripod;
    return std::make_unique<ControllerNode>(config, library, sink, options);
  }
  std::vector<uint8_t> state(int64_t seq, double t) {
    robot_state_t s{};
    s.seq = seq;
    s.t = t;
    s.body_quat[0] = 1;
    return bytesOf(s);
  }
  std::vector<uint8_t> command(const std::string& gait, double period, double transition) {
    gait_command_t c{};
    c.gait = gait;
    c.period = period;
    c.transition_s = transition;
    return bytesOf(c);
  }
  std::vector<uint8_t> commandV2(int64_t seq, int8_t gait, double stride, int8_t steering, double turn = 0,
                                 double heading = 0) {
    gait_command_v2_t c{};
    c.seq = seq;
    c.gait = gait;
    c.stride_scale = stride;
    c.steering = steering;
    c.turn_rate_rad_s = turn;
    c.heading_rad = heading;
    return bytesOf(c);
  }
  double dt() const { return 1.0 / config.controller.rate_hz; }

  Config config;
  motion::GaitLibrary library;
  RecordingSink sink;
};

TEST_F(ControllerNodeTest, LockstepTicksOncePerNewStateAtTheStatesTime) {
  auto node = makeNode(true);
  for (int k = 0; k < 5; ++k) {
    const auto bytes = state(k, k * dt());
    node->onState(bytes.data(), static_cast<uint32_t>(bytes.size()));
    EXPECT_EQ(sink.targets, k + 1);
    EXPECT_EQ(sink.last_targets.t, k * dt());
    EXPECT_EQ(sink.last_targets.seq, k);
  }
  EXPECT_EQ(node->ticks(), 5);
}

TEST_F(ControllerNodeTest, ARepeatedStateResendsTheSameTargetsWithoutTicking) {
  auto node = makeNode(true);
  const auto first = state(0, 0.0), again = state(1, 0.0);
  node->onState(first.data(), static_cast<uint32_t>(first.size()));
  const joint_targets_t sent = sink.last_targets;
  node->onState(again.data(), static_cast<uint32_t>(again.size()));
  EXPECT_EQ(node->ticks(), 1);
  EXPECT_EQ(sink.targets, 2);
  EXPECT_EQ(sink.last_targets.seq, sent.seq + 1);
  EXPECT_EQ(std::memcmp(sink.last_targets.q, sent.q, sizeof sent.q), 0);
}

TEST_F(ControllerNodeTest, StatesGoingBackwardsOrNotFiniteAreRejected) {
  auto node = makeNode(true);
  const auto a = state(5, 1.0), older_seq = state(4, 1.5), older_t = state(6, 0.5);
  node->onState(a.data(), static_cast<uint32_t>(a.size()));
  node->onState(older_seq.data(), static_cast<uint32_t>(older_seq.size()));
  node->onState(older_t.data(), static_cast<uint32_t>(older_t.size()));
  robot_state_t bad{};
  bad.seq = 7;
  bad.t = 2.0;
  bad.q[3] = std::numeric_limits<double>::quiet_NaN();
  const auto nan = bytesOf(bad);
  node->onState(nan.data(), static_cast<uint32_t>(nan.size()));
  EXPECT_EQ(node->rejectedMessages(), 3);
  EXPECT_EQ(node->ticks(), 1);
}

TEST_F(ControllerNodeTest, AMessageOfTheWrongTypeIsCountedAndIgnored) {
  auto node = makeNode(true);
  const auto wrong = bytesOf(joint_targets_t{});
  node->onState(wrong.data(), static_cast<uint32_t>(wrong.size()));
  node->onGaitCommand(wrong.data(), static_cast<uint32_t>(wrong.size()), 0.0);
  EXPECT_EQ(node->wrongTypeMessages(), 2);
  EXPECT_EQ(node->ticks(), 0);
}

TEST_F(ControllerNodeTest, BadGaitCommandsAreRefusedAndTheGaitStays) {
  auto node = makeNode(false);
  for (const auto& bad : {command("gallop", 0, 0), command("wave", -1, 0), command("wave", 0.01, 0),
                          command("wave", std::nan(""), 0), command("wave", 0, -2)}) {
    node->onGaitCommand(bad.data(), static_cast<uint32_t>(bad.size()), 10.0 * node->rejectedMessages());
  }
  EXPECT_EQ(node->rejectedMessages(), 5);
  for (int k = 0; k < 10; ++k) node->tick();
  EXPECT_EQ(sink.last_cpg.gait, static_cast<int8_t>(Gait::Tripod));
}

TEST_F(ControllerNodeTest, AValidGaitCommandChangesTheGaitAndTheRateLimitHolds) {
  auto node = makeNode(false);
  const auto wave = command("wave", 0, 1.0), ripple = command("ripple", 0, 1.0);
  node->onGaitCommand(wave.data(), static_cast<uint32_t>(wave.size()), 100.0);
  node->onGaitCommand(ripple.data(), static_cast<uint32_t>(ripple.size()),
                      100.0 + config.controller.gait_command_min_interval_s / 2);
  EXPECT_EQ(node->rejectedMessages(), 1);
  for (int k = 0; k < 200; ++k) node->tick();
  EXPECT_EQ(sink.last_cpg.gait, static_cast<int8_t>(Gait::Wave));
  EXPECT_EQ(sink.last_targets.gait, static_cast<int8_t>(Gait::Wave));
}

TEST_F(ControllerNodeTest, TheScheduleSwitchesGaitAtItsControllerTime) {
  ControllerOptions options;
  options.lockstep = true;
  options.schedule = GaitSchedule::parse("0:tripod,0.5:ripple");
  ControllerNode node(config, library, sink, options);
  for (int k = 0; k < 100; ++k) {
    const auto bytes = state(k, k * dt());
    node.onState(bytes.data(), static_cast<uint32_t>(bytes.size()));
    const int8_t expected = k * dt() < 0.5 - 1e-9 ? 0 : 1;
    ASSERT_EQ(sink.last_cpg.gait, expected) << "tick " << k;
  }
}

// Issue 15, item 4: a schedule's leg entry goes to the simulator on
// HEXAPOD_LEG_COMMAND before the tick's targets; the node hears it back as a
// repeat; a leg command from anyone else fails or restores the leg.
TEST_F(ControllerNodeTest, AScheduledLegFailureIsPublishedBeforeItsTicksTargets) {
  ControllerOptions options;
  options.lockstep = true;
  options.schedule = GaitSchedule::parse("0:tripod,0.5:limp=2");
  ControllerNode node(config, library, sink, options);
  for (int k = 0; k <= 50; ++k) {
    const auto bytes = state(k, k * dt());
    node.onState(bytes.data(), static_cast<uint32_t>(bytes.size()));
  }
  ASSERT_EQ(sink.leg_commands, 1);
  EXPECT_EQ(sink.targets_before_leg_command, 50) << "ticks 0-49's targets, not tick 50's";
  EXPECT_EQ(sink.last_leg.leg_index, 1);
  EXPECT_EQ(sink.last_leg.action, leg_command_t::ACTION_LIMP);
  EXPECT_EQ(node.controller().failedLeg(), 1);
  const double progress = node.controller().state().progress;
  node.onLegCommand(sink.last_leg_bytes.data(), static_cast<uint32_t>(sink.last_leg_size));  // its own, heard back
  EXPECT_EQ(node.controller().state().progress, progress);
  EXPECT_EQ(node.rejectedMessages(), 0);
}

TEST_F(ControllerNodeTest, LegCommandsFailAndRestoreALegAndBadOnesAreRefused) {
  auto node = makeNode(false);
  auto send = [&](int leg, int action) {
    leg_command_t c{};
    c.leg_index = static_cast<int8_t>(leg);
    c.action = static_cast<int8_t>(action);
    const auto bytes = bytesOf(c);
    node->onLegCommand(bytes.data(), static_cast<uint32_t>(bytes.size()));
  };
  send(4, leg_command_t::ACTION_LOCK);
  EXPECT_EQ(node->controller().failedLeg(), 4);
  EXPECT_EQ(node->rejectedMessages(), 0);
  send(1, leg_command_t::ACTION_LIMP);  // a second leg while one is out
  send(6, leg_command_t::ACTION_LIMP);
  send(-1, leg_command_t::ACTION_RESTORE);
  send(2, 3);
  EXPECT_EQ(node->rejectedMessages(), 4);
  EXPECT_EQ(node->controller().failedLeg(), 4);
  send(4, leg_command_t::ACTION_RESTORE);
  EXPECT_EQ(node->controller().failedLeg(), -1);
  const auto wrong = state(0, 0.0);
  node->onLegCommand(wrong.data(), static_cast<uint32_t>(wrong.size()));
  EXPECT_EQ(node->wrongTypeMessages(), 1);
}

TEST_F(ControllerNodeTest, StatsCarryTheCounters) {
  auto node = makeNode(true);
  const auto wrong = bytesOf(joint_targets_t{});
  node->onState(wrong.data(), static_cast<uint32_t>(wrong.size()));
  node->publishStats(TimingSummary{}, 10'000'000);
  EXPECT_EQ(sink.last_stats.wrong_type_messages, 1);
  EXPECT_EQ(sink.last_stats.watchdog, loop_stats_t::WATCHDOG_WAITING);
  EXPECT_EQ(sink.last_stats.period_ns, 10'000'000);
}

// The control loop: decode and check the state, run the controller step,
// encode and publish targets and CPG state. None of it may allocate.
TEST_F(ControllerNodeTest, TheControlLoopAllocatesNothing) {
  auto lockstep = makeNode(true);
  auto realtime = makeNode(false);
  std::vector<std::vector<uint8_t>> states;
  for (int k = 0; k < 2000; ++k) states.push_back(state(k, k * dt()));
  const auto cmd = command("wave", 0, 1.0);
  test::armAllocationCounter();
  for (int k = 0; k < 1000; ++k) lockstep->onState(states[k].data(), static_cast<uint32_t>(states[k].size()));
  // A gait name fits std::string's small buffer, so decoding a command does not allocate.
  lockstep->onGaitCommand(cmd.data(), static_cast<uint32_t>(cmd.size()), 1.0);
  for (int k = 1000; k < 2000; ++k) lockstep->onState(states[k].data(), static_cast<uint32_t>(states[k].size()));
  for (int k = 0; k < 2000; ++k) realtime->tick();
  const long allocations = test::disarmAllocationCounter();
  EXPECT_EQ(allocations, 0) << (test::countsMalloc() ? "malloc and new" : "new only") << " counted";
  EXPECT_EQ(lockstep->ticks(), 2000);
}

// Sensory feedback (controller.feedback): the node decodes each state's
// contact and normal force for the controller. States whose feet touch down
// early (a contact pattern 10 % faster than the CPG's tripod) move the phases
// away from open loop's; the same states give the same phases (lock-step
// determinism); and the loop with feedback allocates nothing.
std::vector<std::vector<uint8_t>> touchdownStates(int count, double dt) {
  std::vector<std::vector<uint8_t>> out;
  for (int k = 0; k < count; ++k) {
    robot_state_t s{};
    s.seq = k;
    s.t = k * dt;
    s.body_quat[0] = 1;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double cycle = 1.1 * s.t + (leg % 2 == 0 ? 0.0 : 0.5);  // tripod groups {1, 3, 5}, {2, 4, 6}
      s.contact[leg] = cycle - std::floor(cycle) < 0.5;
      s.grf[leg][2] = s.contact[leg] ? 26.0 : 0.0;
    }
    out.push_back(bytesOf(s));
  }
  return out;
}

TEST_F(ControllerNodeTest, TheStatesContactAndLoadReachTheFeedbackDeterministically) {
  const auto states = touchdownStates(600, dt());
  auto phasesWith = [&](FeedbackLaw law) {
    config.controller.feedback.law = law;
    auto node = makeNode(true);
    std::vector<double> phases;
    for (const auto& b : states) {
      node->onState(b.data(), static_cast<uint32_t>(b.size()));
      phases.insert(phases.end(), sink.last_cpg.phase, sink.last_cpg.phase + kNumLegs);
    }
    return phases;
  };
  const auto open = phasesWith(FeedbackLaw::OpenLoop);
  for (FeedbackLaw law : {FeedbackLaw::Tegotae, FeedbackLaw::PhaseReset}) {
    const auto first = phasesWith(law), second = phasesWith(law);
    EXPECT_EQ(first, second) << static_cast<int>(law);
    double largest = 0;
    for (std::size_t i = 0; i < open.size(); ++i) largest = std::max(largest, std::abs(first[i] - open[i]));
    EXPECT_GT(largest, 0.1) << static_cast<int>(law);
  }
}

// The surface law reads the state's joint angles (its touchdown heights):
// they reach it through the node, and twice the same states give the same targets.
TEST_F(ControllerNodeTest, TheStatesJointAnglesReachTheSurfaceLawDeterministically) {
  auto states = touchdownStates(600, dt());
  for (auto& b : states) {  // every foot 0.27 m below its hip when it lands, the plan is 0.236 m
    robot_state_t s{};
    s.decode(b.data(), 0, static_cast<int>(b.size()));
    for (int leg = 0; leg < kNumLegs; ++leg) {
      s.q[hipIndex(leg)] = 0.0;
      s.q[kneeIndex(leg)] = -0.6;
    }
    b = bytesOf(s);
  }
  auto targetsWith = [&](FeedbackLaw law) {
    config.controller.feedback.law = law;
    auto node = makeNode(true);
    std::vector<double> q;
    for (const auto& b : states) {
      node->onState(b.data(), static_cast<uint32_t>(b.size()));
      q.insert(q.end(), sink.last_targets.q, sink.last_targets.q + kNumJoints);
    }
    return q;
  };
  const auto open = targetsWith(FeedbackLaw::OpenLoop);
  const auto first = targetsWith(FeedbackLaw::Surface), second = targetsWith(FeedbackLaw::Surface);
  EXPECT_EQ(first, second);
  double largest = 0;
  for (std::size_t i = 0; i < open.size(); ++i) largest = std::max(largest, std::abs(first[i] - open[i]));
  EXPECT_GT(largest, 0.005);  // rad: the swings move by the plan's d (4 mm) at most
}

TEST_F(ControllerNodeTest, TheControlLoopWithFeedbackAllocatesNothing) {
  for (FeedbackLaw law : {FeedbackLaw::Tegotae, FeedbackLaw::PhaseReset, FeedbackLaw::Surface}) {
    config.controller.feedback.law = law;
    auto lockstep = makeNode(true);
    auto realtime = makeNode(false);
    const auto states = touchdownStates(1000, dt());
    test::armAllocationCounter();
    for (const auto& b : states) {
      lockstep->onState(b.data(), static_cast<uint32_t>(b.size()));
      realtime->onState(b.data(), static_cast<uint32_t>(b.size()));
      realtime->tick();
    }
    const long allocations = test::disarmAllocationCounter();
    EXPECT_EQ(allocations, 0) << static_cast<int>(law);
    EXPECT_EQ(lockstep->ticks(), 1000);
  }
}

TEST(AllocationCounter, SeesAnAllocation) {
  test::armAllocationCounter();
  auto* p = new std::vector<double>(100);
  const long allocations = test::disarmAllocationCounter();
  delete p;
  EXPECT_GE(allocations, 2);
}

TEST(GaitSchedule, ParsesAndRefusesWithTheEntryNamed) {
  const GaitSchedule s = GaitSchedule::parse("0:tripod,10:ripple,20.5:wave");
  ASSERT_EQ(s.entries().size(), 3u);
  EXPECT_EQ(s.entries()[2].gait, Gait::Wave);
  EXPECT_DOUBLE_EQ(s.entries()[2].t_s, 20.5);
  for (const char* bad : {"", "0:tripod,5", "0:trot", "5:tripod,3:wave", "x:tripod", "-1:wave"}) {
    EXPECT_THROW(GaitSchedule::parse(bad), std::invalid_argument) << bad;
  }
}

// Issue 15's schema rule: the deprecated gait_command_t and its successor
// gait_command_v2_t both drive the controller, each on its own channel.
TEST_F(ControllerNodeTest, BothCommandTypesDriveTheController) {
  auto node = makeNode(false);
  double now = 0;
  auto send_v1 = [&](const std::string& gait) {
    const auto bytes = command(gait, 0, 0);
    node->onGaitCommand(bytes.data(), static_cast<uint32_t>(bytes.size()), now += 1.0);
  };
  auto send_v2 = [&](const std::vector<uint8_t>& bytes) {
    node->onGaitCommandV2(bytes.data(), static_cast<uint32_t>(bytes.size()), now += 1.0);
  };
  send_v1("ripple");
  node->tick();
  EXPECT_EQ(sink.last_cpg.gait, static_cast<int8_t>(Gait::Ripple));
  send_v2(commandV2(0, joint_targets_t::WAVE, 1.0, gait_command_v2_t::STEER_KEEP));
  node->tick();
  EXPECT_EQ(sink.last_cpg.gait, static_cast<int8_t>(Gait::Wave));
  EXPECT_EQ(node->controller().steering().mode, motion::SteeringMode::Off);
  send_v2(commandV2(1, gait_command_v2_t::KEEP_GAIT, -1.0, gait_command_v2_t::STEER_TURN_RATE, 0.05));
  EXPECT_EQ(node->controller().gait(), Gait::Wave);
  EXPECT_EQ(node->controller().steering().mode, motion::SteeringMode::TurnRate);
  EXPECT_EQ(node->controller().steering().turn_rate_rad_s, 0.05);
  send_v2(commandV2(2, gait_command_v2_t::KEEP_GAIT, 1.0, gait_command_v2_t::STEER_HEADING, 0, 1.5));
  EXPECT_EQ(node->controller().steering().mode, motion::SteeringMode::Heading);
  EXPECT_EQ(node->controller().steering().commanded_heading_rad, 1.5);
  send_v2(commandV2(3, gait_command_v2_t::KEEP_GAIT, 1.0, gait_command_v2_t::STEER_STRAIGHT));
  EXPECT_EQ(node->controller().steering().mode, motion::SteeringMode::Off);
  send_v1("tripod");  // the old type still works after the new one
  node->tick();
  EXPECT_EQ(sink.last_cpg.gait, static_cast<int8_t>(Gait::Tripod));
  EXPECT_EQ(node->rejectedMessages(), 0);
}

TEST_F(ControllerNodeTest, BadVersionTwoCommandsAreRefusedAndChangeNothing) {
  auto node = makeNode(false);
  double now = 0;
  const double nan = std::nan("");
  for (const auto& bad : {commandV2(0, 9, 1.0, 0), commandV2(0, 1, 2.0, 0), commandV2(0, 1, nan, 0),
                          commandV2(0, 1, 1.0, 7), commandV2(0, 1, 1.0, 1, INFINITY)}) {
    node->onGaitCommandV2(bad.data(), static_cast<uint32_t>(bad.size()), now += 1.0);
  }
  EXPECT_EQ(node->rejectedMessages(), 5);
  const auto first = commandV2(5, joint_targets_t::RIPPLE, 1.0, 0), stale = commandV2(4, joint_targets_t::WAVE, 1.0, 0);
  node->onGaitCommandV2(first.data(), static_cast<uint32_t>(first.size()), now += 1.0);
  node->onGaitCommandV2(stale.data(), static_cast<uint32_t>(stale.size()), now += 1.0);
  EXPECT_EQ(node->rejectedMessages(), 6) << "a seq not after the last applied one";
  const auto old_type = command("wave", 0, 0);  // the old type's bytes on the new channel
  node->onGaitCommandV2(old_type.data(), static_cast<uint32_t>(old_type.size()), now += 1.0);
  EXPECT_EQ(node->wrongTypeMessages(), 1);
  node->tick();
  EXPECT_EQ(sink.last_cpg.gait, static_cast<int8_t>(Gait::Ripple));
}

}  // namespace
}  // namespace hexapod
