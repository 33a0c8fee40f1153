// The controller step: one call advances the CPG (Eq 4.10) and the 12 joint
// DMPs (Eq 3.3-3.4) by one control tick and fills the joint targets. Gait
// changes, which the thesis left as future work (chapter 5), blend every gait
// quantity at once over a transition time with a smoothstep weight: the CPG
// offsets alpha, the forcing terms of the old and new gait (the DMP is linear
// in f, so the joints follow a blend of the two learned trajectories), the
// duty factor, the frequency 1/tau and the amplitude.
//
// All DMPs oscillate about the standing pose (their centre g), so amplitude 0
// is the standing pose: Stand ramps the amplitude to zero, and start-up from
// the standing pose ramps it in from zero.
#pragma once

#include <array>
#include <vector>

#include "hexapod/config.hpp"
#include "hexapod/motion/cpg.hpp"
#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/sensory_feedback.hpp"

namespace hexapod::motion {

struct JointTargets {
  std::array<double, kNumJoints> q{}, qd{};  // rad, rad/s
};

struct CpgOutput {
  std::array<double, kNumLegs> phase{}, alpha{}, omega{};  // rad in [0, 2 pi), rad, rad/s
  Gait gait = Gait::Stand;  // the gait requested last (the one being walked or approached)
  double duty_factor = 0;   // blended during a transition
};

class LocomotionController {
 public:
  // Accepted periods: at least kMinTicksPerCycle control ticks and at most
  // kMaxPeriodS. The DMPs no longer set the floor: sub-steps keep them stable
  // at any period (rhythmic_dmp.hpp). 30 ticks (0.3 s at 100 Hz) is what they
  // are tested down to (dmp_period_test.cpp); below it a tick's cost grows with
  // its sub-steps (about gait.period_s / period: 4 at 0.3 s for the shipped
  // 1 s) and the 100 Hz target stream resolves the foot path ever more
  // coarsely (a tenth of a cycle is 3 targets at 30 ticks).
  static constexpr int kMinTicksPerCycle = 30;
  static constexpr double kMaxPeriodS = 10.0;
  static constexpr double kMaxStrideScale = 1.5;

  // Copies the library's models and allocates everything the step needs.
  LocomotionController(const Config& config, const GaitLibrary& library);

  // Robot at the standing pose, CPG phases on the initial gait's limit cycle,
  // amplitude ramping in from zero over gait.transition_s (Stand as the initial
  // gait: stays at amplitude zero, with tripod's offsets).
  void reset();
  // For convergence tests: sets the CPG phases only (wrapped).
  void resetPhases(const std::array<double, kNumLegs>& phases);

  // Starts a smooth transition to `gait`. period_s 0 keeps the current period;
  // transition_s 0 uses gait.transition_s. Returns false and changes nothing
  // for a period outside [minPeriodS(), kMaxPeriodS] or a negative or
  // non-finite transition time. Gait::Stand ramps the amplitude to zero.
  bool requestGait(Gait gait, double period_s, double transition_s);
  // Amplitude modulation, clamped to [0, kMaxStrideScale]; slewed at
  // 1 / gait.transition_s per second so it never jumps.
  void setStrideScale(double scale);
  // The measured state the next step()'s feedback uses (controller.feedback,
  // sensory_feedback.hpp); open loop ignores it. Copies, allocates nothing.
  void setSensedState(const SensedState& sensed) { sensed_ = sensed; }

  // One tick of 1 / controller.rate_hz. Allocates nothing. Targets are clamped
  // into the joint limits (qd is 0 on a clamped joint).
  void step(JointTargets& out, CpgOutput& cpg);

  double time() const { return time_; }
  double dt() const { return dt_; }
  double minPeriodS() const { return kMinTicksPerCycle * dt_; }
  double periodS() const;        // current (blended) period
  bool inTransition() const { return progress_ < 1.0; }
  Gait gait() const { return gait_; }

 private:
  // Everything a gait change blends.
  struct Blend {
    LegArray alpha{};
    std::array<double, kNumWalkingGaits> forcing_weight{};
    double frequency = 0;       // 1/tau, rad/s
    double gait_amplitude = 0;  // 1 walking, 0 standing
    double duty_factor = 0;
  };
  Blend blendAt(double weight) const;
  // The current blend of the gaits' hip and knee forcing terms at a phase.
  std::array<double, 2> blendedForcing(double phase) const;
  void startTransition(const Blend& target, double duration_s);

  // Model: fixed at construction.
  double dt_;
  CpgParams cpg_params_;
  DmpGains gains_;
  std::array<double, 2> goal_{};  // hip, knee centre = standing pose
  std::array<double, 2> min_{}, max_{};
  double default_transition_s_;
  double default_period_s_;
  Gait initial_gait_;
  std::array<double, kNumWalkingGaits> duty_factor_{};
  std::vector<RhythmicDmp> dmps_;  // index 2 * gait + joint
  // The gait's hip and knee forcing terms are ELANFIS with one premise.
  std::array<bool, kNumWalkingGaits> shared_premise_{};
  double trained_step_ = 0;  // phase step the forcing terms were trained for (trainedStep)
  SensoryFeedback feedback_;

  // State.
  CpgState cpg_;
  LegArray phase_rate_{};
  std::array<DmpState, kNumJoints> dmp_{};
  Blend from_, to_, current_;
  double progress_ = 1.0, duration_s_ = 1.0;
  Gait gait_ = Gait::Stand;
  Gait walking_gait_ = Gait::Tripod;  // the last walking gait (Stand keeps its offsets)
  double stride_scale_ = 1.0, stride_scale_target_ = 1.0;
  double time_ = 0;
  SensedState sensed_;
  LegArray feedback_rate_{};
};

}  // namespace hexapod::motion
