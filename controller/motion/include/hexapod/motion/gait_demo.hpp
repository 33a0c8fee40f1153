// Gait demonstrations (thesis section 4.2): the foot path of one leg relative
// to its hip, sampled at the control rate and turned into hip and knee
// trajectories by inverse kinematics.
//
// Phase convention (fixed by the project): leg phase 0 is touchdown. Stance is
// phase [0, 2*pi*beta): the foot moves from x = +A to x = -A while the body moves
// forward. Swing is [2*pi*beta, 2*pi): the foot lifts by up to B and returns
// forward. docs/motion.md derives both profiles.
#pragma once

#include <Eigen/Core>

#include "hexapod/config.hpp"
#include "hexapod/kinematics.hpp"

namespace hexapod::motion {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

// Wraps to [0, 2*pi).
double wrapPhase(double phase);
// a - b wrapped to [-pi, pi).
double wrappedDifference(double a, double b);

// Which way the body walks (issue 15; docs/steering.md "Walking backwards").
// Backward is the forward path mirrored about the hip's vertical, x -> -x: in
// stance the foot moves forward, from x = -A to x = +A, so the body goes
// backward at the forward speed, and the swing carries it back over the same
// lift. Phase 0 is still touchdown and stance still the fraction beta, so the
// CPG's timing (Table 4.1) and the duty factor are the forward gait's. The
// hip alone reversed (a negative stride scale on the forward DMPs) does not
// mirror the path: the foot's height depends on both joints, so its stance
// is no longer flat; reversing the knee too would put it on the other branch.
// The robot is not symmetric front to back (its knee-forward legs, 6 of its
// 8 kg, put the centre of mass ~3.4 cm ahead of the hips), so a backward step
// lands its hind feet nearly unloaded; three values of the path are the
// backward walk's own (gait.foot_path.backward, fromConfig says which).
enum class WalkDirection { Forward = 0, Backward = 1 };
constexpr int kNumWalkDirections = 2;
const char* directionName(WalkDirection direction);  // "forward" or "backward"

// Every quantity that shapes the path comes from the config (docs/motion.md
// "Walking constants"); FootPathParams::fromConfig states each formula:
//   A, B', h, beta          gait.stride_a_m, gait.stance_depth_b2_m, robot.stand_height_m, gait.duty_factor
//   B                       gait.swing_height_b_m x min(1, (1 - beta) / gait.foot_path.full_lift_swing_fraction)
//   surface_offset_m        gait.foot_path.surface_offset_fraction x m g / (6 beta Ky): the static sinkage of
//                           section 2.2's vertical spring (Table 2.2 Ky) under the mass m (Table 2.1: body + 6
//                           thighs + 6 shanks) spread over the gait's mean 6 beta stance feet
//   lift_ramp_rad, touchdown_ramp_rad, landing_dip_rad   2 pi x the gait.foot_path.*_cycle_fraction
//   lift_shape              gait.foot_path.lift_shape_b
//   landing_m_per_rad       gait.foot_path.landing_speed_m_per_s x gait.period_s / (2 pi)
//   landing_dip_m           gait.foot_path.early_stance_dip_m.<gait>
// and, inside the path (footPosition), not tuned: the lift is timed on
// d = min(surface_offset_m, B / 2) (the cap keeps the surface below the lift's
// top), and the landing sinks from d to the stance line over 2 d / w of phase
// (w = landing_m_per_rad; the time a uniform deceleration from w to rest takes
// over d). fromConfig refuses a landing too slow to end within the stance.
// The shipped values were measured in the simulator at one ground and one
// mass (docs/tuning.md); the gait library records them and the values they
// derive from, and refuses to load against a config that differs.

struct FootPathParams {
  double stride_a_m = 0;         // A: the foot moves between x = +A and x = -A
  double swing_height_b_m = 0;   // B: largest lift in swing
  double stance_depth_b2_m = 0;  // B': largest dip below the stance line
  StanceProfile profile = StanceProfile::ConstantSpeed;
  double duty_factor = 0.5;      // beta: the stance fraction of the cycle
  double stand_height_m = 0;     // the stance line is z = -stand_height_m
  // ConstantSpeed only. The ground's surface sits this far above the stance
  // line under the gait's mean stance load (the stance feet sink into the
  // spring ground): the lift is timed so the foot crosses the surface, not the
  // stance line, at lift-off (2 pi beta) and touchdown (0).
  double surface_offset_m = 0;
  // ConstantSpeed only: phase (rad) the lift takes to rise from the stance
  // line to B after lift-off, and to come back down to it at touchdown.
  double lift_ramp_rad = 0;
  double touchdown_ramp_rad = 0;
  // Shape b of the lift ramp, I_u(3, b) (>= 3; 3 is the quintic smoothstep).
  int lift_shape = 3;
  // Foot speed through the surface at touchdown, m per rad of phase.
  double landing_m_per_rad = 0;
  // ConstantSpeed only: early stance presses the foot landing_dip_m below the
  // stance line, a smooth bump over phase [0, landing_dip_rad) (0: none).
  double landing_dip_m = 0;
  double landing_dip_rad = 0;
  // Backward: the path mirrored, x -> -x (WalkDirection), then moved forward
  // by backward_shift_m: x -> backward_shift_m - x.
  WalkDirection direction = WalkDirection::Forward;
  double backward_shift_m = 0;

  static FootPathParams fromConfig(const Config& config, Gait gait,
                                   WalkDirection direction = WalkDirection::Forward);
};

// The foot relative to the hip at a leg phase (any real number; it is wrapped),
// mirrored and shifted (x -> backward_shift_m - x) for WalkDirection::Backward.
//   Ellipse (the thesis's path): the ellipse angle psi runs linearly over
//     [0, pi) in stance and [pi, 2*pi) in swing, x = A cos psi, z = -h - B' sin psi
//     in stance and -h - B sin psi in swing.
//   ConstantSpeed: x falls linearly in stance; the swing is a quintic that
//     joins it with matching velocity and zero acceleration. The lift rises
//     from the stance line to B by I_u(3, lift_shape) over lift_ramp_rad,
//     holds B, comes down by a quintic over touchdown_ramp_rad to the surface
//     at landing_m_per_rad, and sinks on to the stance line by a quintic
//     Hermite; it is shifted so that the foot passes surface_offset_m (the
//     ground) exactly at lift-off and touchdown. landing_dip_m presses early
//     stance below the stance line. The path is twice continuously
//     differentiable.
FootPoint footPosition(const FootPathParams& path, double phase);
// How much longer in phase the path's ramps are than their cycle fractions:
// max(1, gait.foot_path.ramp_floor_period_s / gait.period_s), so that below
// the floor period they keep that period's seconds (gait_demo.cpp).
double rampStretch(const Config& config);
// The surface the lift and the landing are timed on, d = min(surface_offset_m,
// B / 2), above the stance line (the cap keeps it below the lift's top).
double liftSurfaceOffset(const FootPathParams& path);
bool inStance(const FootPathParams& path, double phase);

// Hip and knee angles at a phase. Throws std::runtime_error if the path leaves
// the leg's reach (never returns NaN).
LegAngles legAnglesAt(const FootPathParams& path, const LegGeometry& leg, double phase);

// One joint, sampled periodically: sample k is at phase 2*pi*(k + offset)/N.
// qd and qdd are periodic central differences.
struct JointDemonstration {
  Eigen::VectorXd phase, q, qd, qdd;
};

struct LegDemonstration {
  double period_s = 0;
  double dt_s = 0;  // period_s / N; equals 1/rate when the period holds a whole number of ticks
  Eigen::VectorXd foot_x, foot_z;
  JointDemonstration hip, knee;
  const JointDemonstration& joint(int j) const { return j == 0 ? hip : knee; }
};

// Samples at the control rate, N = round(period * rate) samples per cycle,
// shifted by offset_ticks (in [0, 1)) of a tick.
LegDemonstration sampleDemonstration(const FootPathParams& path, const LegGeometry& leg,
                                     double period_s, double rate_hz, double offset_ticks = 0.0);

}  // namespace hexapod::motion
