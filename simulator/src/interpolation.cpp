#include "hexapod/sim/interpolation.hpp"

#include <algorithm>

namespace hexapod::sim {

CubicSegment makeSegment(Interpolation kind, double t0, double T, double q0, double v0, double q1,
                         double v1) {
  if (kind == Interpolation::ZeroVelocityCubic) v0 = v1 = 0;
  CubicSegment s;
  s.t0 = t0;
  s.duration = T;
  s.c[0] = q0;
  s.c[1] = v0;
  if (T <= 0) {
    s.c[0] = q1;
    s.c[1] = 0;
    return s;
  }
  const double dq = q1 - q0;
  s.c[2] = (3 * dq - (2 * v0 + v1) * T) / (T * T);
  s.c[3] = (-2 * dq + (v0 + v1) * T) / (T * T * T);
  return s;
}

void evaluate(const CubicSegment& seg, double t, double& q, double& qd) {
  double s = std::max(0.0, t - seg.t0);
  // Up to the end (within rounding of the time base) the cubic; for one more
  // duration its end velocity carried on; then a hold there.
  if (s > seg.duration + 1e-9) {
    const double T = seg.duration;
    const double q_end = seg.c[0] + T * (seg.c[1] + T * (seg.c[2] + T * seg.c[3]));
    const double qd_end = seg.c[1] + T * (2 * seg.c[2] + 3 * T * seg.c[3]);
    const double late = s - T;
    if (late <= T) {
      q = q_end + late * qd_end;
      qd = qd_end;
    } else {
      q = q_end + T * qd_end;
      qd = 0;
    }
    return;
  }
  s = std::min(s, seg.duration);
  q = seg.c[0] + s * (seg.c[1] + s * (seg.c[2] + s * seg.c[3]));
  qd = seg.c[1] + s * (2 * seg.c[2] + 3 * s * seg.c[3]);
}

CubicSegment holdSegment(double t0, double q) {
  CubicSegment s;
  s.t0 = t0;
  s.c[0] = q;
  return s;
}

double pdTorque(double kp, double kd, double limit, double q_cmd, double qd_cmd, double q, double qd) {
  return std::clamp(kp * (q_cmd - q) + kd * (qd_cmd - qd), -limit, limit);
}

}  // namespace hexapod::sim
