#include "hexapod/sim/sim_model.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "hexapod/kinematics.hpp"

namespace hexapod::sim {

namespace {

std::array<double, 3> slopeGravity(double g, const TerrainParams& terrain) {
  if (terrain.kind != TerrainKind::Slope) return {0.0, 0.0, -g};
  // The slope's frame in the world: R = Ry(-pitch) Rx(roll), so that its x
  // axis rises by the pitch and its y axis by the roll. Gravity in it is
  // R^T (0, 0, -g).
  constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;
  const double p = terrain.slope_pitch_deg * kRadPerDeg, r = terrain.slope_roll_deg * kRadPerDeg;
  return {-g * std::sin(p), -g * std::cos(p) * std::sin(r), -g * std::cos(p) * std::cos(r)};
}

}  // namespace

SimModel SimModel::fromConfig(const Config& c) {
  SimModel m;
  m.config = c;
  m.physics_dt_s = c.simulator.physics_dt_s;
  m.control_period_s = 1.0 / c.controller.rate_hz;
  const double ratio = m.control_period_s / m.physics_dt_s;
  m.steps_per_control = static_cast<int>(std::lround(ratio));
  if (m.steps_per_control < 1 || std::abs(ratio - m.steps_per_control) > 1e-6) {
    throw ConfigError(c.source + ": field 'simulator.physics_dt_s': expected a whole fraction of the control period 1/controller.rate_hz = " +
                      std::to_string(m.control_period_s) + " s");
  }
  m.contact_event_substeps =
      std::max(1, static_cast<int>(std::ceil(m.physics_dt_s / c.simulator.contact_event_step_s - 1e-9)));
  m.gravity_m_per_s2 = c.simulator.gravity_m_per_s2;
  m.gravity = slopeGravity(c.simulator.gravity_m_per_s2, c.terrain);
  m.terrain = Terrain(c.terrain);
  m.ground_model = c.ground.model == "explicit"           ? GroundModel::Explicit
                   : c.ground.model == "ode_soft_contact" ? GroundModel::OdeSoftContact
                                                          : GroundModel::Cvode;
  const RobotParams& r = c.robot;
  const LegAngles stand = standingPose(r);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    m.hip_body_m[leg] = {r.hip_x_m[leg % 3], leg < 3 ? r.hip_y_m : -r.hip_y_m, r.hip_z_m};
    m.stand_q[hipIndex(leg)] = stand.hip;
    m.stand_q[kneeIndex(leg)] = stand.knee;
    m.q_min[hipIndex(leg)] = r.hip_min_rad;
    m.q_max[hipIndex(leg)] = r.hip_max_rad;
    m.q_min[kneeIndex(leg)] = r.knee_min_rad;
    m.q_max[kneeIndex(leg)] = r.knee_max_rad;
    m.kp[hipIndex(leg)] = c.joint_control.hip_kp_n_m_per_rad;
    m.kd[hipIndex(leg)] = c.joint_control.hip_kd_n_m_s_per_rad;
    m.kp[kneeIndex(leg)] = c.joint_control.knee_kp_n_m_per_rad;
    m.kd[kneeIndex(leg)] = c.joint_control.knee_kd_n_m_s_per_rad;
  }
  m.torque_limit_n_m = c.joint_control.torque_limit_n_m;
  m.pd_spring_theta = pdSpringTheta(c.joint_control.pd_spring);
  m.total_mass_kg = totalMassKg(r);
  m.body_start_z_m = r.stand_height_m - r.hip_z_m + c.simulator.initial_drop_m;
  m.link_collision = c.ground.link_collision;
  m.link_contact_mu = c.ground.mu > 0 ? c.ground.mu : 1.0;
  // A stance foot sinks by its load over ky (tripod: a third of the weight,
  // 6.7 mm at Table 2.2's ky; 20 mm for a foot that carries the whole robot)
  // with its shank up to 50 degrees from vertical (47 at the ends of the
  // shipped stride, 36.9 standing): the box's lower end clears the ground while
  // margin cos(50) - width/2 sin(50) > penetration, i.e. 16 mm at 6.7 mm and
  // 37 mm at 20 mm. Half the shank (75 mm) leaves the feet's ground force alone
  // at any penetration up to 44 mm, and still collides the half nearer the knee.
  m.shank_contact_margin_m = 0.5 * r.shank.length_m;
  return m;
}

}  // namespace hexapod::sim
