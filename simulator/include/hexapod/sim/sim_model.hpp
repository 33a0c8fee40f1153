// The simulator's model: every parameter that does not change during a run,
// derived once from the Config (MuJoCo's mjModel, ../shared/STYLE.md). The
// state lives elsewhere (SimWorld, Simulation); step functions take both.
#pragma once

#include <array>

#include "hexapod/config.hpp"
#include "hexapod/sim/ground_force.hpp"
#include "hexapod/sim/terrain.hpp"

namespace hexapod::sim {

enum class GroundModel { Cvode, Explicit, OdeSoftContact };

struct SimModel {
  Config config;                  // the parameters as read, for reference
  double physics_dt_s = 0;        // s
  double control_period_s = 0;    // s, 1 / controller.rate_hz
  int steps_per_control = 0;      // round(control period / physics step)
  // Substeps of a step with a touchdown or lift-off: ceil(physics step /
  // simulator.contact_event_step_s), 1 where that is no shorter than the step.
  int contact_event_substeps = 1;
  double gravity_m_per_s2 = 0;
  // Gravity in the frame the simulator works in, m/s^2: (0, 0, -g) on flat
  // ground; on a slope the slope's own frame (its surface the plane z = 0), in
  // which gravity tilts by the slope's pitch and roll (terrain.kind slope).
  std::array<double, 3> gravity{};
  // The surface over that frame's plane z = 0 (steps, heightfields; planar otherwise).
  Terrain terrain;
  GroundModel ground_model = GroundModel::Cvode;

  // Hip positions in the body frame, per leg (0 fore-left .. 5 hind-right).
  std::array<std::array<double, 3>, kNumLegs> hip_body_m{};
  std::array<double, kNumJoints> stand_q{};   // rad, the standing pose
  std::array<double, kNumJoints> q_min{}, q_max{};  // rad, joint limits
  std::array<double, kNumJoints> kp{}, kd{};  // PD gains per joint
  double torque_limit_n_m = 0;
  // pdSpringTheta(joint_control.pd_spring): the PD spring and its command
  // taken theta h into the step, kp (q_cmd(t + theta h) - (q + theta h qd_new)).
  // 0 (explicit): the step's start; 1/2 (trapezoidal, shipped) its middle;
  // 1 (implicit) its end. Measured in docs/simulator.md "Joint control".
  double pd_spring_theta = 0;
  // CVODE's vector kernels (ground_force.hpp); the project's by default.
  VectorKernels vector_kernels = VectorKernels::Project;
  double total_mass_kg = 0;
  double body_start_z_m = 0;      // body centre height at start: feet on the ground + initial drop

  // The body and the leg links against the ground plane (ground.link_collision;
  // docs/simulator.md "Falls"). Each contact point is a spring-damper of the
  // ground's ky, by (Table 2.2), as ODE's soft contact: ERP = h ky / (h ky + by),
  // CFM = 1 / (h ky + by) for the step h it is made for (SimWorld::addLinkContacts).
  bool link_collision = true;
  double link_contact_mu = 1;     // Coulomb: ground.mu, or 1 where that is 0 (unbounded for the feet)
  // The shank's collision box stops this far short of the foot, so that a foot
  // in the ground is carried by the ground force of section 2.2 alone and never
  // by an ODE contact as well: half the shank (why: docs/simulator.md "Falls").
  double shank_contact_margin_m = 0;

  // Throws ConfigError when the control period is not a whole number of
  // physics steps, or the standing pose is out of reach.
  static SimModel fromConfig(const Config& config);

  bool isLeft(int leg) const { return leg < 3; }
};

}  // namespace hexapod::sim
