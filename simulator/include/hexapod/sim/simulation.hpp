// One simulated robot: the ODE world, the ground force and the joint command,
// stepped at the physics rate. No LCM and no clock here: the node decides when
// targets are taken and how time is paced, so this class is deterministic and
// testable on its own.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>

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
};

// Whether the robot fell: the steps in which the body or a leg link touched
// the ground (ODE contacts, model.link_collision; a foot on the ground is not
// one), and how low the body got.
struct FallStats {
  int64_t link_steps = 0;   // physics steps with any body, thigh or shank contact
  int64_t body_steps = 0;   // of which the body box touched
  int64_t contact_points = 0;  // contact points over all steps
  double first_t_s = -1;    // start of the first step with a link contact; -1: none
  double body_first_t_s = -1;  // the same for the body box
  double body_lowest_z_m = std::numeric_limits<double>::infinity();  // lowest point of the body box, at step ends
  bool fell() const { return link_steps > 0; }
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

  void step();                 // one physics step
  void advance(int steps);     // several

  void commanded(std::array<double, kNumJoints>& q, std::array<double, kNumJoints>& qd) const;
  void snapshot(SimState& out) const;

  const SimModel& model() const { return model_; }
  SimWorld& world() { return *world_; }
  const SimWorld& world() const { return *world_; }
  const GroundStats& groundStats() const { return ground_->stats(); }
  const StepTiming& timing() const { return timing_; }
  const FallStats& fallStats() const { return falls_; }
  // The link contacts made for the last step.
  const LinkContacts& linkContacts() const { return link_contacts_; }
  const std::array<FootContact, kMaxFeet>& contacts() const { return contacts_; }
  // Ground force on each foot over the last step (impulse-averaged), world, N.
  const std::array<double, 3 * kMaxFeet>& footForces() const { return grf_; }
  bool footLoaded(int leg) const { return loaded_[leg]; }

 private:
  void segmentsTo(Interpolation kind, double duration, const std::array<double, kNumJoints>& q,
                  const std::array<double, kNumJoints>& qd);
  void groundStep(double h);
  // problem_'s feet and their mobility under tau_ and pd_mass_ (SimWorld::footMobility).
  void loadMobility();

  const SimModel& model_;
  std::unique_ptr<SimWorld> world_;
  std::unique_ptr<GroundForceIntegrator> ground_;
  std::array<FootContact, kMaxFeet> contacts_{};
  std::array<CubicSegment, kNumJoints> segments_{};
  std::array<double, kNumJoints> tau_{};
  // The implicit PD's mass per joint this step: h kd (+ h^2 kp with the
  // implicit spring); 0 for a joint held at the torque limit (its torque at
  // the step's end is beyond it too, Simulation::step).
  std::array<double, kNumJoints> pd_mass_{};
  std::array<double, 3 * kMaxFeet> grf_{};
  std::array<bool, kNumLegs> loaded_{};
  GroundProblem problem_;
  GroundResult result_;
  int64_t steps_ = 0;
  StepTiming timing_;
  FallStats falls_;
  LinkContacts link_contacts_;
  int64_t mobility_ns_ = 0;  // this step's, set by groundStep
};

}  // namespace hexapod::sim
