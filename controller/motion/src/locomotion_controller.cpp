#include "hexapod/motion/locomotion_controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "hexapod/kinematics.hpp"
#include "hexapod/motion/elanfis.hpp"
#include "hexapod/motion/gait_demo.hpp"

namespace hexapod::motion {

namespace {

// C1 ramp from 0 to 1: no step in any blended quantity's rate at either end.
double smoothstep(double s) { return s * s * (3.0 - 2.0 * s); }

// Bitwise, not ==: the same bits give the same forcing terms (0.0 and -0.0 need not).
bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::array<double, kNumWalkingGaits> oneHot(Gait gait) {
  std::array<double, kNumWalkingGaits> w{};
  w[static_cast<int>(gait)] = 1.0;
  return w;
}

}  // namespace

LocomotionController::LocomotionController(const Config& config, const GaitLibrary& library)
    : dt_(1.0 / config.controller.rate_hz),
      gains_{config.dmp.alpha_z, config.dmp.beta_z},
      default_transition_s_(config.gait.transition_s),
      default_period_s_(config.gait.period_s),
      initial_gait_(config.gait.initial_gait),
      duty_factor_(config.gait.duty_factor),
      feedback_(config.controller.feedback,
                totalMassKg(config.robot) * config.simulator.gravity_m_per_s2,
                LegGeometry::fromConfig(config.robot), config.ground.by_n_s_per_m),
      leg_(LegGeometry::fromConfig(config.robot)),
      // The release keeps its seconds below the ramps' floor period, as the
      // path's own landing does (rampStretch): at 0.7 s a release of 0.15 of
      // the stance let the tripod's fore feet bounce (lags 45 deg, 2
      // touchdowns a cycle), stretched they land once (5.7 deg).
      surface_release_stance_fraction_(
          std::min(0.5, config.controller.feedback.surface_release_stance_fraction * rampStretch(config))),
      steering_(config.controller.steering) {
  cpg_params_.coupling_k = config.gait.coupling_k;
  const LegAngles stand = standingPose(config.robot);
  goal_ = {stand.hip, stand.knee};
  min_ = {config.robot.hip_min_rad, config.robot.knee_min_rad};
  max_ = {config.robot.hip_max_rad, config.robot.knee_max_rad};
  const Gait first_walking = initial_gait_ == Gait::Stand ? Gait::Tripod : initial_gait_;
  if (!library.has(first_walking)) {
    throw std::invalid_argument(config.source + ": the gait library was not trained for " +
                                gaitName(first_walking) + ", the gait the controller starts in");
  }
  for (WalkDirection direction : {WalkDirection::Forward, WalkDirection::Backward}) {
    for (Gait g : {Gait::Tripod, Gait::Ripple, Gait::Wave}) {
      trained_[static_cast<int>(g)] = library.has(g);
      // A gait the library lacks holds the first gait's DMPs in its slot, so
      // that the slots stay indexed by gait. They are never evaluated: the
      // gait's forcing weight stays 0, since requestGait refuses it.
      const GaitDmps& source = library.dmps(library.has(g) ? g : first_walking);
      for (int joint : {kHip, kKnee}) dmps_.push_back(source.joint(joint, direction));
      const auto* hip = dynamic_cast<const Elanfis*>(&source.joint(kHip, direction).forcingTerm());
      const auto* knee = dynamic_cast<const Elanfis*>(&source.joint(kKnee, direction).forcingTerm());
      const int set = static_cast<int>(g) + kNumWalkingGaits * static_cast<int>(direction);
      shared_premise_[set] = hip && knee && hip->sharesPremiseWith(*knee);
      if (config.controller.feedback.law == FeedbackLaw::Surface) {
        const FootPathParams path = FootPathParams::fromConfig(config, g, direction);
        touchdown_z_m_[set] = footPosition(path, 0.0).z;
        surface_offset_m_[set] = liftSurfaceOffset(path);
      }
    }
  }
  // Every gait's DMPs were trained at gait.period_s (GaitLibrary checks tau_s).
  trained_step_ = trainedStep(gains_, dmps_.front().tauDemo(), dt_);
  if (default_period_s_ < minPeriodS() || default_period_s_ > kMaxPeriodS) {
    throw std::invalid_argument(config.source + ": gait.period_s is outside the controller's range");
  }
  reset();
}

void LocomotionController::reset() {
  s_.walking_gait = initial_gait_ == Gait::Stand ? Gait::Tripod : initial_gait_;
  s_.gait = initial_gait_;
  GaitBlend start;
  start.alpha = gaitPhaseOffsets(s_.walking_gait);
  start.forcing_weight = oneHot(s_.walking_gait);
  start.frequency = kTwoPi / default_period_s_;
  start.gait_amplitude = 0.0;
  start.duty_factor = duty_factor_[static_cast<int>(s_.walking_gait)];
  s_.from = s_.current = s_.to = start;
  s_.cpg.phase = equilibriumPhases(start.alpha);
  s_.phase_rate.fill(start.frequency);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    s_.dmp[hipIndex(leg)] = {goal_[kHip], 0.0};
    s_.dmp[kneeIndex(leg)] = {goal_[kKnee], 0.0};
  }
  s_.stride_scale = s_.stride_scale_target = 1.0;
  s_.time = 0;
  s_.progress = 1.0;
  s_.feedback = FeedbackMemory{};
  s_.sensed = SensedState{};
  s_.failed_leg = -1;
  s_.leg_failure = LegFailure::None;
  if (initial_gait_ != Gait::Stand) {
    GaitBlend walking = start;
    walking.gait_amplitude = 1.0;
    startTransition(walking, default_transition_s_);  // amplitude ramps in from the standing pose
  }
}

void LocomotionController::resetPhases(const std::array<double, kNumLegs>& phases) {
  for (int i = 0; i < kNumLegs; ++i) s_.cpg.phase[i] = wrapPhase(phases[i]);
}

double LocomotionController::periodS() const { return kTwoPi / s_.current.frequency; }

GaitBlend LocomotionController::blendAt(double weight) const {
  GaitBlend b;
  auto mix = [weight](double a, double c) { return a + weight * (c - a); };
  for (int i = 0; i < kNumLegs; ++i) b.alpha[i] = mix(s_.from.alpha[i], s_.to.alpha[i]);
  for (int g = 0; g < kNumWalkingGaits; ++g) {
    b.forcing_weight[g] = mix(s_.from.forcing_weight[g], s_.to.forcing_weight[g]);
  }
  b.frequency = mix(s_.from.frequency, s_.to.frequency);
  b.gait_amplitude = mix(s_.from.gait_amplitude, s_.to.gait_amplitude);
  b.duty_factor = mix(s_.from.duty_factor, s_.to.duty_factor);
  return b;
}

void LocomotionController::startTransition(const GaitBlend& target, double duration_s) {
  s_.from = s_.current;  // a request mid-transition starts from where the blend is now
  s_.to = target;
  // A zero transition time would be a jump; the shortest blend is one tick.
  s_.duration_s = std::max(duration_s, dt_);
  s_.progress = 0.0;
}

bool LocomotionController::requestGait(Gait gait, double period_s, double transition_s) {
  if (!std::isfinite(period_s) || !std::isfinite(transition_s) || transition_s < 0) return false;
  if (period_s != 0.0 && (period_s < minPeriodS() || period_s > kMaxPeriodS)) return false;
  if (gait != Gait::Tripod && gait != Gait::Ripple && gait != Gait::Wave && gait != Gait::Stand) return false;
  if (gait != Gait::Stand && !trained_[static_cast<int>(gait)]) return false;
  GaitBlend target = s_.to;
  if (period_s != 0.0) target.frequency = kTwoPi / period_s;
  if (gait == Gait::Stand) {
    target.gait_amplitude = 0.0;
  } else {
    s_.walking_gait = gait;
    setWalkingShape(gait, target);
    target.gait_amplitude = 1.0;
  }
  s_.gait = gait;
  startTransition(target, transition_s > 0 ? transition_s : default_transition_s_);
  return true;
}

void LocomotionController::setWalkingShape(Gait gait, GaitBlend& target) const {
  const Gait shape = s_.failed_leg >= 0 ? Gait::Wave : gait;
  target.alpha = s_.failed_leg >= 0 ? fiveLegPhaseOffsets(s_.failed_leg) : gaitPhaseOffsets(gait);
  target.forcing_weight = oneHot(shape);
  target.duty_factor = duty_factor_[static_cast<int>(shape)];
}

bool LocomotionController::setLegFailure(int leg, LegFailure failure) {
  if (leg < 0 || leg >= kNumLegs) return false;
  if (failure == LegFailure::None) {
    if (s_.failed_leg != leg) return true;
    s_.failed_leg = -1;
    // Back to the commanded state: the heading hold was the five legs' (docs/leg-failure.md).
    if (s_.steering_held_for_failure) stopSteering();
  } else {
    if (s_.failed_leg >= 0 && s_.failed_leg != leg) return false;
    if (!trained_[static_cast<int>(Gait::Wave)]) return false;
    if (s_.failed_leg == leg && s_.leg_failure == failure) return true;  // a repeat (the node hears its own)
    s_.failed_leg = leg;
    if (s_.steering.mode == SteeringMode::Off) s_.steering_held_for_failure = commandTurnRate(0.0, s_.steering);
  }
  s_.leg_failure = failure;
  GaitBlend target = s_.to;
  setWalkingShape(s_.walking_gait, target);
  startTransition(target, default_transition_s_);
  return true;
}

void LocomotionController::setStrideScale(double scale) {
  if (!std::isfinite(scale)) return;
  s_.stride_scale_target = std::clamp(scale, -kMaxStrideScale, kMaxStrideScale);
}

std::array<double, 2> LocomotionController::blendedForcing(double phase, WalkDirection direction) const {
  const double cos_phase = std::cos(phase), sin_phase = std::sin(phase);
  std::array<double, 2> forcing{};
  for (int g = 0; g < kNumWalkingGaits; ++g) {
    const double w = s_.current.forcing_weight[g];
    if (w == 0.0) continue;
    const int set = g + kNumWalkingGaits * static_cast<int>(direction);
    std::array<double, 2> f{};
    if (shared_premise_[set]) {
      Elanfis::predictSharedPremise(static_cast<const Elanfis&>(dmps_[2 * set + kHip].forcingTerm()),
                                    static_cast<const Elanfis&>(dmps_[2 * set + kKnee].forcingTerm()), cos_phase,
                                    sin_phase, f[kHip], f[kKnee]);
    } else {
      for (int joint : {kHip, kKnee}) f[joint] = dmps_[2 * set + joint].forcingOnCircle(cos_phase, sin_phase);
    }
    forcing[kHip] += w * f[kHip];
    forcing[kKnee] += w * f[kKnee];
  }
  return forcing;
}

void LocomotionController::step(JointTargets& out, CpgOutput& cpg) {
  if (s_.progress < 1.0) {
    s_.progress = std::min(1.0, s_.progress + dt_ / s_.duration_s);
    s_.current = s_.progress >= 1.0 ? s_.to : blendAt(smoothstep(s_.progress));
  }
  const double max_scale_change = default_transition_s_ > 0 ? dt_ / default_transition_s_ : kMaxStrideScale;
  s_.stride_scale += std::clamp(s_.stride_scale_target - s_.stride_scale, -max_scale_change, max_scale_change);

  const double tau = 1.0 / s_.current.frequency;
  // Each leg's stride scale: the commanded s, and with skid-steering
  // (steering.hpp) the right legs' s + d - e and the left legs' s - d - e.
  // The shift e slows both sides just enough that the outer one never walks
  // a longer stride than max(1, |s|): the trained stride or the commanded
  // one (at 1.5 the shipped tripod's hips would pass their limit).
  // The sign of s picks the DMPs: the forward ones, or for s < 0 the backward
  // ones (the mirrored foot path, gait_demo.hpp WalkDirection). A leg's scale
  // goes, with its sign relative to that direction, to the hip (the stride: a
  // side steered past 0 walks its set's path with the hip reversed) and, by
  // its size, to the knee (the lift). Unsteered, Eq 3.3 is linear in f, so
  // the forcing |s| f_forward or |s| f_backward passes through the standing
  // pose (f = 0) as s passes 0: the sets hand over with no target jump.
  // Steered (d != 0) at the crossing the forcing changes sets in one tick;
  // the DMP's state, and so the target, stays continuous (steering_test.cpp).
  // Every s >= 0 is the forward DMPs exactly as before the backward ones,
  // turning on the spot included.
  stepSteering(steering_, dt_, s_.sensed.valid, s_.sensed.body_quat, s_.steering);
  const double d = s_.steering.differential;
  const double s = s_.stride_scale;
  const double e = std::copysign(std::max(0.0, std::fabs(s) + std::fabs(d) - std::max(1.0, std::fabs(s))), s);
  const WalkDirection direction = s < 0.0 ? WalkDirection::Backward : WalkDirection::Forward;
  const double hip_sign = direction == WalkDirection::Backward ? -1.0 : 1.0;
  LegArray hip_amplitude{}, knee_amplitude{};
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double leg_scale = d == 0.0 ? s : s + (isLeftLeg(leg) ? -d : d) - e;
    hip_amplitude[leg] = hip_sign * leg_scale * s_.current.gait_amplitude;
    knee_amplitude[leg] = std::fabs(leg_scale) * s_.current.gait_amplitude;
  }
  // The DMPs sample the forcing term along the CPG's phase through the tick:
  // from its phase at the tick's start (before any reset below, which the next
  // tick starts from), at the rate of its explicit Euler step.
  const LegArray start_phase = s_.cpg.phase;
  // Sensory feedback (sensory_feedback.hpp): a phase reset moves the phases
  // now, a load term adds to Eq 4.10's rate.
  if (feedback_.apply(s_.sensed, s_.current.duty_factor, s_.current.gait_amplitude, s_.feedback, s_.cpg,
                      s_.feedback_rate)) {
    stepCpg(cpg_params_, s_.current.alpha, tau, dt_, s_.cpg, s_.phase_rate, s_.feedback_rate);
  } else {
    stepCpg(cpg_params_, s_.current.alpha, tau, dt_, s_.cpg, s_.phase_rate);
  }
  // Sub-steps keep every DMP step within the trained one (Eq 3.3-3.6; rhythmic_dmp.hpp).
  const int substeps = substepsPerTick(dt_, tau, trained_step_);
  const double dt_sub = dt_ / substeps;
  // Each leg's DMPs step on their own, so sub-step by sub-step over the legs
  // is the same arithmetic as leg by leg; it lets legs on the same phase (a
  // tripod's three legs in steady walking) share one evaluation of the forcing
  // terms, which depend on the phase alone within a tick.
  LegArray phase{};
  std::array<std::array<double, 2>, kNumLegs> forcing{};
  for (int s = 0; s < substeps; ++s) {
    for (int leg = 0; leg < kNumLegs; ++leg) {
      // One oscillator per leg, shared by its hip and knee DMPs (section 3.3).
      phase[leg] = s == 0 ? start_phase[leg] : start_phase[leg] + s * dt_sub * s_.phase_rate[leg];
      int same = 0;
      while (same < leg && !sameBits(phase[same], phase[leg])) ++same;
      forcing[leg] = same < leg ? forcing[same] : blendedForcing(phase[leg], direction);
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      for (int joint : {kHip, kKnee}) {
        const double a = joint == kHip ? hip_amplitude[leg] : knee_amplitude[leg];
        stepTransformationSystem(gains_, tau, goal_[joint], a * forcing[leg][joint], dt_sub, s_.dmp[2 * leg + joint]);
      }
    }
  }
  s_.time += dt_;

  for (int j = 0; j < kNumJoints; ++j) {
    const int joint = j % 2;
    const double y = s_.dmp[j].y;
    const double clamped = std::clamp(y, min_[joint], max_[joint]);
    out.q[j] = clamped;
    out.qd[j] = clamped == y ? dmpVelocity(s_.dmp[j], tau) : 0.0;
  }
  if (feedback_.law() == FeedbackLaw::Surface) offsetSwings(knee_amplitude, direction, out);
  cpg.phase = s_.cpg.phase;
  cpg.alpha = s_.current.alpha;
  cpg.omega = s_.phase_rate;
  cpg.gait = s_.gait;
  cpg.duty_factor = s_.current.duty_factor;
}

void LocomotionController::offsetSwings(const LegArray& lift_amplitude, WalkDirection direction, JointTargets& out) {
  // The plan the path was trained to land on, and its surface offset d, blended as the forcing terms are.
  double plan_z = 0.0, cap = 0.0;
  for (int g = 0; g < kNumWalkingGaits; ++g) {
    const int set = g + kNumWalkingGaits * static_cast<int>(direction);
    plan_z += s_.current.forcing_weight[g] * touchdown_z_m_[set];
    cap += s_.current.forcing_weight[g] * surface_offset_m_[set];
  }
  const double beta = s_.current.duty_factor;
  const double release_rad = surface_release_stance_fraction_ * kTwoPi * beta;
  const double press_speed = feedback_.stancePressSpeed(beta);
  const double mean_stance_load = feedback_.meanStanceLoad(beta);
  const double press_below = feedback_.params().surface_press_below_load_fraction;
  FeedbackMemory& memory = s_.feedback;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double phase = s_.cpg.phase[leg];
    const double w = surfaceOffsetWeight(phase, beta, release_rad);
    double dz = 0.0, dz_rate = 0.0;
    if (w == 0.0) {
      // Latched here, after the landing, so that a touchdown's measurement
      // reaches the target only through the next swing's ease-in. The
      // correction is at most the plan's own d: larger ones (the wave's, up to
      // 10 mm at the fore feet) made the sweep's wave bounce more
      // (docs/motion.md "The surface law").
      memory.swing_offset_m[leg] =
          memory.have_surface[leg] ? std::clamp(memory.surface_z_m[leg] - plan_z, -cap, cap) : 0.0;
      if (!surfaceMeasurable(phase, beta)) memory.surface_measured[leg] = false;  // the step is over
    } else {
      // A leg that does not lift (stride scale 0, or standing) lands nowhere new.
      const double offset = std::min(1.0, lift_amplitude[leg]) * memory.swing_offset_m[leg];
      dz = w * offset;
      dz_rate = surfaceOffsetWeightSlope(phase, beta, release_rad) * s_.phase_rate[leg] * offset;
    }
    const bool in_window = stancePressWindow(phase, beta, surface_release_stance_fraction_);
    if (!in_window && !surfaceMeasurable(phase, beta)) memory.press_armed[leg] = false;
    if (press_speed > 0.0) {
      const bool pressing = memory.press_armed[leg] && in_window && s_.sensed.valid && lift_amplitude[leg] >= 1.0;
      const double press = stancePressStep(memory.stance_press_m[leg], s_.sensed.normal_force_n[leg] / mean_stance_load,
                                           pressing, press_below, press_speed, cap, dt_);
      // Its rate stays out of qd: it changes sign with the load, and fed
      // forward to the PD it jerked the leg (wave random 48 -> 40 of 60).
      memory.stance_press_m[leg] = press;
      dz += press;
    }
    if (dz == 0.0 && dz_rate == 0.0) continue;
    const int hip = hipIndex(leg), knee = kneeIndex(leg);
    const LegJacobian J = legJacobian(leg_, {out.q[hip], out.q[knee]});
    const double det = J.dx_dhip * J.dz_dknee - J.dx_dknee * J.dz_dhip;
    if (std::abs(det) < 1e-6) continue;  // a straight leg cannot move its foot vertically
    // (dhip, dknee) = J^-1 (0, dz): the foot moves up by dz and not along x.
    const auto move = [&](int j, int joint, double per_m) {
      const double y = out.q[j] + per_m * dz;
      out.q[j] = std::clamp(y, min_[joint], max_[joint]);
      out.qd[j] = out.q[j] == y ? out.qd[j] + per_m * dz_rate : 0.0;
    };
    move(hip, kHip, -J.dx_dknee / det);
    move(knee, kKnee, J.dx_dhip / det);
  }
}

}  // namespace hexapod::motion
