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
