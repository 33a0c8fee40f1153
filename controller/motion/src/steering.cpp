#include "hexapod/motion/steering.hpp"

#include <algorithm>
#include <cmath>

namespace hexapod::motion {

double yawOf(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

double wrapToPi(double angle_rad) {
  const double wrapped = std::remainder(angle_rad, kTwoPi);  // in [-pi, pi]
  return wrapped <= -kTwoPi / 2 ? wrapped + kTwoPi : wrapped;
}

namespace {

void aimAtTheCommandedHeading(SteeringState& s) {
  s.target_rad = s.reference_rad + wrapToPi(s.commanded_heading_rad - s.reference_rad);  // the short way round
}

}  // namespace

bool commandTurnRate(double rate_rad_s, SteeringState& s) {
  if (!std::isfinite(rate_rad_s)) return false;
  s.mode = SteeringMode::TurnRate;
  s.turn_rate_rad_s = rate_rad_s;
  return true;
}

bool commandHeading(double heading_rad, SteeringState& s) {
  if (!std::isfinite(heading_rad)) return false;
  s.mode = SteeringMode::Heading;
  s.commanded_heading_rad = heading_rad;
  if (s.heading_known) aimAtTheCommandedHeading(s);
  return true;
}

void stopSteering(SteeringState& s) {
  s = SteeringState{};
}

void stepSteering(const SteeringParams& params, double dt, bool sensed, const std::array<double, 4>& quat,
                  SteeringState& s) {
  if (s.mode == SteeringMode::Off) return;
  if (sensed) {
    const double yaw = yawOf(quat);
    if (!s.heading_known) {
      // The first state since steering began: the reference starts here.
      s.heading_rad = s.reference_rad = yaw;
      if (s.mode == SteeringMode::Heading) aimAtTheCommandedHeading(s);
      s.heading_known = true;
    } else {
      s.heading_rad += wrapToPi(yaw - s.last_yaw_rad);
    }
    s.last_yaw_rad = yaw;
  }
  if (!s.heading_known) {
    s.differential = 0;  // nothing to steer by yet
    return;
  }
  if (s.mode == SteeringMode::TurnRate) {
    s.reference_rad += s.turn_rate_rad_s * dt;
  } else {
    const double step = params.max_turn_rate_rad_s * dt;
    s.reference_rad += std::clamp(s.target_rad - s.reference_rad, -step, step);
  }
  // No wind-up: the reference leads the heading by at most the error that
  // saturates the differential, so a turn the robot cannot follow does not
  // leave a debt of heading to pay back when the command changes.
  const double bound = params.max_differential;
  if (params.heading_gain_per_rad > 0) {
    const double lead = params.max_differential / params.heading_gain_per_rad;
    s.reference_rad = s.heading_rad + std::clamp(s.reference_rad - s.heading_rad, -lead, lead);
  }
  const double d = params.heading_gain_per_rad * (s.reference_rad - s.heading_rad);
  s.differential = std::clamp(d, -bound, bound);
}

}  // namespace hexapod::motion
