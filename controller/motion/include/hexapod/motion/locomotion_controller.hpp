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
#include "hexapod/motion/steering.hpp"

namespace hexapod::motion {

struct JointTargets {
  std::array<double, kNumJoints> q{}, qd{};  // rad, rad/s
};

struct CpgOutput {
  std::array<double, kNumLegs> phase{}, alpha{}, omega{};  // rad in [0, 2 pi), rad, rad/s
  Gait gait = Gait::Stand;  // the gait requested last (the one being walked or approached)
  double duty_factor = 0;   // blended during a transition
};

// Everything a gait change blends.
struct GaitBlend {
  LegArray alpha{};
  std::array<double, kNumWalkingGaits> forcing_weight{};
  double frequency = 0;       // 1/tau, rad/s
  double gait_amplitude = 0;  // 1 walking, 0 standing
  double duty_factor = 0;
};

// The controller's state, as MuJoCo's mjData to its mjModel: everything that
// changes from tick to tick, and nothing else, so that a copy taken between
// two ticks and handed to restore() (on this controller or on another built
// from the same config and gait library) continues bit for bit as this one
// would have. Plain and copyable: no pointers, nothing allocated.
struct LocomotionState {
  CpgState cpg;
  LegArray phase_rate{};                   // the CPG's phidot at the last tick, rad/s
  std::array<DmpState, kNumJoints> dmp{};  // the 12 joints' transformation systems
  GaitBlend from, to, current;             // a transition's ends and where it is
  double progress = 1.0;                   // through the transition, 1 when none
  double duration_s = 1.0;                 // the transition's length
  Gait gait = Gait::Stand;                 // requested last
  Gait walking_gait = Gait::Tripod;        // the last walking gait (Stand keeps its offsets)
  double stride_scale = 1.0, stride_scale_target = 1.0;
  double time = 0;  // s, ticks * dt summed as step() sums them
  SensedState sensed;
  LegArray feedback_rate{};  // the feedback's rate at the last tick, rad/s
  FeedbackMemory feedback;
  SteeringState steering;  // steering.hpp: Off unless a turn rate or heading is commanded
  int failed_leg = -1;     // 0-based, walking the five-leg gait; -1: all six work
  LegFailure leg_failure = LegFailure::None;
  // The heading hold that a leg failure started, and nothing has commanded
  // the steering since: restoring the leg stops it.
  bool steering_held_for_failure = false;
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
  static constexpr double kMaxStrideScale = hexapod::kMaxStrideScale;

  // Copies the library's models and allocates everything the step needs.
  // The controller is the model (the config's gains, periods and limits, the
  // gaits' DMPs and forcing terms), fixed from here on, and a LocomotionState.
  // A library trained for some gaits only (GaitLibrary::train's selection)
  // must hold the config's initial walking gait (tripod for stand); the
  // others are refused by requestGait. Throws std::invalid_argument otherwise.
  LocomotionController(const Config& config, const GaitLibrary& library);

  // The state between two ticks (a checkpoint is a copy of it).
  const LocomotionState& state() const { return s_; }
  // Continues from `state`, taken from this controller or from one built from
  // the same config and gait library (a state from another model is not
  // detected). Copies, allocates nothing.
  void restore(const LocomotionState& state) { s_ = state; }

  // Robot at the standing pose, CPG phases on the initial gait's limit cycle,
  // amplitude ramping in from zero over gait.transition_s (Stand as the initial
  // gait: stays at amplitude zero, with tripod's offsets).
  void reset();
  // For convergence tests: sets the CPG phases only (wrapped).
  void resetPhases(const std::array<double, kNumLegs>& phases);

  // Starts a smooth transition to `gait`. period_s 0 keeps the current period;
  // transition_s 0 uses gait.transition_s. Returns false and changes nothing
  // for a period outside [minPeriodS(), kMaxPeriodS] or a negative or
  // non-finite transition time, or a gait the library was not trained for.
  // Gait::Stand ramps the amplitude to zero.
  bool requestGait(Gait gait, double period_s, double transition_s);
  // Amplitude modulation, clamped to [-kMaxStrideScale, kMaxStrideScale];
  // slewed at 1 / gait.transition_s per second so it never jumps. Its size
  // scales the hip's and the knee's forcing; a negative scale walks backwards
  // on the gait's backward DMPs (the mirrored foot path, gait_demo.hpp
  // WalkDirection). The forcing |s| f_forward or |s| f_backward passes from
  // one set to the other through the standing pose as the scale passes 0.
  void setStrideScale(double scale);
  // Skid-steering (steering.hpp, docs/steering.md): hold a turn rate, turn to
  // an absolute heading (world frame, at most controller.steering.
  // max_turn_rate_rad_s), or stop steering (equal strides again). Both read
  // the heading from the sensed body_quat. False, and nothing changed, for a
  // non-finite value.
  bool setTurnRate(double rate_rad_s) { return steeringCommanded(commandTurnRate(rate_rad_s, s_.steering)); }
  bool setHeading(double heading_rad) { return steeringCommanded(commandHeading(heading_rad, s_.steering)); }
  void stopSteering() {
    motion::stopSteering(s_.steering);
    s_.steering_held_for_failure = false;
  }
  const SteeringState& steering() const { return s_.steering; }
  // A leg out of service (issue 15, item 4; docs/leg-failure.md): `failure`
  // Limp or Locked blends, over gait.transition_s, to the five-leg gait of
  // fiveLegPhaseOffsets (the wave's forcing and duty factor, the current
  // period and amplitude) and, if nothing steers, holds the heading it has
  // then (a turn rate of 0), since five legs push unevenly; None on the failed
  // leg blends back to the commanded gait and stops that heading hold, unless
  // the steering was commanded meanwhile (then it stays as it is). A
  // gait requested meanwhile is the one returned to. False, and nothing
  // changed, for a leg outside 0-5, a second leg while one is out, or a
  // library without the wave; restoring a leg that works, or repeating the
  // failed leg's state, is a no-op (the node hears its own commands).
  bool setLegFailure(int leg, LegFailure failure);
  int failedLeg() const { return s_.failed_leg; }
  // The measured state the next step()'s feedback uses (controller.feedback,
  // sensory_feedback.hpp); open loop ignores it. Copies, allocates nothing.
  void setSensedState(const SensedState& sensed) { s_.sensed = sensed; }

  // One tick of 1 / controller.rate_hz. Allocates nothing. Targets are clamped
  // into the joint limits (qd is 0 on a clamped joint).
  void step(JointTargets& out, CpgOutput& cpg);

  double time() const { return s_.time; }
  double dt() const { return dt_; }
  double minPeriodS() const { return kMinTicksPerCycle * dt_; }
  double periodS() const;        // current (blended) period
  bool inTransition() const { return s_.progress < 1.0; }
  Gait gait() const { return s_.gait; }

 private:
  GaitBlend blendAt(double weight) const;
  // A steering command accepted: it is the user's now, not the failure's.
  bool steeringCommanded(bool accepted) {
    if (accepted) s_.steering_held_for_failure = false;
    return accepted;
  }
  // `target` with the offsets, forcing and duty factor of the walking gait
  // `gait`, or of the five-leg gait while a leg is out.
  void setWalkingShape(Gait gait, GaitBlend& target) const;
  // The current blend of the gaits' hip and knee forcing terms at a phase,
  // from the forward or the backward DMPs.
  std::array<double, 2> blendedForcing(double phase, WalkDirection direction) const;
  void startTransition(const GaitBlend& target, double duration_s);
  // The surface law's term on the targets (sensory_feedback.hpp): each leg's
  // foot moved vertically by its latched swing offset times w(psi).
  void offsetSwings(const LegArray& lift_amplitude, WalkDirection direction, JointTargets& out);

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
  // Index 2 * set + joint, set = gait + kNumWalkingGaits * direction (the
  // forward gaits first, then the backward ones).
  std::vector<RhythmicDmp> dmps_;
  std::array<bool, kNumWalkingGaits> trained_{};  // the library has the gait (requestGait accepts it)
  // The set's hip and knee forcing terms are ELANFIS with one premise.
  std::array<bool, kNumWalkingGaits * kNumWalkDirections> shared_premise_{};
  double trained_step_ = 0;  // phase step the forcing terms were trained for (trainedStep)
  SensoryFeedback feedback_;  // its law and gains; its memory is in s_.feedback
  LegGeometry leg_;
  // Each set's planned touchdown height in the hip frame, footPosition(path, 0).z
  // (the surface law's plan), indexed as shared_premise_.
  std::array<double, kNumWalkingGaits * kNumWalkDirections> touchdown_z_m_{};
  // Its lift surface d (liftSurfaceOffset), which also bounds the law's correction.
  std::array<double, kNumWalkingGaits * kNumWalkDirections> surface_offset_m_{};
  double surface_release_stance_fraction_ = 0;
  SteeringParams steering_;

  LocomotionState s_;
};

}  // namespace hexapod::motion
