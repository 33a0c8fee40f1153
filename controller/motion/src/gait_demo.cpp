#include "hexapod/motion/gait_demo.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hexapod::motion {

double liftSurfaceOffset(const FootPathParams& path) {
  return std::min(path.surface_offset_m, 0.5 * path.swing_height_b_m);
}

namespace {

// ConstantSpeed: the phase the landing takes to sink from the surface to the
// stance line, 2 d / w (0 without a lift or a landing speed).
double landingSinkPhase(const FootPathParams& path) {
  return path.swing_height_b_m > 0.0 && path.landing_m_per_rad > 0.0
             ? 2.0 * liftSurfaceOffset(path) / path.landing_m_per_rad
             : 0.0;
}

}  // namespace

double wrapPhase(double phase) {
  double wrapped = std::fmod(phase, kTwoPi);
  if (wrapped < 0) wrapped += kTwoPi;
  // fmod of a value just below a multiple of 2*pi can round up to 2*pi itself.
  return wrapped >= kTwoPi ? 0.0 : wrapped;
}

double wrappedDifference(double a, double b) { return wrapPhase(a - b + kPi) - kPi; }

const char* directionName(WalkDirection direction) {
  return direction == WalkDirection::Backward ? "backward" : "forward";
}

namespace {

// Whether the path keeps both joints within robot's limits (and in reach) at
// every phase the training and validation samples take: 4 per control tick.
bool withinJointLimits(const Config& config, const FootPathParams& path) {
  const LegGeometry leg = LegGeometry::fromConfig(config.robot);
  const long n = 4 * std::lround(config.gait.period_s * config.controller.rate_hz);
  const RobotParams& r = config.robot;
  for (long k = 0; k < n; ++k) {
    LegAngles q;
    if (inverseKinematics(leg, footPosition(path, kTwoPi * static_cast<double>(k) / static_cast<double>(n)), q) !=
        IkStatus::Ok) {
      return false;
    }
    if (q.hip < r.hip_min_rad || q.hip > r.hip_max_rad || q.knee < r.knee_min_rad || q.knee > r.knee_max_rad) {
      return false;
    }
  }
  return true;
}

// The backward stance's shift towards the centre of mass: the configured one
// where the mirrored path keeps the joints within their limits with it, else
// the largest that does (bisection down to 0, the mirror about the hip, which
// spans the forward path's positions). The configured shift was tuned at the
// shipped stride; a longer stride or a higher lift reaches the hip's limit
// with less, and a forward walk must not be refused for its backward set.
double fittedBackwardShift(const Config& config, FootPathParams path, double configured) {
  path.backward_shift_m = configured;
  if (configured <= 0.0 || withinJointLimits(config, path)) return configured;
  double lo = 0.0, hi = configured;
  for (int i = 0; i < 30; ++i) {
    path.backward_shift_m = 0.5 * (lo + hi);
    (withinJointLimits(config, path) ? lo : hi) = path.backward_shift_m;
  }
  return lo;
}

}  // namespace

double rampStretch(const Config& config) {
  const double floor_s = config.gait.foot_path.ramp_floor_period_s;
  return floor_s > config.gait.period_s ? floor_s / config.gait.period_s : 1.0;
}

FootPathParams FootPathParams::fromConfig(const Config& config, Gait gait, WalkDirection direction) {
  if (gait == Gait::Stand) throw std::invalid_argument("FootPathParams: Stand has no foot path");
  const FootPathShapeParams& shape = config.gait.foot_path;
  const int g = static_cast<int>(gait);
  FootPathParams p;
  p.stride_a_m = config.gait.stride_a_m;
  // Below ramp_floor_period_s the ramps keep the durations they have at that
  // period (they are cycle fractions, stretched here in phase). The joint
  // servos lag a fixed time, not a fixed phase (~9 ms at the shipped PD): at
  // 0.7 s the fractions' faster descent met the ground harder, the impact
  // threw the body up and the tripod's fore feet touched down twice a cycle
  // (docs/motion.md "Faster gaits"). A longer period keeps the fractions: a
  // ramp held to its seconds there would be sharper in phase than the DMP
  // reproduces, and the tripod bounced at 1.5 and 2 s.
  const double stretch = rampStretch(config);
  // A swing shorter than full_lift_swing_fraction of the cycle lifts
  // proportionally less, so the short swing's vertical speeds and
  // accelerations are no larger than the longer swings' (wave: 1/6 of the
  // cycle against 0.25, B x 2/3; at the full B its hind feet were thrown in
  // late and left early, docs/tuning.md). It stays a fraction of the cycle:
  // held in seconds below ramp_floor_period_s as well, it cost the ripple its
  // lag bound at 0.85 s.
  p.swing_height_b_m =
      config.gait.swing_height_b_m * std::min(1.0, (1.0 - config.gait.duty_factor[g]) / shape.full_lift_swing_fraction);
  p.stance_depth_b2_m = config.gait.stance_depth_b2_m;
  p.profile = config.gait.stance_profile;
  p.duty_factor = config.gait.duty_factor[g];
  p.stand_height_m = config.robot.stand_height_m;
  // The weight spread over the gait's mean number of stance feet (6 beta)
  // compresses the vertical ground spring (section 2.2, Table 2.2's Ky) by
  // m g / (6 beta Ky); the lift is timed on surface_offset_fraction of it,
  // where the lightest-loaded feet meet the surface (a tripod's fore and hind
  // feet carry 1/4 of the weight, not the mean 1/3; docs/tuning.md).
  const RobotParams& r = config.robot;
  const double mass_kg = totalMassKg(r);
  const bool backward = direction == WalkDirection::Backward;
  const double offset_fraction =
      backward ? shape.backward.surface_offset_fraction : shape.surface_offset_fraction;
  p.surface_offset_m = offset_fraction * mass_kg * config.simulator.gravity_m_per_s2 /
                       (6.0 * p.duty_factor * config.ground.ky_n_per_m);
  p.lift_ramp_rad =
      kTwoPi * stretch * (backward ? shape.backward.lift_ramp_cycle_fraction : shape.lift_ramp_cycle_fraction);
  p.touchdown_ramp_rad = kTwoPi * stretch * shape.touchdown_ramp_cycle_fraction;
  p.lift_shape = shape.lift_shape_b;
  // m/s at the trained period to m per rad of phase: the phase runs at
  // 2 pi / period_s rad/s (tau phidot = 1, Eq 3.5, tau = period / 2 pi).
  p.landing_m_per_rad = shape.landing_speed_m_per_s * config.gait.period_s / kTwoPi;
  // The early-stance dip: in the wave a hind leg lands as the opposite front
  // leg lifts off; the body rocks about the other diagonal and lifts the hind
  // hip ~3 mm, so the just-landed hind foot bounced off and landed again
  // ~26 deg late. 0.5-2.0 mm over 0.2 cycle keeps it down at the shipped
  // config (0.3 does not, 2.25 makes the front feet bounce; docs/tuning.md;
  // 1.7-2.0 mm before the simulator's contact-event fix).
  p.landing_dip_m = shape.early_stance_dip_m[g];
  p.landing_dip_rad = kTwoPi * shape.early_stance_dip_cycle_fraction;
  p.direction = direction;
  // The backward walk's own values (gait.foot_path.backward; docs/steering.md
  // "Walking backwards"), above and here. Its landing feet are the hind ones,
  // and with the centre of mass ahead of the hips (the knee-forward legs) a
  // tripod's hind foot lands under about a third of the load a forward
  // step's fore foot does (statics of the three feet): it meets the surface
  // higher (a smaller surface offset), and a slower lift-off of the other
  // tripod hands the load on to it more gently. The shift moves the stance
  // towards the centre of mass (a mirror about it would need twice its
  // 3.4 cm; the swing's overshoot ahead reaches the 1.2 rad hip limit at
  // about 1.9 cm). The values were tuned in the simulator at the shipped
  // ground and mass, as the forward ones were (docs/tuning.md).
  if (backward) p.backward_shift_m = fittedBackwardShift(config, p, shape.backward.stance_shift_m);
  if (p.profile == StanceProfile::ConstantSpeed && p.swing_height_b_m > 0.0) {
    // The landing sinks from the surface to the stance line over 2 d / w of
    // phase (liftAboveStanceLine); it must end within the stance.
    const double d = liftSurfaceOffset(p);
    const double sink_rad = landingSinkPhase(p);
    if (sink_rad >= std::min(kPi, kTwoPi * p.duty_factor)) {
      std::ostringstream msg;
      msg << config.source << ": gait.foot_path.landing_speed_m_per_s " << shape.landing_speed_m_per_s << ": the "
          << gaitName(gait) << " foot would take " << sink_rad / kTwoPi
          << " of the cycle to sink from the surface to the stance line (" << d
          << " m), longer than its stance or half the cycle; raise it";
      throw std::runtime_error(msg.str());
    }
  }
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

// The regularized incomplete beta function I_u(3, b) for an integer b >= 3: a
// rise from 0 to 1 whose slope and curvature are zero at u = 0 and whose
// first b - 1 derivatives are zero at u = 1. b = 3 is quinticRise; a larger b
// rises sooner and comes to rest more gently.
double betaRise(double u, int b) {
  // 1 - sum_{j < 3} C(n, j) u^j (1-u)^(n-j), n = b + 2.
  const int n = b + 2;
  const double v = 1.0 - u;
  double vn2 = 1.0;  // (1-u)^(n-2)
  for (int k = 0; k < n - 2; ++k) vn2 *= v;
  return 1.0 - vn2 * (v * v + n * u * v + 0.5 * n * (n - 1) * u * u);
}

// The u in [0, 1] at which betaRise(u, b) = level (level in [0, 1]), by bisection.
double betaRiseInverse(double level, int b) {
  thread_local double cached_level = -1.0, cached_u = 0.0;
  thread_local int cached_b = -1;
  if (level == cached_level && b == cached_b) return cached_u;
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (betaRise(mid, b) < level ? lo : hi) = mid;
  }
  cached_level = level;
  cached_b = b;
  cached_u = 0.5 * (lo + hi);
  return cached_u;
}

// Height of the constant-speed path's lift above the stance line (docs/motion.md).
//  - Lift-off: a rise I_u(3, lift_shape) to B over lift_ramp_rad, quick at
//    first and coming to rest gently, started early by the phase it takes to
//    reach the ground's surface (surface_offset_m above the stance line), so
//    that the foot leaves the ground at 2 pi beta.
//  - Touchdown: from B down to the surface over touchdown_ramp_rad, arriving
//    at phase 0 with the small landing speed landing_m_per_rad and no
//    acceleration, then on into the ground at that speed, slowing to rest on
//    the stance line (a quintic Hermite over 2 d / w): the load comes on
//    gradually instead of in an impact on the stiff, heavily damped ground.
double liftAboveStanceLine(const FootPathParams& path, double phi) {
  const double B = path.swing_height_b_m;
  if (B <= 0.0) return 0.0;
  const double d = liftSurfaceOffset(path);
  const double swing = kTwoPi * (1.0 - path.duty_factor);
  const double w = path.landing_m_per_rad;
  double up = path.lift_ramp_rad, down = path.touchdown_ramp_rad;
  const double at_surface_up = betaRiseInverse(d / B, path.lift_shape);
  // The ramps may not overlap: scale both down to fit the swing.
  const double fit = swing / (up * (1.0 - at_surface_up) + down);
  if (fit < 1.0) {
    up *= fit;
    down *= fit;
  }
  const double lead_up = up * at_surface_up;
  // Phase after lift-off's ramp start, and phase to go to touchdown (negative after it).
  const double v = wrapPhase(phi - (kTwoPi * path.duty_factor - lead_up));
  const double to_touchdown = wrappedDifference(0.0, phi);
  const double sink = landingSinkPhase(path);
  if (to_touchdown <= 0.0 && -to_touchdown < sink) {
    const double s = -to_touchdown / sink;  // quintic Hermite: d, slope -w -> 0, 0
    const double h0 = 1.0 - s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    const double h1 = s - s * s * s * (6.0 - 8.0 * s + 3.0 * s * s);
    return d * h0 - w * sink * h1;
  }
  if (to_touchdown > 0.0 && to_touchdown <= down) {
    const double r = quinticRise(to_touchdown / down);
    return d + w * to_touchdown * (1.0 - r) + (B - d) * r;
  }
  if (v < up) return B * betaRise(v / up, path.lift_shape);
  if (v < swing + lead_up) return B;
  return 0.0;
}

}  // namespace

namespace {

FootPoint forwardFootPosition(const FootPathParams& path, double phase) {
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
  double lift = liftAboveStanceLine(path, phi);
  if (path.landing_dip_m > 0.0 && phi < path.landing_dip_rad) {
    lift -= path.landing_dip_m * smoothBump(phi / path.landing_dip_rad);
  }
  if (phi < stance_end) {
    const double s = phi / stance_end;
    return {A * (1.0 - 2.0 * s), -h - path.stance_depth_b2_m * smoothBump(s) + lift};
  }
  const double u = (phi - stance_end) / (kTwoPi - stance_end);
  // dx/du at both ends equals the stance's constant ground speed in swing time.
  const double end_slope = -2.0 * A * (1.0 - beta) / beta;
  const double x = -A + end_slope * u + (2.0 * A - end_slope) * quinticRise(u);
  return {x, -h + lift};
}

}  // namespace

FootPoint footPosition(const FootPathParams& path, double phase) {
  const FootPoint foot = forwardFootPosition(path, phase);
  // Backward walks the path mirrored about the hip's vertical and moved
  // forward (fromConfig gave it its own lift timing): phase 0 is touchdown and
  // the stance lasts beta, as forward.
  if (path.direction == WalkDirection::Backward) return {path.backward_shift_m - foot.x, foot.z};
  return foot;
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
