// Joint command interpolation (section 4.1) and the PD law.
//
// A segment runs from the current commanded position (and, for Hermite, its
// velocity) to a target over one control period. Two cubics:
//   ZeroVelocityCubic  Eq 4.1-4.2 with zero velocity at both ends: the command
//                      stops at every sample; starting a segment mid-way
//                      resets the velocity to zero (continuous position only, C0);
//   Hermite            starts from the commanded velocity and ends at the
//                      target's qd (continuous position and velocity, C1).
// After its end a segment goes on at its end velocity for one more duration
// (a target late by up to a period, as in real time when it arrives just
// after the physics step it usually makes, continues the motion instead of
// stopping the joint), then holds that position with zero velocity.
#pragma once

#include "hexapod/config.hpp"

namespace hexapod::sim {

struct CubicSegment {
  double t0 = 0;        // s, start
  double duration = 0;  // s
  double c[4] = {0, 0, 0, 0};  // q(s) = c0 + c1 s + c2 s^2 + c3 s^3, s = t - t0
};

CubicSegment makeSegment(Interpolation kind, double t0, double duration, double q0, double v0,
                         double q1, double v1);

// Position and velocity at t (t before t0 evaluates at t0; after the end, as above).
void evaluate(const CubicSegment& seg, double t, double& q, double& qd);

// A constant hold at q.
CubicSegment holdSegment(double t0, double q);

// PD torque with the torque limit: kp (q_cmd - q) + kd (qd_cmd - qd), clamped.
double pdTorque(double kp, double kd, double limit, double q_cmd, double qd_cmd, double q, double qd);

}  // namespace hexapod::sim
