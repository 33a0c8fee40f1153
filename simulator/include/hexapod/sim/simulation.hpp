// One simulated robot: the ODE world, the ground force and the joint command,
// stepped at the physics rate. No LCM and no clock here: the node decides when
// targets are taken and how time is paced, so this class is deterministic and
// testable on its own.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>

#include "hexapod/sim/contact_model.hpp"
#include "hexapod/sim/ground_force.hpp"
#include "hexapod/sim/interpolation.hpp"
#include "hexapod/sim/sim_model.hpp"
#include "hexapod/sim/sim_state.hpp"
#include "hexapod/sim/sim_world.hpp"

namespace hexapod::sim {

// Where a step's time goes (for the benchmark and issue 8's profile).
struct StepTiming {
  int64_t steps = 0;
  int64_t ode_ns = 0;       // the links' collision with the ground + dWorldStep / dWorldQuickStep
  int64_t ground_ns = 0;    // mobility + CVODE ground force
  int64_t mobility_ns = 0;  // of which: the feet's mobility and free acceleration (mass matrix, LLT)
  int64_t control_ns = 0;   // interpolation + PD
  // Steps taken again in substeps for a touchdown or lift-off in them
  // (SimModel::contact_event_substeps; their trial's time is in the sums above).
  int64_t retaken_steps = 0;
};

// Whether the robot fell: the steps in which the body or a leg link touched
// the ground (ODE contacts, model.link_collision; a foot on the ground is not
// one), and how low the body got.
// A failed leg's links count too: a fall is counted conservatively (in the
// leg-failure tests a limp leg never laid one on the ground).
struct FallStats {
  int64_t link_steps = 0;   // physics steps with any body, thigh or shank contact
  int64_t body_steps = 0;   // of which the body box touched
  int64_t contact_points = 0;  // contact points over all steps
  double first_t_s = -1;    // start of the first step with a link contact; -1: none
  double body_first_t_s = -1;  // the same for the body box
  double body_lowest_z_m = std::numeric_limits<double>::infinity();  // lowest point of the body box, at step ends
  bool fell() const { return link_steps > 0; }
};

// One ODE body's state, bit for bit: ODE keeps the rotation both as a
// quaternion and as a matrix (the matrix derived from the quaternion at each
// step's end), and its setters would renormalise them.
struct BodyCheckpoint {
  double pos[3] = {}, quat[4] = {}, rot[12] = {}, lvel[3] = {}, avel[3] = {};
};

// Everything that determines a Simulation's next steps, taken between two
// steps: the state of MuJoCo's mjData to SimModel's mjModel. Restored into the
// Simulation it came from, or into another built from the same model, the
// steps that follow are those that followed the checkpoint, bit for bit
// (tests/simulator/test_checkpoint.cpp). Not in it: the step timing (wall
// clock), and what every step recomputes before it reads it (the feet's
// mobility, the implicit PD's mass, ODE's contact joints and force
// accumulators, emptied at each step's end). Plain and copyable.
struct SimCheckpoint {
  int64_t steps = 0;
  std::array<BodyCheckpoint, 1 + 2 * kNumLegs> bodies{};  // body, thighs, shanks
  ContactModelState contact;  // the feet's contacts, anchors, last ground force, integrator
  std::array<CubicSegment, kNumJoints> segments{};  // the joint command (a hold or ramp included)
  std::array<double, kNumJoints> tau{};
  std::array<double, 3 * kMaxFeet> grf{};
  std::array<bool, kNumLegs> loaded{};
  FallStats falls;
  LinkContacts link_contacts;
  std::array<LegFailure, kNumLegs> leg_failure{};
  std::array<double, kNumJoints> locked_q{};
  unsigned long ode_random_seed = 0;  // dWorldQuickStep reorders its constraints at random
};

class Simulation {
 public:
  explicit Simulation(const SimModel& model, WorldOptions options = {});

  // Sim time, s: steps * physics_dt (exact multiples, no accumulated sum).
  double time() const { return static_cast<double>(steps_) * model_.physics_dt_s; }
  int64_t steps() const { return steps_; }

  // Starts a new segment per joint from the current command to (q, qd) over
  // one control period (the timing contract: target t = T_k is reached at
  // T_k + period).
  void setTargets(const std::array<double, kNumJoints>& q, const std::array<double, kNumJoints>& qd);
  // Watchdog actions: hold the current command; ramp to the standing pose.
  void holdCommand();
  void rampToStand(double duration_s);
  // A leg out of service (issue 15, item 4) from the next step on: Limp, its
  // two joints get no torque; Locked, their PD holds the angles they have now,
  // whatever the targets; None, they follow the command again. Throws
  // std::invalid_argument for a leg outside 0-5.
  void setLegFailure(int leg, LegFailure failure);
  LegFailure legFailure(int leg) const { return leg_failure_[leg]; }

  // One physics step. One in which a foot touches down or lifts off is taken
  // again from its start in SimModel::contact_event_substeps substeps
  // (docs/simulator.md "Contact events").
  void step();
  void advance(int steps);     // several

  void commanded(std::array<double, kNumJoints>& q, std::array<double, kNumJoints>& qd) const;
  void snapshot(SimState& out) const;

  // Between two steps: the checkpoint, and a restart from one (this
  // Simulation's or another's built from the same model; its world options,
  // e.g. a fixed base, must be the same too). Allocate nothing. Under
  // ode_stepper quickstep, restore() sets ODE's random seed, which is global
  // to the process.
  void checkpoint(SimCheckpoint& out) const;
  void restore(const SimCheckpoint& checkpoint);

  const SimModel& model() const { return model_; }
  SimWorld& world() { return *world_; }
  const SimWorld& world() const { return *world_; }
  const GroundStats& groundStats() const { return contact_->stats(); }
  const StepTiming& timing() const { return timing_; }
  const FallStats& fallStats() const { return falls_; }
  // The link contacts made for the last step.
  const LinkContacts& linkContacts() const { return link_contacts_; }
  const std::array<FootContact, kMaxFeet>& contacts() const { return contact_->contacts(); }
  // Ground force on each foot over the last step (impulse-averaged), world, N.
  const std::array<double, 3 * kMaxFeet>& footForces() const { return grf_; }
  bool footLoaded(int leg) const { return loaded_[leg]; }

 private:
  void segmentsTo(Interpolation kind, double duration, const std::array<double, kNumJoints>& q,
                  const std::array<double, kNumJoints>& qd);
  // A step (or substep) h from t: the PD torques (tau_, pd_mass_), the ground
  // force (the contact model's), then the forces on the bodies and ODE's step.
  void jointTorques(double t, double h);
  void groundStep(double h);   // the contact model's ground force, timed
  void finishStep(double h, LinkContacts& links);

  const SimModel& model_;
  std::unique_ptr<SimWorld> world_;
  std::unique_ptr<ContactModel> contact_;
  PdStep pd_step_;  // this step's PD inputs (a member: the step allocates nothing)
  std::array<CubicSegment, kNumJoints> segments_{};
  std::array<double, kNumJoints> tau_{};
  // The implicit PD's mass per joint this step: h kd (+ h^2 kp with the
  // implicit spring); 0 for a joint held at the torque limit (its torque at
  // the step's end is beyond it too, Simulation::step).
  std::array<double, kNumJoints> pd_mass_{};
  std::array<double, 3 * kMaxFeet> grf_{};
  std::array<bool, kNumLegs> loaded_{};
  int64_t steps_ = 0;
  StepTiming timing_;
  FallStats falls_;
  LinkContacts link_contacts_;
  std::array<LegFailure, kNumLegs> leg_failure_{};
  std::array<double, kNumJoints> locked_q_{};  // a locked leg's joints' angles when it locked
  // What a step's trial changes before ODE's step (the contact model's
  // state), kept to retake it in substeps.
  ContactModelState retake_;
};

}  // namespace hexapod::sim
