// Prints the shared test vector of every type as "<type> <hex bytes>", one
// line each, for the cross-language comparison in tests/python/test_lcm_types.py.
#include <cstdio>
#include <vector>

#include "lcm_vectors.hpp"

namespace {
template <typename Msg>
void print(const char* name, const Msg& msg) {
  std::vector<unsigned char> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  std::printf("%s ", name);
  for (unsigned char b : bytes) std::printf("%02x", b);
  std::printf("\n");
}
}  // namespace

int main() {
  using namespace hexapod::test;
  print("joint_targets_t", vectorJointTargets());
  print("robot_state_t", vectorRobotState());
  print("cpg_state_t", vectorCpgState());
  print("gait_command_t", vectorGaitCommand());
  print("gait_command_v2_t", vectorGaitCommandV2());
  print("leg_command_t", vectorLegCommand());
  print("loop_stats_t", vectorLoopStats());
  print("terrain_under_feet_t", vectorTerrainUnderFeet());
  return 0;
}
