// The ODE 0.16 (double precision) world of the thesis robot: a free body box,
// six legs of two box links on hinges with axis -y (body frame), so that a
// positive angle swings the foot forward and angle 0 points the link straight
// down, exactly as hexapod/kinematics.hpp. The foot is the shank's tip.
//
// This is the rigid-body half of the state. It knows nothing of the ground
// force law; it reports the feet and their mobility and takes forces.
#pragma once

#include <ode/ode.h>

#include <array>

#include "hexapod/sim/ground_force.hpp"
#include "hexapod/sim/sim_model.hpp"

namespace hexapod::sim {

struct WorldOptions {
  bool fixed_base = false;  // weld the body to the world (joint tests)
};

struct BodyState {
  double pos[3], quat[4], vel[3], omega[3];  // world; quat (w, x, y, z)
};

class SimWorld {
 public:
  explicit SimWorld(const SimModel& model, WorldOptions options = {});
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  // Poses the robot: body centre at (0, 0, body_z), level, at rest, joints at q.
  void setPose(double body_z, const std::array<double, kNumJoints>& q);

  void jointState(std::array<double, kNumJoints>& q, std::array<double, kNumJoints>& qd) const;
  void footState(int leg, FootPointState& s) const;
  void bodyState(BodyState& s) const;

  void addJointTorques(const std::array<double, kNumJoints>& tau);
  void addFootForce(int leg, const double f[3]);  // world, at the foot

  // ODE's own soft contact at each foot below ground (the cross-check):
  // ERP = h k / (h k + c), CFM = 1 / (h k + c), rigid friction. Rebuilt every step.
  void addSoftContacts(double ky, double by, double h);
  // The force the soft contact applied to the foot in the last step (zero if none).
  void softContactForce(int leg, double f[3]) const;

  // The feet's mobility: the acceleration of every foot per unit force on any
  // foot, J M^-1 J^T, from the rigid-body mass matrix of the tree in its
  // current configuration; and the feet's free acceleration under gravity and
  // the joint torques tau, J M^-1 Q (velocity-product terms neglected).
  void footMobility(const std::array<double, kNumJoints>& tau, GroundProblem& problem) const;

  void step(double h);

  dWorldID world() const { return world_; }

 private:
  const SimModel& model_;
  WorldOptions options_;
  dWorldID world_ = nullptr;
  dJointGroupID contacts_ = nullptr;
  dBodyID body_ = nullptr;
  std::array<dBodyID, kNumLegs> thigh_{}, shank_{};
  std::array<dJointID, kNumJoints> hinge_{};
  dJointID fixed_ = nullptr;
  std::array<dJointFeedback, kNumLegs> feedback_{};
  std::array<bool, kNumLegs> soft_contact_{};
  bool quickstep_ = false;
};

}  // namespace hexapod::sim
