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
#include <memory>

#include "hexapod/sim/ground_force.hpp"
#include "hexapod/sim/sim_model.hpp"

namespace hexapod::sim {

struct WorldOptions {
  bool fixed_base = false;  // weld the body to the world (joint tests)
};

struct BodyState {
  double pos[3], quat[4], vel[3], omega[3];  // world; quat (w, x, y, z)
};

// The ODE contacts that the body and the leg links made with the ground in one
// step, as contact points per kind of link (up to 4 for the body, the vertices
// of its deepest face; 1 per leg link, its deepest vertex).
struct LinkContacts {
  int body = 0;
  int thigh = 0;  // all six thighs
  int shank = 0;  // all six shanks (their upper halves: the foot is the ground force's)
  int total() const { return body + thigh + shank; }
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
  // A joint on one of its stops (jointOnStop) is held there by ODE's limit
  // row, a hard constraint, so its diagonal of M is multiplied by
  // 1 + kStopLockFactor: the foot keeps 1e-6 of that joint's mobility.
  // Without it a leg folded against its stops was taken to give way: in a
  // collapse on the ±1.4 rad hip range the hind feet sat 20 mm in the ground
  // carrying 5.8 N, against their springs' 79 N (Falls.RobotThatCannot...).
  void footMobility(const std::array<double, kNumJoints>& tau, GroundProblem& problem) const;
  // The same with the implicit PD: pd_mass[j] is added to joint j's diagonal
  // of M. The damper kd (qd_cmd - qd_new) with qd_new = qd + h qdd is
  // kd (qd_cmd - qd) - h kd qdd, a mass term h kd; the implicit spring
  // kp (q_cmd - q_new) with q_new = q + h qd_new adds h^2 kp (Simulation::step).
  // Keeps the factorisation for jointAccelerations().
  void footMobility(const std::array<double, kNumJoints>& tau, const std::array<double, kNumJoints>& pd_mass,
                    GroundProblem& problem) const;
  // Whether ODE's limit row holds the joint: at or past one of its stops.
  bool jointOnStop(int joint) const;
  // What footMobility multiplies a joint's diagonal by, less 1, while it is on a stop.
  static constexpr double kStopLockFactor = 1e6;
  // After footMobility: the joint accelerations under tau, the implicit PD
  // and the given constant force on each foot (3 per leg, world):
  // (M + diag(pd_mass)) qdd = Q + J^T F.
  void jointAccelerations(const std::array<double, 3 * kMaxFeet>& foot_forces,
                          std::array<double, kNumJoints>& qdd) const;

  // ODE's hinge motors as the joints' PD (for ODE's soft contact, where the
  // contact force is inside ODE's step): target velocity v_j, force limit
  // fmax, CFM 1 / kd_j, so that ODE applies kd_j (v_j - qd_new) within +-fmax.
  // kd_j = 0 switches joint j's motor off.
  void setJointMotors(const std::array<double, kNumJoints>& v_target, const std::array<double, kNumJoints>& kd,
                      double fmax);
  // The torques those motors applied in the last step: kd (v - qd_new), clamped.
  void motorTorques(std::array<double, kNumJoints>& tau) const;

  // The body, the thighs and the shanks against the ground plane z = 0
  // (model.link_collision): dCollide of each link's box with the plane, in a
  // fixed order, into soft contact joints for the next step(h), with the
  // ground's ky and by per contact point (ERP and CFM for the step h,
  // SimModel::link_collision) and Coulomb friction
  // (SimModel::link_contact_mu). The shank's box stops
  // SimModel::shank_contact_margin_m short of the foot. Does nothing when the
  // model has no link collision.
  LinkContacts addLinkContacts(double h);
  // The lowest point of the body box, world z, m.
  double bodyLowestZ() const;
  // The lowest point of a link's collision box, world z, m: 0 the body, 1 + leg
  // a thigh, 7 + leg a shank (its collision box, not its full length).
  // Infinity without link collision.
  double collisionBoxLowestZ(int link) const;

  void step(double h);

  dWorldID world() const { return world_; }
  // The ODE handles, so that a test can check what this class derives from
  // ODE's state (the mobility) against its own reading of that state.
  dBodyID baseBody() const { return body_; }
  dBodyID thighBody(int leg) const { return thigh_[leg]; }
  dBodyID shankBody(int leg) const { return shank_[leg]; }
  dJointID hingeJoint(int j) const { return hinge_[j]; }

 private:
  const SimModel& model_;
  WorldOptions options_;
  dWorldID world_ = nullptr;
  dJointGroupID contacts_ = nullptr;
  dBodyID body_ = nullptr;
  std::array<dBodyID, kNumLegs> thigh_{}, shank_{};
  std::array<dJointID, kNumJoints> hinge_{};
  dJointID fixed_ = nullptr;
  // The ground plane and the links' collision boxes (no space: each box is
  // tested against the plane alone, in a fixed order; the links do not collide
  // with each other). Null without link collision.
  dGeomID plane_ = nullptr;
  std::array<dGeomID, 1 + 2 * kNumLegs> link_geoms_{};  // body, thighs, shanks
  struct LinkBox {
    double sx, sy, sz;  // sides along the link's x, y, z, m
    double offset_z;    // the box's centre from the link's, along its z, m
  };
  std::array<LinkBox, 1 + 2 * kNumLegs> link_boxes_{};  // as link_geoms_; the body's is set without link collision too
  double boxLowestZ(int k) const;  // the lowest point of link_boxes_[k], world z
  dBodyID linkBody(int k) const { return k == 0 ? body_ : k <= kNumLegs ? thigh_[k - 1] : shank_[k - 1 - kNumLegs]; }
  std::array<dJointFeedback, kNumLegs> feedback_{};
  std::array<bool, kNumLegs> soft_contact_{};
  bool quickstep_ = false;
  std::array<double, kNumJoints> motor_v_{}, motor_kd_{};
  double motor_fmax_ = 0;
  struct Dynamics;  // the last footMobility's factorisation (Eigen, kept out of this header)
  std::unique_ptr<Dynamics> dyn_;
};

}  // namespace hexapod::sim
