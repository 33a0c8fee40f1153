// Checkpoints (issue 16, item 1): a Simulation's checkpoint restored into the
// same Simulation or into a fresh one built from the same model, with the
// controller's state beside it, continues bit for bit as the run went on from
// it; so does a rollout stopped at a control period and resumed. Checkpoint
// and restore allocate nothing.
#include <gtest/gtest.h>
#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "allocation_counter.hpp"
#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/sim/rollout.hpp"
#include "shipped.hpp"
#include "hexapod/sim/rollout_rows.hpp"
#include "hexapod/sim/simulation.hpp"

namespace hexapod::sim {
namespace {

using test::shippedConfig;
using test::shippedLibrary;

void appendRow(const SimState& s, std::vector<double>& out) {
  double row[kRolloutRowDoubles];
  rolloutRow(s, row);
  out.insert(out.end(), row, row + kRolloutRowDoubles);
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// The first control period (from the window's start) whose state differs, -1 if none.
long firstDifference(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size()) / kRolloutRowDoubles;
  for (std::size_t k = 0; k < n; ++k) {
    if (std::memcmp(&a[k * kRolloutRowDoubles], &b[k * kRolloutRowDoubles], kRolloutRowDoubles * sizeof(double))) {
      return static_cast<long>(k);
    }
  }
  return a.size() == b.size() ? -1 : static_cast<long>(n);
}

// Touchdowns and lift-offs over the first `periods` rows (the contact flags
// are each row's last kNumLegs doubles).
int contactChanges(const std::vector<double>& rows, long periods) {
  int changes = 0;
  for (long k = 1; k < periods; ++k) {
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const std::size_t column = kRolloutRowDoubles - kNumLegs + leg;
      changes += rows[k * kRolloutRowDoubles + column] != rows[(k - 1) * kRolloutRowDoubles + column];
    }
  }
  return changes;
}

// The controller walking the simulated robot, in lock-step, with the
// watchdog's two actions in the window: the command held for a while, then
// ramped to the standing pose, then walking again.
struct Walk {
  const SimModel& model;
  long hold_at = -1, ramp_at = -1, walk_again_at = -1, wave_at = -1;

  // Control periods [first, last): every state, and the ground and fall counts at the end.
  std::vector<double> run(Simulation& sim, motion::LocomotionController& controller, long first, long last) const {
    std::vector<double> out;
    motion::JointTargets targets;
    motion::CpgOutput cpg;
    motion::SensedState sensed;
    SimState state;
    sim.snapshot(state);
    bool holding = false;
    for (long k = first; k < last; ++k) {
      if (k == wave_at) controller.requestGait(Gait::Wave, 0.0, 0.0);
      motion::senseState(state, sensed);
      controller.setSensedState(sensed);
      controller.step(targets, cpg);
      if (k == hold_at) {
        sim.holdCommand();
        holding = true;
      } else if (k == ramp_at) {
        sim.rampToStand(0.5);
      } else if (k == walk_again_at) {
        holding = false;
      }
      if (!holding) sim.setTargets(targets.q, targets.qd);
      sim.advance(model.steps_per_control);
      sim.snapshot(state);
      appendRow(state, out);
    }
    const GroundStats& g = sim.groundStats();
    for (int64_t v : {g.steps, g.cvode_calls, g.touchdowns, g.liftoffs, g.late_touchdowns, g.late_liftoffs, g.slips,
                      g.cvode_failures, g.internal_steps, g.rhs_evals, g.lu_setups, g.reinits}) {
      out.push_back(static_cast<double>(v));
    }
    const FallStats& f = sim.fallStats();
    for (double v : {static_cast<double>(f.link_steps), static_cast<double>(f.contact_points), f.first_t_s,
                     f.body_lowest_z_m, static_cast<double>(sim.steps())}) {
      out.push_back(v);
    }
    return out;
  }
};

struct Variant {
  const char* name;
  GroundModel ground;
  const char* stepper;
  bool walks;  // the robot walks (the feet touch down and lift off)
  double torque_limit_n_m = 0;  // 0: the config's
};

class SimulationCheckpoint : public ::testing::TestWithParam<Variant> {};

TEST_P(SimulationCheckpoint, RestoredIntoTheSameAndAFreshSimulationContinuesBitForBit) {
  Config config = shippedConfig();
  config.simulator.ode_stepper = GetParam().stepper;
  SimModel model = SimModel::fromConfig(config);
  model.ground_model = GetParam().ground;
  if (GetParam().torque_limit_n_m > 0) model.torque_limit_n_m = GetParam().torque_limit_n_m;
  // The hold and the ramp are in each checkpoint's window; the controller is
  // asked for wave before it (its transition is in the window too).
  const long window = 300;
  const Walk walk{model, 157, 187, 247, 97};
  // Six checkpoints in a row: the last step's ground force, which the torque
  // limit's prediction reads, decides a clamp in the first step after some
  // of them under a 2 N m limit (none under the shipped 20 N m).
  for (long checkpoint_at = 117; checkpoint_at < 123; ++checkpoint_at) {
    SCOPED_TRACE("checkpoint at control period " + std::to_string(checkpoint_at));
    Simulation sim(model);
    motion::LocomotionController controller(config, shippedLibrary());
    controller.reset();
    walk.run(sim, controller, 0, checkpoint_at);
    SimCheckpoint saved;
    sim.checkpoint(saved);
    const motion::LocomotionState saved_controller = controller.state();
    const std::vector<double> reference = walk.run(sim, controller, checkpoint_at, checkpoint_at + window);
    if (GetParam().walks) {
      ASSERT_GT(contactChanges(reference, window), 0) << "the feet must touch down and lift off in the window";
    } else {
      // Quickstep throws the robot about (the shipped config steps with
      // dWorldStep), but its random constraint order is what the seed restores.
      ASSERT_NE(dRandGetSeed(), saved.ode_random_seed) << "quickstep must draw random numbers in the window";
    }

    sim.restore(saved);
    controller.restore(saved_controller);
    const std::vector<double> same = walk.run(sim, controller, checkpoint_at, checkpoint_at + window);
    EXPECT_TRUE(sameBits(same, reference)) << "the same Simulation: first differing state "
                                           << firstDifference(same, reference) << " after the checkpoint";

    Simulation fresh(model);
    motion::LocomotionController fresh_controller(config, shippedLibrary());
    fresh_controller.reset();
    fresh.restore(saved);
    fresh_controller.restore(saved_controller);
    const std::vector<double> again = walk.run(fresh, fresh_controller, checkpoint_at, checkpoint_at + window);
    EXPECT_TRUE(sameBits(again, reference)) << "a fresh Simulation: first differing state "
                                            << firstDifference(again, reference) << " after the checkpoint";
  }
}

TEST_P(SimulationCheckpoint, ACheckpointFromAnotherStepContinuesDifferently) {
  // The comparison above can fail: one control period later is another run.
  Config config = shippedConfig();
  config.simulator.ode_stepper = GetParam().stepper;
  SimModel model = SimModel::fromConfig(config);
  model.ground_model = GetParam().ground;
  const Walk walk{model};
  Simulation sim(model);
  motion::LocomotionController controller(config, shippedLibrary());
  controller.reset();
  walk.run(sim, controller, 0, 117);
  SimCheckpoint at117;
  sim.checkpoint(at117);
  walk.run(sim, controller, 117, 118);
  const motion::LocomotionState controller_at118 = controller.state();
  const std::vector<double> reference = walk.run(sim, controller, 118, 218);
  sim.restore(at117);
  controller.restore(controller_at118);
  EXPECT_FALSE(sameBits(walk.run(sim, controller, 118, 218), reference));
}

INSTANTIATE_TEST_SUITE_P(GroundsAndSteppers, SimulationCheckpoint,
                         ::testing::Values(Variant{"CvodeGround", GroundModel::Cvode, "step", true},
                                           Variant{"OdeSoftContact", GroundModel::OdeSoftContact, "step", true},
                                           Variant{"CvodeGroundQuickStep", GroundModel::Cvode, "quickstep", false},
                                           // The torque limit's prediction reads the last step's ground force.
                                           Variant{"CvodeGroundTorqueLimited", GroundModel::Cvode, "step", true, 2.0}),
                         [](const ::testing::TestParamInfo<Variant>& info) { return std::string(info.param.name); });

TEST(SimulationCheckpoint, CheckpointAndRestoreAllocateNothing) {
  const SimModel model = SimModel::fromConfig(shippedConfig());
  Simulation sim(model);
  motion::LocomotionController controller(shippedConfig(), shippedLibrary());
  controller.reset();
  Walk{model}.run(sim, controller, 0, 150);
  SimCheckpoint saved;
  motion::LocomotionState saved_controller;
  test::armAllocationCounter();
  sim.checkpoint(saved);
  saved_controller = controller.state();
  sim.restore(saved);
  controller.restore(saved_controller);
  const long allocations = test::disarmAllocationCounter();
  EXPECT_EQ(allocations, 0) << (test::countsMalloc() ? "operator new and malloc" : "operator new only");
}

// ---- Rollouts stopped at a control period and resumed ----------------------

std::vector<double> rows(const std::vector<SimState>& states, std::size_t from = 0) {
  std::vector<double> out;
  for (std::size_t k = from; k < states.size(); ++k) appendRow(states[k], out);
  return out;
}

std::vector<double> tickDoubles(const std::vector<RolloutTick>& ticks, std::size_t from = 0) {
  std::vector<double> out;
  for (std::size_t k = from; k < ticks.size(); ++k) {
    const RolloutTick& t = ticks[k];
    out.push_back(t.t);
    out.insert(out.end(), t.targets.q.begin(), t.targets.q.end());
    out.insert(out.end(), t.targets.qd.begin(), t.targets.qd.end());
    out.insert(out.end(), t.cpg.phase.begin(), t.cpg.phase.end());
    out.insert(out.end(), t.cpg.omega.begin(), t.cpg.omega.end());
    out.push_back(t.cpg.duty_factor);
    out.push_back(static_cast<double>(t.cpg.gait));
  }
  return out;
}

struct RolloutCase {
  const char* name;
  Gait gait;
  const char* schedule;
};

class RolloutResume : public ::testing::TestWithParam<RolloutCase> {
 protected:
  // The case's gait and schedule for duration_s, keeping the states.
  RolloutOptions caseOptions(double duration_s) const {
    RolloutOptions options;
    options.gait = GetParam().gait;
    options.schedule = GetParam().schedule;
    options.duration_s = duration_s;
    options.keep_states = true;
    return options;
  }
};

TEST_P(RolloutResume, StatesAfterTheCheckpointAreBitIdenticalToTheUninterruptedRollout) {
  RolloutOptions options = caseOptions(6.0);
  options.keep_ticks = true;
  const RolloutResult full = rollout(shippedConfig(), shippedLibrary(), options);
  ASSERT_TRUE(full.completed) << full.stopped;
  ASSERT_FALSE(full.checkpointed);

  // Before the schedule's change at 3 s, and inside its transition.
  struct Stop {
    int64_t at;
    std::size_t entries_taken;
  };
  for (const Stop& stop_at : {Stop{217, 0}, Stop{333, 1}}) {
    const int64_t at = stop_at.at;
    SCOPED_TRACE("checkpoint at control period " + std::to_string(at));
    RolloutOptions stop = options;
    stop.checkpoint_at = at;
    const RolloutResult first = rollout(shippedConfig(), shippedLibrary(), stop);
    ASSERT_TRUE(first.checkpointed) << first.stopped;
    EXPECT_FALSE(first.completed);
    EXPECT_EQ(first.control_periods, at);
    EXPECT_EQ(first.checkpoint.schedule_entries_taken, stop_at.entries_taken);
    // The part before the checkpoint is the uninterrupted run's too.
    EXPECT_TRUE(sameBits(rows(first.states), rows({full.states.begin(), full.states.begin() + at + 1})));

    RolloutOptions resume = options;
    resume.gait = Gait::Stand;  // ignored on resume: the controller's state holds the gait
    resume.resume_from = &first.checkpoint;
    const RolloutResult second = rollout(shippedConfig(), shippedLibrary(), resume);
    ASSERT_TRUE(second.completed) << second.stopped;
    EXPECT_EQ(second.control_periods, full.control_periods);
    EXPECT_EQ(second.physics_steps, full.physics_steps);
    EXPECT_EQ(second.falls.link_steps, full.falls.link_steps);
    EXPECT_EQ(second.falls.body_lowest_z_m, full.falls.body_lowest_z_m);
    const std::vector<double> expected = rows(full.states, static_cast<std::size_t>(at));
    const std::vector<double> resumed = rows(second.states);
    EXPECT_TRUE(sameBits(resumed, expected))
        << "first differing state " << firstDifference(resumed, expected) << " after the checkpoint";
    EXPECT_TRUE(sameBits(tickDoubles(second.ticks), tickDoubles(full.ticks, static_cast<std::size_t>(at))));
  }
}

TEST_P(RolloutResume, ACheckpointOfAResumedRolloutResumesToo) {
  const RolloutOptions options = caseOptions(4.0);
  const RolloutResult full = rollout(shippedConfig(), shippedLibrary(), options);
  ASSERT_TRUE(full.completed) << full.stopped;
  RolloutOptions a = options;
  a.checkpoint_at = 101;
  const RolloutResult first = rollout(shippedConfig(), shippedLibrary(), a);
  ASSERT_TRUE(first.checkpointed);
  RolloutOptions b = options;
  b.resume_from = &first.checkpoint;
  b.checkpoint_at = 302;
  const RolloutResult second = rollout(shippedConfig(), shippedLibrary(), b);
  ASSERT_TRUE(second.checkpointed);
  RolloutOptions c = options;
  c.resume_from = &second.checkpoint;
  const RolloutResult third = rollout(shippedConfig(), shippedLibrary(), c);
  ASSERT_TRUE(third.completed) << third.stopped;
  EXPECT_TRUE(sameBits(rows(third.states), rows(full.states, 302)));
}

// The rollout's own start-up trains only the gaits it walks (gaitsWalked):
// the states are those of the full library, from the start and resumed.
TEST_P(RolloutResume, ALibraryOfTheGaitsWalkedGivesTheFullLibrarysStates) {
  RolloutOptions options = caseOptions(5.0);
  const motion::GaitSelection walked = gaitsWalked(shippedConfig(), options);
  EXPECT_EQ(std::count(walked.begin(), walked.end(), true), 2);  // the case's gait and the schedule's
  EXPECT_TRUE(walked[static_cast<std::size_t>(GetParam().gait)]);
  const motion::GaitLibrary partial = motion::GaitLibrary::train(shippedConfig(), {}, walked);
  const RolloutResult full = rollout(shippedConfig(), shippedLibrary(), options);
  const RolloutResult mine = rollout(shippedConfig(), partial, options);
  ASSERT_TRUE(full.completed && mine.completed) << full.stopped << mine.stopped;
  EXPECT_TRUE(sameBits(rows(mine.states), rows(full.states)))
      << "first differing state " << firstDifference(rows(mine.states), rows(full.states));

  RolloutOptions stop = options;
  stop.checkpoint_at = 333;  // inside the schedule's transition: both gaits blend
  const RolloutResult first = rollout(shippedConfig(), shippedLibrary(), stop);
  ASSERT_TRUE(first.checkpointed);
  RolloutOptions resume = options;
  resume.resume_from = &first.checkpoint;
  const motion::GaitLibrary resumed_library =
      motion::GaitLibrary::train(shippedConfig(), {}, gaitsWalked(shippedConfig(), resume));
  const RolloutResult second = rollout(shippedConfig(), resumed_library, resume);
  ASSERT_TRUE(second.completed) << second.stopped;
  EXPECT_TRUE(sameBits(rows(second.states), rows(full.states, 333)));
}

INSTANTIATE_TEST_SUITE_P(TripodAndWave, RolloutResume,
                         ::testing::Values(RolloutCase{"Tripod", Gait::Tripod, "3:ripple"},
                                           RolloutCase{"Wave", Gait::Wave, "3:tripod"}),
                         [](const ::testing::TestParamInfo<RolloutCase>& info) {
                           return std::string(info.param.name);
                         });

TEST(RolloutResume, ACheckpointOfAnotherScheduleOrRateIsRefused) {
  RolloutOptions options;
  options.schedule = "3:ripple";
  options.duration_s = 2.0;
  options.checkpoint_at = 50;
  const RolloutResult first = rollout(shippedConfig(), shippedLibrary(), options);
  ASSERT_TRUE(first.checkpointed);
  RolloutCheckpoint odd = first.checkpoint;
  odd.sim.steps += 1;  // not a whole number of control periods
  RolloutOptions resume = options;
  resume.checkpoint_at = -1;
  resume.resume_from = &odd;
  EXPECT_FALSE(rollout(shippedConfig(), shippedLibrary(), resume).completed);
  odd = first.checkpoint;
  odd.schedule_entries_taken = 2;  // the schedule has one entry
  EXPECT_FALSE(rollout(shippedConfig(), shippedLibrary(), resume).completed);
}

TEST(RolloutGaits, TheGaitsWalkedAreTheStartTheGaitTheScheduleAndTheCheckpointsBlend) {
  Config stand_first = shippedConfig();
  stand_first.gait.initial_gait = Gait::Stand;
  RolloutOptions options;
  options.gait = Gait::Stand;
  // Standing, the controller holds tripod's offsets and forcing (at zero amplitude).
  EXPECT_EQ(gaitsWalked(stand_first, options), (motion::GaitSelection{true, false, false}));
  options.schedule = "2:wave,4:stand";
  EXPECT_EQ(gaitsWalked(stand_first, options), (motion::GaitSelection{true, false, true}));
  options.gait = Gait::Ripple;
  EXPECT_EQ(gaitsWalked(shippedConfig(), options), (motion::GaitSelection{true, true, true}));
  options.schedule = "2:gallop";
  EXPECT_THROW(gaitsWalked(shippedConfig(), options), std::invalid_argument);

  // A library without the gait asked for: the rollout says the controller refused it.
  RolloutOptions wave;
  wave.gait = Gait::Wave;
  wave.duration_s = 0.1;
  const motion::GaitLibrary tripod_only =
      motion::GaitLibrary::train(shippedConfig(), {}, motion::GaitSelection{true, false, false});
  const RolloutResult refused = rollout(shippedConfig(), tripod_only, wave);
  EXPECT_FALSE(refused.completed);
  EXPECT_EQ(refused.stopped, "the controller refused the gait");
}

}  // namespace
}  // namespace hexapod::sim
