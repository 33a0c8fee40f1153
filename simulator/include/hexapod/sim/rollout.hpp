// A rollout: the controller and the simulator in one process, with no LCM
// (issue 16, item 1). It takes the lock-step protocol's steps in the order
// the two nodes take them over LCM, so its states are those of
// `tools/hexapod run --mode lockstep` with the same config, gait, schedule
// and duration, bit for bit (tests/system/test_rollout.py):
//   the simulator's state at t -> the controller's sensed state, the gait
//   schedule's entry due at t, one controller tick -> targets for t -> the
//   simulator's checks, one control period of physics -> the state at t + T.
// Targets the simulator node would refuse (not finite, outside the joint
// limits) or a state the controller would refuse (not finite) end the
// rollout, where the processes would stall.
// A rollout can stop at any control period with a RolloutCheckpoint and
// another resume from it: the states from there on are those of the run that
// went on, bit for bit (tests/simulator/test_checkpoint.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hexapod/config.hpp"
#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/sim/sim_state.hpp"
#include "hexapod/sim/simulation.hpp"
#include "hexapod/sim/terrain_under_feet.hpp"

namespace hexapod::sim {

// A rollout stopped between two control periods, to be resumed: the
// controller's state before it ticks on the simulator's state, the
// simulator's checkpoint, and where the run is in its schedule. Plain and
// copyable.
struct RolloutCheckpoint {
  int64_t control_periods = 0;  // run before it (the simulator is at control_periods control periods)
  motion::LocomotionState controller;
  SimCheckpoint sim;
  std::size_t schedule_entries_taken = 0;  // the schedule's entries already applied
};

struct RolloutOptions {
  Gait gait = Gait::Tripod;  // the controller's --gait
  std::string schedule;      // the controller's --schedule ("0:tripod,8:ripple"), empty for none
  double duration_s = 20;    // simulated seconds, as the simulator's --duration
  bool keep_states = false;  // fill RolloutResult::states (one per control period, t = 0 first)
  bool keep_ticks = false;   // fill RolloutResult::ticks (what the controller sent at each tick, the
                             // last state's included, as the controller node ticks on it too)
  // Stop after this many control periods, before the controller ticks on the
  // state they reach, and fill RolloutResult::checkpoint. Negative: never. A
  // run that ends before it ends as it would without it.
  int64_t checkpoint_at = -1;
  // Start from this checkpoint (not copied: it must outlive the call) instead
  // of the standing robot, and go on to duration_s as the run it came from
  // would have: the same config, library and schedule give the same states
  // and ticks from it on, bit for bit. `gait` is then ignored (the
  // controller's state holds it). Null: start afresh.
  const RolloutCheckpoint* resume_from = nullptr;
};

// One controller tick: what the node publishes on HEXAPOD_JOINT_TARGETS and
// HEXAPOD_CPG at the state's time t.
struct RolloutTick {
  double t = 0;
  motion::JointTargets targets;
  motion::CpgOutput cpg;
};

// Resumed from a checkpoint, states and ticks start at the checkpoint's
// state, and the counts and fall stats are the whole run's, the part before
// the checkpoint included.
struct RolloutResult {
  std::vector<SimState> states;
  // With keep_states on terrain that is not a plane (steps, heightfields):
  // the terrain under the feet of each state, one per state, as the node
  // publishes it on HEXAPOD_TERRAIN. Empty on flat ground and slopes.
  std::vector<TerrainUnderFeet> terrain;
  std::vector<RolloutTick> ticks;
  int64_t control_periods = 0;
  bool completed = false;     // ran the whole duration
  std::string stopped;        // why not, when not
  FallStats falls;
  int64_t physics_steps = 0;
  int64_t retaken_steps = 0;  // physics steps retaken in substeps for a touchdown or lift-off (StepTiming)
  GroundStats ground;  // the stiff ground integrator's counters (this process's part of the run)
  bool checkpointed = false;  // stopped at options.checkpoint_at: `checkpoint` holds the run
  RolloutCheckpoint checkpoint;
};

RolloutResult rollout(const Config& config, const motion::GaitLibrary& library, const RolloutOptions& options);

// The walking gaits a rollout with these options can walk: the gait the
// controller starts in (the config's, tripod for stand), options.gait, every
// gait of the schedule and, resumed, every gait the checkpoint's controller
// blends. A library trained for these alone (GaitLibrary::train's selection)
// gives the states of one trained for all three, bit for bit, and saves the
// others' training: start-up is most of what a short rollout costs beyond
// its physics. Throws std::invalid_argument on a malformed schedule.
motion::GaitSelection gaitsWalked(const Config& config, const RolloutOptions& options);

}  // namespace hexapod::sim
