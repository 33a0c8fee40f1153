#include "hexapod/sim/rollout.hpp"

#include <cmath>

#include "hexapod/motion/gait_schedule.hpp"

namespace hexapod::sim {

namespace {

bool finite(const double* x, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i])) return false;
  }
  return true;
}

// The controller's check of a received state (checkRobotState).
bool stateIsFinite(const SimState& s) {
  return std::isfinite(s.t) && finite(s.body_pos, 3) && finite(s.body_quat, 4) && finite(s.body_vel, 3) &&
         finite(s.body_omega, 3) && finite(s.q, kNumJoints) && finite(s.qd, kNumJoints) &&
         finite(s.tau, kNumJoints) && finite(&s.foot_pos[0][0], 3 * kNumLegs) && finite(&s.grf[0][0], 3 * kNumLegs);
}

// The simulator node's check of received targets (checkJointTargets).
bool targetsAccepted(const motion::JointTargets& out, const RobotParams& robot) {
  if (!finite(out.q.data(), kNumJoints) || !finite(out.qd.data(), kNumJoints)) return false;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double hip = out.q[hipIndex(leg)], knee = out.q[kneeIndex(leg)];
    if (hip < robot.hip_min_rad || hip > robot.hip_max_rad || knee < robot.knee_min_rad || knee > robot.knee_max_rad) {
      return false;
    }
  }
  return true;
}

}  // namespace

RolloutResult rollout(const Config& config, const motion::GaitLibrary& library, const RolloutOptions& options) {
  RolloutResult result;
  const SimModel model = SimModel::fromConfig(config);
  Simulation sim(model);
  // The controller node: reset, then the --gait if it is not the config's.
  motion::LocomotionController controller(config, library);
  controller.reset();
  if (options.gait != config.gait.initial_gait && !controller.requestGait(options.gait, 0.0, 0.0)) {
    result.stopped = "the controller refused the gait";
    return result;
  }
  GaitSchedule schedule = options.schedule.empty() ? GaitSchedule() : GaitSchedule::parse(options.schedule);
  motion::SensedState sensed;
  motion::JointTargets targets;
  motion::CpgOutput cpg;
  SimState state;
  sim.snapshot(state);
  const std::size_t periods = static_cast<std::size_t>(std::ceil(options.duration_s / model.control_period_s));
  if (options.keep_states) {
    result.states.reserve(periods + 1);
    result.states.push_back(state);
  }
  if (options.keep_ticks) result.ticks.reserve(periods);
  while (options.duration_s <= 0 || sim.time() < options.duration_s - 1e-9) {
    if (!stateIsFinite(state)) {
      result.stopped = "a state that is not finite (the controller refuses it)";
      break;
    }
    // ControllerNode::onState, then runTick at the state's time.
    motion::senseState(state, sensed);
    controller.setSensedState(sensed);
    if (const ScheduleEntry* due = schedule.takeDue(state.t)) controller.requestGait(due->gait, 0.0, 0.0);
    controller.step(targets, cpg);
    if (options.keep_ticks) result.ticks.push_back({state.t, targets, cpg});
    // SimulatorNode::onTargets and runLockstep.
    if (!targetsAccepted(targets, config.robot)) {
      result.stopped = "targets the simulator refuses (not finite or outside the joint limits)";
      break;
    }
    sim.setTargets(targets.q, targets.qd);
    sim.advance(model.steps_per_control);
    ++result.control_periods;
    sim.snapshot(state);
    if (options.keep_states) result.states.push_back(state);
  }
  result.completed = result.stopped.empty();
  if (result.completed && options.keep_ticks && stateIsFinite(state)) {
    // The controller node ticks on the last state too (the simulator has
    // stopped and never applies it): the log of a run has that tick's messages.
    motion::senseState(state, sensed);
    controller.setSensedState(sensed);
    if (const ScheduleEntry* due = schedule.takeDue(state.t)) controller.requestGait(due->gait, 0.0, 0.0);
    controller.step(targets, cpg);
    result.ticks.push_back({state.t, targets, cpg});
  }
  result.falls = sim.fallStats();
  result.physics_steps = sim.steps();
  return result;
}

}  // namespace hexapod::sim
