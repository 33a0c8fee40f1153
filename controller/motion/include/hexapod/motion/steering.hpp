// Skid-steering for the 2-DOF sagittal legs (issue 15, docs/steering.md).
//
// The legs swing only in the body's x-z plane, so the robot turns as a tank
// does: with the commanded stride scale s, the right legs walk a stride scale
// of s + d and the left legs s - d (both shifted towards zero when the outer
// one would pass max(1, |s|): LocomotionController::step), and a positive
// differential d turns it left (yaw up, counter-clockwise seen from above),
// walking forwards, backwards (s < 0) or on the spot (s = 0). Feet in stance are anchored by the
// ground's tangential springs (Table 2.2), so the front and hind feet must be
// dragged sideways for the body to yaw: the yaw rate per unit differential is
// far below the kinematic 2 v / track width (about 0.2 rad/s per unit in the
// shipped tripod against 1.3) and depends on the ground. So the differential
// is fed back from the measured heading, not computed from kinematics:
//
//   a turn rate moves a reference heading at that rate; a heading target
//   moves it towards the target at max_turn_rate_rad_s; then
//   d = clamp(heading_gain_per_rad * (reference - measured heading), +-max_differential)
//
// The heading integrates d, so this proportional law tracks a ramp in the
// reference with a constant lag and its rate exactly, and settles on a fixed
// target with no error, whatever the yaw rate per unit differential is.
#pragma once

#include <array>

#include "hexapod/config.hpp"
#include "hexapod/motion/gait_demo.hpp"  // kTwoPi

namespace hexapod::motion {

enum class SteeringMode { Off, TurnRate, Heading };

// Plain and copyable: part of LocomotionState.
struct SteeringState {
  SteeringMode mode = SteeringMode::Off;  // Off: the strides are equal and nothing is sensed
  double turn_rate_rad_s = 0;  // TurnRate: the reference heading's rate
  double commanded_heading_rad = 0;  // Heading: as commanded (world frame, any turn)
  double target_rad = 0;       // Heading: the command, unwrapped the short way from the reference
  double reference_rad = 0;    // the reference heading, unwrapped
  double heading_rad = 0;      // the measured heading, unwrapped
  double last_yaw_rad = 0;     // the last sensed yaw, in (-pi, pi]
  bool heading_known = false;  // a state has been sensed since steering began
  double differential = 0;     // this tick's d: right legs' stride scale s + d, left legs' s - d
};

// The yaw (heading) of a body-to-world quaternion (w, x, y, z), in (-pi, pi].
double yawOf(const std::array<double, 4>& quat);
// The angle in (-pi, pi].
double wrapToPi(double angle_rad);

// Commands; each returns false and changes nothing for a non-finite value.
// After Off, the reference starts at the heading of the next sensed state.
bool commandTurnRate(double rate_rad_s, SteeringState& s);
bool commandHeading(double heading_rad, SteeringState& s);  // an absolute heading, world frame
void stopSteering(SteeringState& s);

// One control tick: sense the heading (when `sensed`), move the reference and
// set s.differential, within +-max_differential.
void stepSteering(const SteeringParams& params, double dt, bool sensed, const std::array<double, 4>& quat,
                  SteeringState& s);

}  // namespace hexapod::motion
