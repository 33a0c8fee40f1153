// The simulator process's loop: LCM in and out around a Simulation, in
// lock-step or real-time mode (docs/simulator.md gives the protocol).
//   in:  HEXAPOD_JOINT_TARGETS (joint_targets_t), validated before use
//   out: HEXAPOD_STATE (robot_state_t), HEXAPOD_SIM_STATS (loop_stats_t, ~1 Hz)
#pragma once

#include <hexapod/joint_targets_t.hpp>
#include <hexapod/loop_stats_t.hpp>
#include <hexapod/robot_state_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cstdint>
#include <string>

#include "hexapod/periodic_loop.hpp"
#include "hexapod/sim/simulation.hpp"
#include "hexapod/sim/target_validation.hpp"
#include "hexapod/sim/watchdog.hpp"

namespace hexapod::sim {

inline constexpr const char* kTargetsChannel = "HEXAPOD_JOINT_TARGETS";
inline constexpr const char* kStateChannel = "HEXAPOD_STATE";
inline constexpr const char* kStatsChannel = "HEXAPOD_SIM_STATS";

enum class Mode { Lockstep, Realtime };

struct NodeCounters {
  int64_t messages_received = 0;  // accepted targets
  int64_t rejected_messages = 0;
  int64_t wrong_type_messages = 0;
  int64_t states_published = 0;
  int64_t states_republished = 0;  // lock-step: same t again after 0.1 s without a target
  int64_t stats_published = 0;
  int64_t control_periods = 0;
};

class SimulatorNode {
 public:
  // The node keeps references to model and lcm: both must outlive it.
  SimulatorNode(const SimModel& model, lcm::LCM& lcm, WorldOptions options = {});
  ~SimulatorNode();

  // Run for duration_s of simulated time (0: until stop). Both publish the
  // final stats before returning.
  void runLockstep(double duration_s, const std::atomic<bool>& stop);
  void runRealtime(double duration_s, const std::atomic<bool>& stop);

  const NodeCounters& counters() const { return counters_; }
  const Simulation& simulation() const { return sim_; }
  WatchdogState watchdogState() const { return watchdog_.state(); }
  double lockstepRepublishS() const { return 0.1; }

 private:
  void onTargets(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void publishState();
  void publishStats(int64_t period_ns, const TimingSummary& t);
  void applyWatchdog(double now_s);

  const SimModel& model_;
  lcm::LCM& lcm_;
  lcm::Subscription* subscription_ = nullptr;
  Simulation sim_;
  Watchdog watchdog_;
  TargetHistory history_;
  NodeCounters counters_;
  Mode mode_ = Mode::Lockstep;
  bool pending_ = false;  // lock-step: a target for the current time arrived
  std::array<double, kNumJoints> pending_q_{}, pending_qd_{};
  double realtime_now_s_ = 0;  // real time: wall seconds since the loop started
  int64_t state_seq_ = 0, stats_seq_ = 0;
  robot_state_t state_msg_{};
  loop_stats_t stats_msg_{};
};

}  // namespace hexapod::sim
