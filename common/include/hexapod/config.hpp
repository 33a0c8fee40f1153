// The one source of truth for robot parameters, gains and rates.
//
// Both processes read the same YAML file (config/hexapod.yaml) into this
// struct; nothing here is copied between them. Every field carries its unit in
// its name or comment; docs/config.md documents the defaults (the shipped file).
// The structs are plain data: the model, never the state (../shared/STYLE.md).
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace hexapod {

constexpr int kNumLegs = 6;
constexpr int kNumJoints = 12;

// Joint index = 2*(leg-1) + 0 (hip) or + 1 (knee); legs are 0-based here.
constexpr int hipIndex(int leg) { return 2 * leg; }
constexpr int kneeIndex(int leg) { return 2 * leg + 1; }

enum class Gait : int { Tripod = 0, Ripple = 1, Wave = 2, Stand = 3 };
constexpr int kNumWalkingGaits = 3;
// The largest stride scale a command, a schedule or the controller accepts
// (LocomotionController::setStrideScale; negative walks backwards).
constexpr double kMaxStrideScale = 1.5;

// A leg taken out of service mid-run (issue 15, item 4): in the simulator its
// joints go limp (no torque) or lock (held at their angles when it failed);
// the controller walks the five-leg gait either way (cpg.hpp,
// fiveLegPhaseOffsets). The values are leg_command_t's ACTION_ constants.
enum class LegFailure : int { None = 0, Limp = 1, Locked = 2 };
const char* legFailureName(LegFailure failure);  // "restored", "limp", "locked"

const char* gaitName(Gait gait);
// Returns false for an unknown name; `gait` is then left unchanged.
bool parseGaitName(const std::string& name, Gait& gait);

struct BoxLink {
  double length_m = 0;
  double width_m = 0;
  double thickness_m = 0;
  double mass_kg = 0;
};

// Table 2.1, plus where the legs attach and how far they may turn.
struct RobotParams {
  BoxLink body;           // length along x, width along y, thickness along z
  BoxLink thigh;          // length along the leg
  BoxLink shank;
  // Hip joint positions in the body frame, metres. Index 0..2 is front,
  // middle, back; the left legs sit at +hip_y_m, the right legs at -hip_y_m.
  std::array<double, 3> hip_x_m{};
  double hip_y_m = 0;
  double hip_z_m = 0;
  double hip_min_rad = 0, hip_max_rad = 0;
  double knee_min_rad = 0, knee_max_rad = 0;
  // Hip height above the ground in the standing pose, with the foot straight
  // below the hip.
  double stand_height_m = 0;
};

// The whole robot's mass: the body and six legs of a thigh and a shank each.
inline double totalMassKg(const RobotParams& r) { return r.body.mass_kg + kNumLegs * (r.thigh.mass_kg + r.shank.mass_kg); }

// Table 2.2 and section 2.2.
struct GroundParams {
  double kx_n_per_m = 0;     // horizontal (x and y) spring, anchored at touchdown
  double bx_n_s_per_m = 0;   // horizontal damper, relative to the (still) ground
  double ky_n_per_m = 0;     // vertical spring
  double by_n_s_per_m = 0;   // vertical damper
  bool clamp_normal = true;  // no pull: the normal force is clamped at zero
  double mu = 0;             // Coulomb limit; 0 means unbounded (the thesis)
  // How the simulator integrates the ground force (docs/simulator.md):
  // "cvode" (stiff, the default), "explicit" (force at the step start; for the
  // stability demonstration) or "ode_soft_contact" (ODE's own contact joint
  // with ERP/CFM from ky, by; the cross-check).
  std::string model = "cvode";
  double cvode_rtol = 1e-6;     // CVODE relative tolerance
  double cvode_atol_m = 1e-9;   // CVODE absolute tolerance on foot positions, m (velocities: the same per ms)
  // The body, thighs and shanks collide with the ground too (ODE contacts,
  // docs/simulator.md "Falls"); the feet keep the force above. Off, only the
  // feet touch the ground and a fallen body passes through it.
  bool link_collision = true;
};

enum class Interpolation { ZeroVelocityCubic, Hermite };

// Where in a physics step h the simulator's PD spring is taken (docs/simulator.md
// "Joint control"): kp (q_cmd(t + theta h) - (q + theta h qd_new)), so theta
// h^2 kp is a mass on the joint. Explicit (theta 0) is the step's start,
// trapezoidal (1/2) its middle, implicit (1, backward Euler) its end.
enum class PdSpring { Explicit, Trapezoidal, Implicit };
constexpr double pdSpringTheta(PdSpring spring) {
  return spring == PdSpring::Explicit ? 0.0 : spring == PdSpring::Trapezoidal ? 0.5 : 1.0;
}

struct JointControlParams {
  double hip_kp_n_m_per_rad = 0, hip_kd_n_m_s_per_rad = 0;
  double knee_kp_n_m_per_rad = 0, knee_kd_n_m_s_per_rad = 0;
  double torque_limit_n_m = 0;
  Interpolation interpolation = Interpolation::Hermite;
  PdSpring pd_spring = PdSpring::Explicit;
};

struct SimulatorParams {
  double physics_dt_s = 0;           // physics step
  // A physics step in which a foot touches down or lifts off is taken again
  // in equal substeps no longer than this (Simulation::step).
  double contact_event_step_s = 0;
  int state_publish_every = 1;       // publish HEXAPOD_STATE every N control periods
  double target_timeout_s = 0;       // targets older than this: hold the last one
  double hold_before_ramp_s = 0;     // then hold this long before ramping to stand
  double ramp_to_stand_s = 0;        // duration of the ramp to the standing pose
  double gravity_m_per_s2 = 0;
  double initial_drop_m = 0;         // start with the feet this far above the ground
  std::string ode_stepper = "step";  // "step" (dWorldStep) or "quickstep"
};

// The ground's shape (issue 15, item 3; docs/terrain.md). A uniform slope is
// simulated exactly in the slope's own frame: the ground is the plane z = 0
// there, and gravity is tilted instead (SimModel::gravity). Every state the
// simulator reports is then in that frame: heights, roll and pitch are
// relative to the slope.
//
// Steps and heightfields are a height function z = h(x, y) over that plane
// (hexapod/sim/terrain.hpp): each foot meets the surface's tangent plane
// under it, its force along the local normal.
enum class TerrainKind { Flat, Slope, Steps, Heightfield };
enum class StepsPattern { Stairs, Blocks };
struct TerrainParams {
  TerrainKind kind = TerrainKind::Flat;
  double slope_pitch_deg = 0;  // the ground rises along +x (walking forward is uphill)
  double slope_roll_deg = 0;   // the ground rises along +y (towards the robot's left)
  // steps: edges across x at steps_first_m + k steps_spacing_m, k < steps_count,
  // each a riser steps_edge_m wide; stairs rise steps_height_m at every edge,
  // blocks rise at the even edges and drop back at the odd ones.
  StepsPattern steps_pattern = StepsPattern::Blocks;
  double steps_height_m = 0;   // negative: down
  double steps_first_m = 0;
  double steps_spacing_m = 0;
  int steps_count = 0;
  double steps_edge_m = 0;
  // heightfield: a seeded Gaussian random field, its heights' RMS and its
  // Gaussian correlation length (exp(-r^2 / (2 l^2))); flat for x below
  // heightfield_flat_until_m, blending in over one correlation length.
  double heightfield_rms_m = 0;
  double heightfield_correlation_m = 0;
  int heightfield_seed = 0;
  double heightfield_flat_until_m = 0;
  // heightfield: a grid read from heightfield_file instead of the random
  // field ("" for none; a relative path is from the config file's directory):
  // heights at x0 + i cell, y0 + j cell, row-major by j, interpolated
  // bicubically (Catmull-Rom, C1), held at the grid's edge beyond it.
  std::string heightfield_file;
  struct Grid {
    double x0 = 0, y0 = 0, cell_m = 0;
    int nx = 0, ny = 0;
    std::vector<double> heights;  // nx * ny, index j * nx + i
  } heightfield_grid;
};

struct DmpParams {
  double alpha_z = 0;  // Eq 3.3
  double beta_z = 0;   // Eq 3.3
};

struct ElanfisParams {
  int rules = 0;                 // the one meta-parameter
  std::string membership = "von_mises";  // "von_mises" (Eq 3.9) or "bell"
  double center_jitter = 0;      // fraction of the centre spacing
  double width_min = 0, width_max = 0;  // von Mises h (or bell a, in rad)
  double bell_exponent_min = 0, bell_exponent_max = 0;
  double ridge = 0;              // Tikhonov term on the consequents
  int draws = 1;                 // best of N draws
  unsigned seed = 0;
};

enum class StanceProfile { Ellipse, ConstantSpeed };

// The constant_speed foot path's lift, landing and early-stance dip
// (docs/motion.md "Walking constants"; measured in docs/tuning.md). Section
// 4.2's path is the bare ellipse: none of these is the thesis's.
struct FootPathShapeParams {
  // The lift is timed on the ground's surface, this fraction of the static
  // sinkage m g / (6 beta Ky) (section 2.2's vertical spring) above the stance line.
  double surface_offset_fraction = 0;
  double lift_ramp_cycle_fraction = 0;       // the rise I_u(3, b) to B, as a fraction of the cycle
  int lift_shape_b = 3;                      // b of I_u(3, b): 3 is the quintic smoothstep
  double touchdown_ramp_cycle_fraction = 0;  // the descent from B to the surface
  double landing_speed_m_per_s = 0;          // through the surface at touchdown, at period_s
  double full_lift_swing_fraction = 0;       // a shorter swing lifts B x (1 - beta) / this
  // Below this period the lift and touchdown ramps last as long in seconds as
  // at it, instead of their cycle fractions (0: always the fractions).
  double ramp_floor_period_s = 0;
  std::array<double, kNumWalkingGaits> early_stance_dip_m{};  // tripod, ripple, wave; 0: none
  double early_stance_dip_cycle_fraction = 0;                 // the dip's length
  // Walking backwards (the mirrored path, docs/steering.md): its own values of
  // the two fields above that the backward walk was tuned with, and the
  // mirrored path's shift forward, towards the centre of mass that the
  // knee-forward legs put ahead of the hips.
  struct Backward {
    double surface_offset_fraction = 0;
    double lift_ramp_cycle_fraction = 0;
    double stance_shift_m = 0;
  } backward;
};

struct GaitParams {
  double stride_a_m = 0;          // A: half the stride (x = A cos phi)
  double swing_height_b_m = 0;    // B: foot lift in swing
  double stance_depth_b2_m = 0;   // B': depth of the stance arc below the nominal foot height
  StanceProfile stance_profile = StanceProfile::ConstantSpeed;
  double period_s = 0;            // cycle period at tau = 1
  double coupling_k = 0;          // Eq 4.10
  double transition_s = 0;        // default gait-transition time
  std::array<double, kNumWalkingGaits> duty_factor{};  // tripod, ripple, wave
  FootPathShapeParams foot_path;
  Gait initial_gait = Gait::Tripod;
};

// Sensory feedback into the CPG (docs/motion.md "Sensory feedback"): open
// loop is the thesis; the others read contact and load from HEXAPOD_STATE
// (surface: contact and joint angles, into the DMPs' targets, not the CPG).
enum class FeedbackLaw { OpenLoop, Tegotae, PhaseReset, Surface };
struct FeedbackParams {
  FeedbackLaw law = FeedbackLaw::OpenLoop;
  double tegotae_sigma_rad_per_s = 0;  // Owaki 2013's sigma, at the mean stance load
  double phase_reset_gain = 0;         // 1: phase to touchdown at each touchdown
  double surface_gain = 0;             // 1: each touchdown's measured ground height replaces the estimate
  double surface_release_stance_fraction = 0;  // the offset eases off over this fraction of the stance
  // The stance press (sensory_feedback.hpp): a stance foot under this fraction
  // of the mean stance load is pressed down, no faster than the speed at which
  // the ground's damper adds this many mean stance loads (0: no press).
  double surface_press_below_load_fraction = 0;
  double surface_press_speed_damper_loads = 0;
};

// Skid-steering by the left and right strides (docs/steering.md): a
// commanded turn rate or heading moves a reference heading, and the stride
// differential is this gain times the measured heading's error from it.
struct SteeringParams {
  double heading_gain_per_rad = 0;  // stride differential per radian of heading error
  double max_differential = 0;      // the differential's bound: right legs' stride scale s + d, left s - d
  double max_turn_rate_rad_s = 0;   // a heading target's reference turns at most this fast
};

struct ControllerParams {
  double rate_hz = 0;             // control (and DMP integration) rate
  double stats_period_s = 0;      // HEXAPOD_CONTROLLER_STATS period
  double state_timeout_s = 0;     // lock-step: give up when states stop
  double gait_command_min_interval_s = 0;  // rate limit on gait commands
  FeedbackParams feedback;
  SteeringParams steering;
};

struct Config {
  std::string source;  // the file it was read from, for messages
  RobotParams robot;
  GroundParams ground;
  JointControlParams joint_control;
  SimulatorParams simulator;
  TerrainParams terrain;
  ControllerParams controller;
  GaitParams gait;
  DmpParams dmp;
  ElanfisParams elanfis;
};

// A bad config file: the message names the file, the field and what was
// expected. Processes exit with code 2 on it.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses and validates; every field is required and unknown fields are
// refused, so a typo cannot silently fall back to a default.
Config loadConfig(const std::string& path);
Config parseConfig(const std::string& yaml_text, const std::string& source_name);

// The shipped default file, resolved from the build (for tests and tools).
std::string defaultConfigPath();

}  // namespace hexapod
