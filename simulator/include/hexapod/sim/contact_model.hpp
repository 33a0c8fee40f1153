// The feet on the ground: one interface over the three ground models
// (ground.model cvode | explicit | ode_soft_contact), so that Simulation's
// step is the same for each (issue 15, item 3). A model takes the joint PD
// law, the feet's ground force and what the step reports of them; the
// terrain is one more input to each (SimModel::terrain: the feet meet the
// tangent plane of the surface under them, docs/terrain.md).
//
// - cvode (StiffGround): the Table 2.2 force integrated stiffly by CVODE
//   before ODE's step, against the feet's mobility, the PD as torques with
//   its implicit mass; a step with a touchdown or lift-off is worth retaking
//   in substeps (Simulation::step).
// - explicit: the force at the step's start, held over the step.
// - ode_soft_contact: ODE's own soft contact, inside its step, with the PD as
//   ODE's hinge motors (the cross-check).
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "hexapod/sim/ground_force.hpp"
#include "hexapod/sim/sim_model.hpp"
#include "hexapod/sim/sim_world.hpp"
#include "hexapod/sim/terrain.hpp"

namespace hexapod::sim {

// What a contact model carries from one step to the next: part of a
// checkpoint, and what a retaken step restores. Plain and copyable.
struct ContactModelState {
  std::array<FootContact, kMaxFeet> contacts{};
  // Steps and heightfields: each anchored foot's tangential anchor, world (the
  // contacts' anchors are then in the step's tangent plane).
  std::array<std::array<double, 3>, kMaxFeet> anchor_world{};
  GroundResult result;  // the torque-limit prediction reads the last step's ground force
  GroundIntegratorState integrator;
};

// The PD law's inputs for one step: the joints' state, the command (at
// commandTimeFraction() of the step) and the gains, a failed leg's already
// applied.
struct PdStep {
  std::array<double, kNumJoints> q{}, qd{}, q_cmd{}, qd_cmd{}, kp{}, kd{};
  double limit = 0;
};

class ContactModel {
 public:
  // The model ground.model names, over model.terrain.
  static std::unique_ptr<ContactModel> create(const SimModel& model);
  virtual ~ContactModel() = default;

  // The PD aims at the command this fraction of the step in: where its
  // spring is taken (SimModel::pd_spring_theta), 0 for ODE's hinge motors.
  virtual double commandTimeFraction() const = 0;
  // The joint torques for the step h (tau; pd_mass, the PD's implicit mass on
  // each joint's diagonal, where the model has one), or ODE's hinge motors.
  virtual void jointTorques(SimWorld& world, const PdStep& pd, double h, std::array<double, kNumJoints>& tau,
                            std::array<double, kNumJoints>& pd_mass) = 0;
  // The feet's ground force over the step, before ODE's step.
  virtual void groundForce(SimWorld& world, const std::array<double, kNumJoints>& tau,
                           const std::array<double, kNumJoints>& pd_mass, double h) = 0;
  // Before ODE's step: the feet's forces on the bodies, and tau's final value
  // (the PD's torque at the step's end under that force).
  virtual void applyForces(SimWorld& world, const std::array<double, kNumJoints>& pd_mass,
                           std::array<double, kNumJoints>& tau) = 0;
  // After ODE's step: the feet's ground force over it (world, N), which feet
  // are in stance, and the torques the joints got.
  virtual void readStep(const SimWorld& world, std::array<double, 3 * kMaxFeet>& grf,
                        std::array<bool, kNumLegs>& loaded, std::array<double, kNumJoints>& tau) const = 0;

  // A step in which a foot touched down or lifted off is worth retaking in
  // substeps: the model locates those events inside a step.
  virtual bool locatesContactEvents() const { return false; }
  // Touchdowns and lift-offs located so far (a step with an event raises it).
  int64_t contactEvents() const { return stats().touchdowns + stats().liftoffs; }

  virtual const GroundStats& stats() const { return no_stats_; }
  // The state between two steps, and a restart from it. Allocate nothing.
  virtual void save(ContactModelState& out) const { out = state_; }
  virtual void restore(const ContactModelState& in) { state_ = in; }
  const std::array<FootContact, kMaxFeet>& contacts() const { return state_.contacts; }
  // The time the last step spent on the feet's mobility, ns (0 where none).
  int64_t mobilityNs() const { return mobility_ns_; }

 protected:
  explicit ContactModel(const SimModel& model) : model_(model) {}
  const SimModel& model_;
  ContactModelState state_;
  int64_t mobility_ns_ = 0;

 private:
  GroundStats no_stats_;
};

}  // namespace hexapod::sim
