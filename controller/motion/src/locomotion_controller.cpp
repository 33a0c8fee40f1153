#include "hexapod/motion/locomotion_controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "hexapod/kinematics.hpp"
#include "hexapod/motion/elanfis.hpp"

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
                (config.robot.body.mass_kg + kNumLegs * (config.robot.thigh.mass_kg + config.robot.shank.mass_kg)) *
                    config.simulator.gravity_m_per_s2) {
  cpg_params_.coupling_k = config.gait.coupling_k;
  const LegAngles stand = standingPose(config.robot);
  goal_ = {stand.hip, stand.knee};
  min_ = {config.robot.hip_min_rad, config.robot.knee_min_rad};
  max_ = {config.robot.hip_max_rad, config.robot.knee_max_rad};
  for (Gait g : {Gait::Tripod, Gait::Ripple, Gait::Wave}) {
    for (int joint : {kHip, kKnee}) dmps_.push_back(library.dmps(g).joint(joint));
    const auto* hip = dynamic_cast<const Elanfis*>(&library.dmps(g).hip.forcingTerm());
    const auto* knee = dynamic_cast<const Elanfis*>(&library.dmps(g).knee.forcingTerm());
    shared_premise_[static_cast<int>(g)] = hip && knee && hip->sharesPremiseWith(*knee);
  }
  // Every gait's DMPs were trained at gait.period_s (GaitLibrary checks tau_s).
  trained_step_ = trainedStep(gains_, dmps_.front().tauDemo(), dt_);
  if (default_period_s_ < minPeriodS() || default_period_s_ > kMaxPeriodS) {
    throw std::invalid_argument(config.source + ": gait.period_s is outside the controller's range");
  }
  reset();
}

void LocomotionController::reset() {
  walking_gait_ = initial_gait_ == Gait::Stand ? Gait::Tripod : initial_gait_;
  gait_ = initial_gait_;
  Blend start;
  start.alpha = gaitPhaseOffsets(walking_gait_);
  start.forcing_weight = oneHot(walking_gait_);
  start.frequency = kTwoPi / default_period_s_;
  start.gait_amplitude = 0.0;
  start.duty_factor = duty_factor_[static_cast<int>(walking_gait_)];
  from_ = current_ = to_ = start;
  cpg_.phase = equilibriumPhases(start.alpha);
  phase_rate_.fill(start.frequency);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    dmp_[hipIndex(leg)] = {goal_[kHip], 0.0};
    dmp_[kneeIndex(leg)] = {goal_[kKnee], 0.0};
  }
  stride_scale_ = stride_scale_target_ = 1.0;
  time_ = 0;
  progress_ = 1.0;
  feedback_.reset();
  sensed_ = SensedState{};
  if (initial_gait_ != Gait::Stand) {
    Blend walking = start;
    walking.gait_amplitude = 1.0;
    startTransition(walking, default_transition_s_);  // amplitude ramps in from the standing pose
  }
}

void LocomotionController::resetPhases(const std::array<double, kNumLegs>& phases) {
  for (int i = 0; i < kNumLegs; ++i) cpg_.phase[i] = wrapPhase(phases[i]);
}

double LocomotionController::periodS() const { return kTwoPi / current_.frequency; }

LocomotionController::Blend LocomotionController::blendAt(double weight) const {
  Blend b;
  auto mix = [weight](double a, double c) { return a + weight * (c - a); };
  for (int i = 0; i < kNumLegs; ++i) b.alpha[i] = mix(from_.alpha[i], to_.alpha[i]);
  for (int g = 0; g < kNumWalkingGaits; ++g) b.forcing_weight[g] = mix(from_.forcing_weight[g], to_.forcing_weight[g]);
  b.frequency = mix(from_.frequency, to_.frequency);
  b.gait_amplitude = mix(from_.gait_amplitude, to_.gait_amplitude);
  b.duty_factor = mix(from_.duty_factor, to_.duty_factor);
  return b;
}

void LocomotionController::startTransition(const Blend& target, double duration_s) {
  from_ = current_;  // a request mid-transition starts from where the blend is now
  to_ = target;
  // A zero transition time would be a jump; the shortest blend is one tick.
  duration_s_ = std::max(duration_s, dt_);
  progress_ = 0.0;
}

bool LocomotionController::requestGait(Gait gait, double period_s, double transition_s) {
  if (!std::isfinite(period_s) || !std::isfinite(transition_s) || transition_s < 0) return false;
  if (period_s != 0.0 && (period_s < minPeriodS() || period_s > kMaxPeriodS)) return false;
  if (gait != Gait::Tripod && gait != Gait::Ripple && gait != Gait::Wave && gait != Gait::Stand) return false;
  Blend target = to_;
  if (period_s != 0.0) target.frequency = kTwoPi / period_s;
  if (gait == Gait::Stand) {
    target.gait_amplitude = 0.0;
  } else {
    walking_gait_ = gait;
    target.alpha = gaitPhaseOffsets(gait);
    target.forcing_weight = oneHot(gait);
    target.gait_amplitude = 1.0;
    target.duty_factor = duty_factor_[static_cast<int>(gait)];
  }
  gait_ = gait;
  startTransition(target, transition_s > 0 ? transition_s : default_transition_s_);
  return true;
}

void LocomotionController::setStrideScale(double scale) {
  if (!std::isfinite(scale)) return;
  stride_scale_target_ = std::clamp(scale, 0.0, kMaxStrideScale);
}

std::array<double, 2> LocomotionController::blendedForcing(double phase) const {
  const double cos_phase = std::cos(phase), sin_phase = std::sin(phase);
  std::array<double, 2> forcing{};
  for (int g = 0; g < kNumWalkingGaits; ++g) {
    const double w = current_.forcing_weight[g];
    if (w == 0.0) continue;
    std::array<double, 2> f{};
    if (shared_premise_[g]) {
      Elanfis::predictSharedPremise(static_cast<const Elanfis&>(dmps_[2 * g + kHip].forcingTerm()),
                                    static_cast<const Elanfis&>(dmps_[2 * g + kKnee].forcingTerm()), cos_phase,
                                    sin_phase, f[kHip], f[kKnee]);
    } else {
      for (int joint : {kHip, kKnee}) f[joint] = dmps_[2 * g + joint].forcingOnCircle(cos_phase, sin_phase);
    }
    forcing[kHip] += w * f[kHip];
    forcing[kKnee] += w * f[kKnee];
  }
  return forcing;
}

void LocomotionController::step(JointTargets& out, CpgOutput& cpg) {
  if (progress_ < 1.0) {
    progress_ = std::min(1.0, progress_ + dt_ / duration_s_);
    current_ = progress_ >= 1.0 ? to_ : blendAt(smoothstep(progress_));
  }
  const double max_scale_change = default_transition_s_ > 0 ? dt_ / default_transition_s_ : kMaxStrideScale;
  stride_scale_ += std::clamp(stride_scale_target_ - stride_scale_, -max_scale_change, max_scale_change);

  const double tau = 1.0 / current_.frequency;
  const double amplitude = stride_scale_ * current_.gait_amplitude;
  // The DMPs sample the forcing term along the CPG's phase through the tick:
  // from its phase at the tick's start (before any reset below, which the next
  // tick starts from), at the rate of its explicit Euler step.
  const LegArray start_phase = cpg_.phase;
  // Sensory feedback (sensory_feedback.hpp): a phase reset moves the phases
  // now, a load term adds to Eq 4.10's rate.
  if (feedback_.apply(sensed_, current_.duty_factor, current_.gait_amplitude, cpg_, feedback_rate_)) {
    stepCpg(cpg_params_, current_.alpha, tau, dt_, cpg_, phase_rate_, feedback_rate_);
  } else {
    stepCpg(cpg_params_, current_.alpha, tau, dt_, cpg_, phase_rate_);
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
      phase[leg] = s == 0 ? start_phase[leg] : start_phase[leg] + s * dt_sub * phase_rate_[leg];
      int same = 0;
      while (same < leg && !sameBits(phase[same], phase[leg])) ++same;
      forcing[leg] = same < leg ? forcing[same] : blendedForcing(phase[leg]);
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      for (int joint : {kHip, kKnee}) {
        stepTransformationSystem(gains_, tau, goal_[joint], amplitude * forcing[leg][joint], dt_sub,
                                 dmp_[2 * leg + joint]);
      }
    }
  }
  time_ += dt_;

  for (int j = 0; j < kNumJoints; ++j) {
    const int joint = j % 2;
    const double y = dmp_[j].y;
    const double clamped = std::clamp(y, min_[joint], max_[joint]);
    out.q[j] = clamped;
    out.qd[j] = clamped == y ? dmpVelocity(dmp_[j], tau) : 0.0;
  }
  cpg.phase = cpg_.phase;
  cpg.alpha = current_.alpha;
  cpg.omega = phase_rate_;
  cpg.gait = gait_;
  cpg.duty_factor = current_.duty_factor;
}

}  // namespace hexapod::motion
