// The simulator process's loop: LCM in and out around a Simulation, in
// lock-step or real-time mode (docs/simulator.md gives the protocol).
//   in:  HEXAPOD_JOINT_TARGETS (joint_targets_t), validated before use
//   out: HEXAPOD_STATE (robot_state_t), HEXAPOD_SIM_STATS (loop_stats_t, ~1 Hz),
//        and on steps and heightfields HEXAPOD_TERRAIN (terrain_under_feet_t)
//        with each state, its seq and utime
#pragma once

#include <hexapod/joint_targets_t.hpp>
#include <hexapod/leg_command_t.hpp>
#include <hexapod/loop_stats_t.hpp>
#include <hexapod/robot_state_t.hpp>
#include <hexapod/terrain_under_feet_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cstdint>
#include <string>

#include "hexapod/channels.hpp"
#include "hexapod/periodic_loop.hpp"
#include "hexapod/sim/simulation.hpp"
#include "hexapod/sim/target_validation.hpp"
#include "hexapod/sim/terrain_under_feet.hpp"
#include "hexapod/sim/watchdog.hpp"

namespace hexapod::sim {

// The physics' state as HEXAPOD_STATE carries it; utime and seq are the node's.
void toStateMessage(const SimState& state, robot_state_t& msg);
// The terrain under the feet as HEXAPOD_TERRAIN carries it (kind from the
// terrain's params); utime and seq are the state's it goes with, the node's.
void toTerrainMessage(const TerrainUnderFeet& under, TerrainKind kind, terrain_under_feet_t& msg);

inline constexpr const char* kTargetsChannel = channels::kJointTargets;
inline constexpr const char* kStateChannel = channels::kState;
inline constexpr const char* kLegCommandChannel = channels::kLegCommand;
inline constexpr const char* kStatsChannel = channels::kSimStats;
inline constexpr const char* kTerrainChannel = channels::kTerrain;

enum class Mode { Lockstep, Realtime };

// Fault injection (off by default): targets that pass validation are dropped
// on receipt, as if lost on the wire. Whether a target is dropped is a
// function of the seed and the target's tick (its t in control periods), not
// of timing: a lock-step run with drops is still deterministic, and a re-send
// of a dropped tick is dropped too. In lock-step a dropped target for the
// current time still advances the simulation by one control period on the
// previous segment (which ends at its target and then holds), so a loss costs
// one tick of tracking, never a stall.
struct FaultInjection {
  double drop_targets = 0;  // share of targets dropped, [0, 1]
  uint64_t drop_seed = 0;
};

// Whether the target for `tick` is dropped (splitmix64 of seed and tick).
bool dropTarget(const FaultInjection& f, int64_t tick);

struct NodeCounters {
  int64_t messages_received = 0;  // accepted targets
  int64_t rejected_messages = 0;
  int64_t wrong_type_messages = 0;
  int64_t states_published = 0;
  int64_t terrain_published = 0;   // terrain_under_feet_t, one per state on steps and heightfields
  int64_t states_republished = 0;  // lock-step: same t again after 0.1 s without a target
  int64_t stats_published = 0;
  int64_t control_periods = 0;
  int64_t dropped_targets = 0;     // fault injection: valid targets discarded on receipt
  int64_t periods_without_target = 0;  // lock-step: periods advanced on a dropped target
  int64_t sessions = 0;            // controller sessions: 1 + restarts accepted after the watchdog fired
  int64_t held_steps = 0;          // physics steps run on the watchdog's command (holding or ramping to stand)
  int64_t leg_commands = 0;        // accepted leg_command_t (HEXAPOD_LEG_COMMAND), repeats included
};

// The end-of-run line on the falls and the watchdog, which tools/hexapod run
// reads (tools/hexapod_tools/run.py, parse_fall_line):
//   hexapod-simulator: ground contacts of the body and leg links: L of N physics steps (body B),
//   first at t = T s, body first at t = T s, body's lowest point z = Z m; watchdog held H of N steps
// with "none" for a time that never came.
std::string fallLine(const FallStats& falls, int64_t steps, int64_t held_steps);
// The stiff ground integrator's end-of-run line: touchdowns, lift-offs, the
// worst physics step's CVODE steps and roots (what bounds a step's cost), its
// failures (each such step used the explicit force), and the steps retaken in
// substeps for a touchdown or lift-off in them.
std::string groundLine(const GroundStats& ground, int64_t retaken_steps);

class SimulatorNode {
 public:
  // The node keeps references to model and lcm: both must outlive it.
  SimulatorNode(const SimModel& model, lcm::LCM& lcm, WorldOptions options = {});
  ~SimulatorNode();

  // Run for duration_s of simulated time (0: until stop). Both publish the
  // final stats before returning.
  void runLockstep(double duration_s, const std::atomic<bool>& stop);
  void runRealtime(double duration_s, const std::atomic<bool>& stop);

  void setFaultInjection(const FaultInjection& f) { faults_ = f; }

  const NodeCounters& counters() const { return counters_; }
  const Simulation& simulation() const { return sim_; }
  WatchdogState watchdogState() const { return watchdog_.state(); }
  double lockstepRepublishS() const { return 0.1; }
  // Lock-step: monotonicNs() when the first target was taken, 0 before. The
  // wait before it (the controller starting and subscribing, up to one
  // republish interval) is start-up, not the round trip of a tick, so the
  // lock-step real-time factor is timed from here (bench.py, docs/benchmarks.md).
  int64_t firstTargetNs() const { return first_target_ns_; }

 private:
  void onTargets(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  // A leg limp, locked or restored at once (Simulation::setLegFailure). In
  // lock-step the controller's schedule sends it before the tick's targets,
  // so the leg fails from that control period on, as in the rollout.
  void onLegCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void publishState();
  void publishStats(int64_t period_ns, const TimingSummary& t);
  // At once when the watchdog changes state, otherwise once a second.
  void publishStatsWhenDue(int64_t period_ns, TimingWindow& window, int64_t& stats_due_ns);
  void applyWatchdog(double now_s);
  // Real time, between physics steps: waits on LCM until shortly before the
  // next step's deadline, taking each target as it arrives (stamped with its
  // arrival) and waking for the watchdog's own deadline, so the watchdog's
  // resolution is not the physics step's.
  void idleUntil(int64_t deadline_ns, int64_t start_ns, int64_t period_ns, TimingWindow& window);
  // Publishes the stats at once when the watchdog state changed since the
  // last stats message, so the log shows each transition at its time.
  bool watchdogChanged() const { return watchdog_.state() != reported_watchdog_; }
  // Whether the joints follow the watchdog's command, not the controller's.
  bool commandHeld() const {
    return watchdog_.state() == WatchdogState::Holding || watchdog_.state() == WatchdogState::Standing;
  }
  // At the end of a run, on stdout: fallLine() of this run, then with the
  // cvode ground model its groundLine().
  void printFallLine() const;

  const SimModel& model_;
  lcm::LCM& lcm_;
  lcm::Subscription* subscription_ = nullptr;
  lcm::Subscription* leg_subscription_ = nullptr;
  Simulation sim_;
  Watchdog watchdog_;
  TargetHistory history_;
  NodeCounters counters_;
  Mode mode_ = Mode::Lockstep;
  bool pending_ = false;  // a target waits for the next control-period boundary (lock-step: the one for the current time)
  bool lost_tick_ = false;  // lock-step: the current time's target was dropped (fault injection)
  FaultInjection faults_;
  WatchdogState reported_watchdog_ = WatchdogState::Waiting;
  std::array<double, kNumJoints> pending_q_{}, pending_qd_{};
  double realtime_now_s_ = 0;  // real time: wall seconds since the loop started
  int64_t first_target_ns_ = 0;
  int64_t state_seq_ = 0, stats_seq_ = 0;
  SimState state_{};
  robot_state_t state_msg_{};
  terrain_under_feet_t terrain_msg_{};
  loop_stats_t stats_msg_{};
};

}  // namespace hexapod::sim
