// The C++ side of the schema checks: the shared vector decodes back to itself,
// and bytes of one type are refused when decoded as another.
#include <gtest/gtest.h>

#include <vector>

#include "lcm_vectors.hpp"

namespace hexapod::test {
namespace {

template <typename Msg>
std::vector<unsigned char> encode(const Msg& msg) {
  std::vector<unsigned char> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  return bytes;
}

TEST(LcmTypes, SharedVectorRoundTripsThroughBytes) {
  const robot_state_t sent = vectorRobotState();
  const auto bytes = encode(sent);
  robot_state_t got;
  ASSERT_EQ(got.decode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  EXPECT_EQ(got.seq, sent.seq);
  EXPECT_EQ(got.grf[5][2], sent.grf[5][2]);
  EXPECT_EQ(got.contact[1], sent.contact[1]);
  EXPECT_EQ(encode(got), bytes);
}

// lcm-gen's decoders write each double through an int64_t pointer
// (lcm_coretypes.h), which strict aliasing lets GCC ignore: with -O3 it read
// a value-initialised message's doubles back as the zeros it had put there,
// and `replay --check` compared one target of 201 (issue 13). The types'
// target builds every user with -fno-strict-aliasing; this fails without it.
// The pattern of checkLog: a fresh, zeroed message per event, its time
// compared with the previous one's.
int distinctTimes(const std::vector<std::vector<unsigned char>>& events) {
  int distinct = 0;
  double last_t = -1;
  for (const auto& bytes : events) {
    joint_targets_t received{};
    if (received.decode(bytes.data(), 0, static_cast<int>(bytes.size())) != static_cast<int>(bytes.size())) continue;
    if (received.t == last_t) continue;
    last_t = received.t;
    ++distinct;
  }
  return distinct;
}

TEST(LcmTypes, DecodingIntoAZeroedMessageOverwritesItsDoubles) {
  std::vector<std::vector<unsigned char>> events;
  joint_targets_t sent = vectorJointTargets();
  for (int k = 0; k < 5; ++k) {
    sent.t = 0.01 * (k + 1);
    events.push_back(encode(sent));
  }
  EXPECT_EQ(distinctTimes(events), 5);
  joint_targets_t received{};
  ASSERT_EQ(received.decode(events.back().data(), 0, static_cast<int>(events.back().size())),
            static_cast<int>(events.back().size()));
  EXPECT_EQ(received.t, sent.t);
  for (int j = 0; j < 12; ++j) EXPECT_EQ(received.q[j], sent.q[j]) << j;
}

TEST(LcmTypes, DecodingBytesAsAnotherTypeFailsCleanly) {
  const auto targets = encode(vectorJointTargets());
  const auto state = encode(vectorRobotState());
  const auto stats = encode(vectorLoopStats());
  robot_state_t as_state;
  EXPECT_LT(as_state.decode(targets.data(), 0, static_cast<int>(targets.size())), 0);
  joint_targets_t as_targets;
  EXPECT_LT(as_targets.decode(state.data(), 0, static_cast<int>(state.size())), 0);
  cpg_state_t as_cpg;
  EXPECT_LT(as_cpg.decode(stats.data(), 0, static_cast<int>(stats.size())), 0);
}

TEST(LcmTypes, TruncatedBytesFailCleanly) {
  const auto state = encode(vectorRobotState());
  robot_state_t got;
  for (int cut : {0, 4, 8, 100, static_cast<int>(state.size()) - 1}) {
    EXPECT_LT(got.decode(state.data(), 0, cut), 0) << "cut at " << cut;
  }
}

}  // namespace
}  // namespace hexapod::test

#include "hexapod/message_checks.hpp"

namespace hexapod::test {
namespace {

// Found by tests/fuzz/fuzz_messages.cpp: lcm-gen 1.3.1's string decoder throws
// on a zero length and reads far past the payload on a negative one.
TEST(LcmTypes, AGaitCommandWithABadStringLengthIsRefusedWithoutThrowing) {
  gait_command_t cmd;
  cmd.gait = "wave";
  auto bytes = encode(cmd);
  gait_command_t got;
  ASSERT_TRUE(decodeMessage(bytes.data(), static_cast<uint32_t>(bytes.size()), got));
  EXPECT_EQ(got.gait, "wave");
  for (uint32_t length : {0u, 0xffffffffu, 0x80000000u, 4u, 6u}) {
    bytes[16] = static_cast<uint8_t>(length >> 24);
    bytes[17] = static_cast<uint8_t>(length >> 16);
    bytes[18] = static_cast<uint8_t>(length >> 8);
    bytes[19] = static_cast<uint8_t>(length);
    EXPECT_FALSE(decodeMessage(bytes.data(), static_cast<uint32_t>(bytes.size()), got)) << length;
  }
}

}  // namespace
}  // namespace hexapod::test
