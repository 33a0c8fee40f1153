#include "hexapod/motion/gait_demo.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hexapod::motion {

double wrapPhase(double phase) {
  double wrapped = std::fmod(phase, kTwoPi);
  if (wrapped < 0) wrapped += kTwoPi;
  // fmod of a value just below a multiple of 2*pi can round up to 2*pi itself.
  return wrapped >= kTwoPi ? 0.0 : wrapped;
}

double wrappedDifference(double a, double b) { return wrapPhase(a - b + kPi) - kPi; }

FootPathParams FootPathParams::fromConfig(const Config& config, Gait gait) {
  if (gait == Gait::Stand) throw std::invalid_argument("FootPathParams: Stand has no foot path");
  FootPathParams p;
  p.stride_a_m = config.gait.stride_a_m;
  p.swing_height_b_m = config.gait.swing_height_b_m;
  p.stance_depth_b2_m = config.gait.stance_depth_b2_m;
  p.profile = config.gait.stance_profile;
  p.duty_factor = config.gait.duty_factor[static_cast<int>(gait)];
  p.stand_height_m = config.robot.stand_height_m;
  return p;
}

bool inStance(const FootPathParams& path, double phase) {
  return wrapPhase(phase) < kTwoPi * path.duty_factor;
}

namespace {

// 64 u^3 (1-u)^3: a bump of height 1 at u = 1/2 with zero slope and curvature at
// both ends, so lift-off and touchdown have no velocity or acceleration jump.
double smoothBump(double u) {
  const double w = u * (1.0 - u);
  return 64.0 * w * w * w;
}

// 10u^3 - 15u^4 + 6u^5: from 0 to 1 with zero slope and curvature at both ends.
double quinticRise(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }

}  // namespace

FootPoint footPosition(const FootPathParams& path, double phase) {
  const double phi = wrapPhase(phase);
  const double beta = path.duty_factor;
  const double stance_end = kTwoPi * beta;
  const double A = path.stride_a_m;
  const double h = path.stand_height_m;
  if (path.profile == StanceProfile::Ellipse) {
    // Section 4.2's ellipse, mirrored so that +x is forward and started at
    // touchdown; psi is linear in phase on each half so stance takes beta.
    const bool stance = phi < stance_end;
    const double psi = stance ? kPi * phi / stance_end
                              : kPi + kPi * (phi - stance_end) / (kTwoPi - stance_end);
    const double height = stance ? path.stance_depth_b2_m : path.swing_height_b_m;
    return {A * std::cos(psi), -h - height * std::sin(psi)};
  }
  if (phi < stance_end) {
    const double s = phi / stance_end;
    return {A * (1.0 - 2.0 * s), -h - path.stance_depth_b2_m * smoothBump(s)};
  }
  const double u = (phi - stance_end) / (kTwoPi - stance_end);
  // dx/du at both ends equals the stance's constant ground speed in swing time.
  const double end_slope = -2.0 * A * (1.0 - beta) / beta;
  const double x = -A + end_slope * u + (2.0 * A - end_slope) * quinticRise(u);
  return {x, -h + path.swing_height_b_m * smoothBump(u)};
}

LegAngles legAnglesAt(const FootPathParams& path, const LegGeometry& leg, double phase) {
  const FootPoint foot = footPosition(path, phase);
  LegAngles q;
  if (inverseKinematics(leg, foot, q) != IkStatus::Ok) {
    std::ostringstream msg;
    msg << "gait demonstration: the foot path point (" << foot.x << ", " << foot.z
        << ") m at phase " << phase << " rad is out of the leg's reach";
    throw std::runtime_error(msg.str());
  }
  return q;
}

namespace {

void differentiatePeriodic(JointDemonstration& j, double dt) {
  const Eigen::Index n = j.q.size();
  j.qd.resize(n);
  j.qdd.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double prev = j.q[(k + n - 1) % n], next = j.q[(k + 1) % n];
    j.qd[k] = (next - prev) / (2.0 * dt);
    j.qdd[k] = (next - 2.0 * j.q[k] + prev) / (dt * dt);
  }
}

}  // namespace

LegDemonstration sampleDemonstration(const FootPathParams& path, const LegGeometry& leg,
                                     double period_s, double rate_hz, double offset_ticks) {
  const long n = std::lround(period_s * rate_hz);
  if (n < 8) throw std::invalid_argument("sampleDemonstration: fewer than 8 samples per cycle");
  LegDemonstration demo;
  demo.period_s = period_s;
  demo.dt_s = period_s / static_cast<double>(n);
  demo.foot_x.resize(n);
  demo.foot_z.resize(n);
  for (JointDemonstration* j : {&demo.hip, &demo.knee}) {
    j->phase.resize(n);
    j->q.resize(n);
  }
  for (long k = 0; k < n; ++k) {
    const double phase = kTwoPi * (static_cast<double>(k) + offset_ticks) / static_cast<double>(n);
    const FootPoint foot = footPosition(path, phase);
    const LegAngles q = legAnglesAt(path, leg, phase);
    demo.foot_x[k] = foot.x;
    demo.foot_z[k] = foot.z;
    demo.hip.phase[k] = demo.knee.phase[k] = phase;
    demo.hip.q[k] = q.hip;
    demo.knee.q[k] = q.knee;
  }
  differentiatePeriodic(demo.hip, demo.dt_s);
  differentiatePeriodic(demo.knee, demo.dt_s);
  return demo;
}

}  // namespace hexapod::motion
