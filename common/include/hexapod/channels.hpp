// The values both processes share, each in one place on the C++ side: the
// LCM channel names (README, "Channels") and the processes' SCHED_FIFO
// priorities. The Python side's home is tools/hexapod_tools/constants.py;
// tests/python/test_one_home.py checks that the two agree and that no other
// source spells a channel name out.
#pragma once

namespace hexapod {

namespace channels {
inline constexpr const char* kJointTargets = "HEXAPOD_JOINT_TARGETS";
inline constexpr const char* kState = "HEXAPOD_STATE";
inline constexpr const char* kCpg = "HEXAPOD_CPG";
inline constexpr const char* kGaitCommand = "HEXAPOD_GAIT_COMMAND";  // gait_command_t, deprecated
inline constexpr const char* kGaitCommandV2 = "HEXAPOD_GAIT_COMMAND_V2";
inline constexpr const char* kLegCommand = "HEXAPOD_LEG_COMMAND";
inline constexpr const char* kTerrain = "HEXAPOD_TERRAIN";  // terrain_under_feet_t, steps and heightfields
inline constexpr const char* kControllerStats = "HEXAPOD_CONTROLLER_STATS";
inline constexpr const char* kSimStats = "HEXAPOD_SIM_STATS";
}  // namespace channels

// SCHED_FIFO priorities asked for in real time (requestRealtime). The
// controller is far above everything else; its loop thread one step above
// LCM's receive thread, which wakes for every packet on the group and at equal
// priority delays the loop's wake-up. The simulator sits below the logger
// that tools/hexapod run starts at 20 (constants.py), so the log keeps up.
inline constexpr int kControllerFifoPriority = 80;
inline constexpr int kControllerLoopPriorityStep = 1;
inline constexpr int kSimulatorFifoPriority = 10;

}  // namespace hexapod
