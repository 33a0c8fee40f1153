#include "hexapod/sim/rollout.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "hexapod/motion/gait_schedule.hpp"
#include "hexapod/state_checks.hpp"

namespace hexapod::sim {

motion::GaitSelection gaitsWalked(const Config& config, const RolloutOptions& options) {
  motion::GaitSelection walked{};
  auto walk = [&walked](Gait gait) {
    if (gait != Gait::Stand) walked[static_cast<std::size_t>(gait)] = true;
  };
  walk(config.gait.initial_gait == Gait::Stand ? Gait::Tripod : config.gait.initial_gait);
  walk(options.gait);
  if (!options.schedule.empty()) {
    const GaitSchedule schedule = GaitSchedule::parse(options.schedule);  // named: entries() refers into it
    for (const ScheduleEntry& entry : schedule.entries()) {
      if (entry.has_gait) walk(entry.gait);
      if (entry.has_leg_failure) walk(Gait::Wave);  // the five-leg gait walks the wave's DMPs
    }
  }
  if (const RolloutCheckpoint* resume = options.resume_from) {
    const motion::LocomotionState& s = resume->controller;
    walk(s.walking_gait);
    for (const motion::GaitBlend* blend : {&s.from, &s.to, &s.current}) {
      for (int g = 0; g < kNumWalkingGaits; ++g) {
        if (blend->forcing_weight[g] != 0.0) walked[static_cast<std::size_t>(g)] = true;
      }
    }
  }
  return walked;
}

RolloutResult rollout(const Config& config, const motion::GaitLibrary& library, const RolloutOptions& options) {
  RolloutResult result;
  const SimModel model = SimModel::fromConfig(config);
  Simulation sim(model);
  // The controller node: reset, then the --gait if it is not the config's.
  motion::LocomotionController controller(config, library);
  controller.reset();
  const RolloutCheckpoint* resume = options.resume_from;
  if (!resume && options.gait != config.gait.initial_gait && !controller.requestGait(options.gait, 0.0, 0.0)) {
    result.stopped = "the controller refused the gait";
    return result;
  }
  GaitSchedule schedule = options.schedule.empty() ? GaitSchedule() : GaitSchedule::parse(options.schedule);
  motion::SensedState sensed;
  motion::JointTargets targets;
  motion::CpgOutput cpg;
  SimState state;
  if (resume) {
    // A checkpoint of another config (physics or control rate) or schedule
    // would go on from a state this run could not have reached.
    if (resume->control_periods < 0 || resume->sim.steps != resume->control_periods * model.steps_per_control ||
        resume->schedule_entries_taken > schedule.entries().size()) {
      result.stopped = "the checkpoint is not of this config and schedule";
      return result;
    }
    controller.restore(resume->controller);
    sim.restore(resume->sim);
    for (std::size_t i = 0; i < resume->schedule_entries_taken; ++i) {
      schedule.takeDue(std::numeric_limits<double>::infinity());
    }
    result.control_periods = resume->control_periods;
  }
  sim.snapshot(state);
  std::size_t entries_taken = resume ? resume->schedule_entries_taken : 0;
  const std::size_t periods = static_cast<std::size_t>(std::ceil(options.duration_s / model.control_period_s));
  const std::size_t periods_left =
      periods > static_cast<std::size_t>(result.control_periods) ? periods - result.control_periods : 0;
  const bool keep_terrain = options.keep_states && !model.terrain.planar();
  if (options.keep_states) {
    result.states.reserve(periods_left + 1);
    result.states.push_back(state);
  }
  if (keep_terrain) {
    result.terrain.reserve(periods_left + 1);
    result.terrain.push_back(terrainUnderFeet(model.terrain, state));
  }
  if (options.keep_ticks) result.ticks.reserve(periods_left + 1);
  // ControllerNode::onState, then runTick at the state's time.
  auto controllerTick = [&] {
    motion::senseState(state, sensed);
    controller.setSensedState(sensed);
    if (const ScheduleEntry* due = schedule.takeDue(state.t)) {
      ++entries_taken;
      // The controller node publishes an accepted leg failure on
      // HEXAPOD_LEG_COMMAND before this tick's targets, and the simulator
      // node applies it before the targets.
      if (motion::applyScheduleEntry(*due, controller) && due->has_leg_failure) {
        sim.setLegFailure(due->leg, due->leg_failure);
      }
    }
    controller.step(targets, cpg);
    if (options.keep_ticks) result.ticks.push_back({state.t, targets, cpg});
  };
  while (options.duration_s <= 0 || sim.time() < options.duration_s - 1e-9) {
    if (result.control_periods == options.checkpoint_at) {
      RolloutCheckpoint& c = result.checkpoint;
      c.control_periods = result.control_periods;
      c.controller = controller.state();
      sim.checkpoint(c.sim);
      c.schedule_entries_taken = entries_taken;
      result.checkpointed = true;
      result.stopped = "checkpointed at control period " + std::to_string(result.control_periods);
      break;
    }
    if (!stateIsFinite(state)) {  // the controller node's check (checkRobotState)
      result.stopped = "a state that is not finite (the controller refuses it)";
      break;
    }
    controllerTick();
    // SimulatorNode::onTargets and runLockstep.
    // The simulator node's field checks (checkJointTargets).
    if (!allFinite(targets.q) || !allFinite(targets.qd) || !jointTargetsWithinLimits(targets.q, config.robot)) {
      result.stopped = "targets the simulator refuses (not finite or outside the joint limits)";
      break;
    }
    sim.setTargets(targets.q, targets.qd);
    sim.advance(model.steps_per_control);
    ++result.control_periods;
    sim.snapshot(state);
    if (options.keep_states) result.states.push_back(state);
    if (keep_terrain) result.terrain.push_back(terrainUnderFeet(model.terrain, state));
  }
  result.completed = result.stopped.empty();
  // The controller node ticks on the last state too (the simulator has
  // stopped and never applies it): the log of a run has that tick's messages.
  if (result.completed && options.keep_ticks && stateIsFinite(state)) controllerTick();
  result.falls = sim.fallStats();
  result.physics_steps = sim.steps();
  result.retaken_steps = sim.timing().retaken_steps;
  result.ground = sim.groundStats();
  return result;
}

}  // namespace hexapod::sim
