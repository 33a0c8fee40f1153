// Sensory feedback into the CPG, beside the thesis's open loop (issue 14,
// docs/motion.md "Sensory feedback"). The thesis drives the legs open loop
// (Eq 4.10): the phases never hear of the ground. Two laws from the
// literature close the loop on the measured foot load and contact:
//
//   tegotae      Owaki, Kano, Nagasawa, Tero & Ishiguro 2013 (J R Soc
//                Interface 10: 20120669), a local load term on each oscillator:
//                  phidot_i = (Eq 4.10) + sigma n_i cos psi_i
//                Owaki's -sigma N_i cos(phi_i) has stance on (pi, 2 pi); here
//                phase 0 is touchdown and stance is [0, 2 pi beta), so with psi
//                the stance/swing phase of the foot path (psi in [0, pi) in
//                stance, [pi, 2 pi) in swing, gait_demo.hpp) Owaki's phase is
//                psi + pi and -cos(psi + pi) = cos psi: a loaded leg in late
//                swing (psi near 2 pi) is pushed on into stance, a loaded leg in
//                late stance (psi near pi) is held there until the others take
//                its load; at mid-stance the term is zero.
//   phase_reset  phase resetting at touchdown (Aoi & Tsuchiya 2005, Autonomous
//                Robots 19: 219-232; Aoi et al. 2010 Biol Cybern 102: 373-387):
//                at each contact rising edge the phase moves the fraction
//                phase_reset_gain of the way to 0, the touchdown phase of the
//                foot path, if it is within half a swing of it (a bounce in mid
//                stance is not a touchdown of the path and resets nothing).
//   surface      the swing lands on the ground the leg last touched, a term on
//                the DMPs' targets (the CPG runs open loop). At each touchdown
//                (a rising edge from mid-swing to mid-stance) the foot's
//                height in the hip frame, by forward kinematics of the measured
//                joint angles, is where this leg meets the ground; an estimate
//                per leg takes surface_gain of each measurement. The path was
//                planned to meet it at -h + d (gait_demo.hpp: the stance line
//                and the surface offset d, which assumes one ground, one mass
//                and a level body). The difference moves the foot target
//                vertically by w (estimate - plan), mapped to the joints by
//                the inverse of the leg's Jacobian at the target: w is 1 from
//                mid-swing through touchdown, eases to 0 over the first
//                surface_release_stance_fraction of the stance and back to 1
//                over the first half of the swing (quintic smoothstep, so
//                targets stay twice differentiable), and is 0 through the rest
//                of stance and at lift-off, which keep the trained path. The
//                correction is bounded by the plan's d. Only a step's first
//                touchdown is measured: a bounce is not a new ground. The
//                offset is latched while w is 0, so a new measurement never
//                moves a target at once. It is the
//                proprioceptive ground estimate legged robots take from their
//                feet's contact points, in its simplest form (one height per
//                leg, which also takes the body's steady pitch), not a law
//                copied from one paper.
//                Its stance press keeps a landed foot loaded: from the step's
//                measured touchdown to the last surface_release_stance_fraction
//                of the stance, a foot carrying n_i < n_min (the fraction
//                surface_press_below_load_fraction of the mean stance load) is
//                pressed down at v (n_min - n_i) / n_min, and rises back at v
//                once it carries n_min again or the window ends, within the
//                plan's d below the path. v = kappa m g / (6 beta B_y), kappa =
//                surface_press_speed_damper_loads: the speed at which the
//                ground's damper B_y (Table 2.2) would add kappa mean stance
//                loads. Faster, the press's own damper force makes the load it
//                reads swing (a press proportional to the deficit chattered at
//                8-39 touchdowns a cycle); slower, it cannot follow the other
//                legs' landings, which rock the body about a diagonal and
//                unload the foot (the wave's hind feet lost contact for 10-20
//                ms as the opposite fore foot landed). It is a coupling term on
//                the DMPs' outputs in the sense of Ijspeert, Nakanishi,
//                Hoffmann, Pastor & Schaal 2013 (Neural Computation 25:
//                328-373), section 5: a feedback added to the learned
//                attractor's output that leaves the attractor itself alone.
//
// n_i is the measured normal force over the mean stance load m g / (6 beta)
// (the load a stance foot carries when 6 beta feet share the weight), so
// sigma is in rad/s at the load the leg should carry, and the same sigma
// serves every gait, body mass and ground.
#pragma once

#include <array>

#include "hexapod/config.hpp"
#include "hexapod/kinematics.hpp"
#include "hexapod/motion/cpg.hpp"

namespace hexapod::motion {

// What the controller is told of the robot, decoded from HEXAPOD_STATE by the
// controller node (the motion library has no LCM in it).
struct SensedState {
  bool valid = false;                  // false until a state has arrived
  std::array<bool, kNumLegs> contact{};  // touchdown to lift-off (robot_state_t.contact)
  LegArray normal_force_n{};           // world z of robot_state_t.grf, N
  std::array<double, 4> body_quat{1.0, 0.0, 0.0, 0.0};  // w, x, y, z, body to world
  std::array<double, kNumJoints> q{};  // measured joint angles, rad (robot_state_t.q)
};

// What the controller senses of a state: robot_state_t as the controller
// node decodes it, or the simulator's SimState in an in-process rollout (the
// same field names and shapes; the motion library depends on neither).
template <typename State>
void senseState(const State& state, SensedState& sensed) {
  sensed.valid = true;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    sensed.contact[leg] = state.contact[leg];
    sensed.normal_force_n[leg] = state.grf[leg][2];
  }
  for (int k = 0; k < 4; ++k) sensed.body_quat[k] = state.body_quat[k];
  for (int j = 0; j < kNumJoints; ++j) sensed.q[j] = state.q[j];
}

// The foot path's stance/swing phase psi (gait_demo.hpp, docs/motion.md):
// stance phase [0, 2 pi beta) maps linearly to [0, pi), swing to [pi, 2 pi).
double stanceSwingPhase(double phase, double duty_factor);

// Owaki 2013's load term in this project's phase convention, rad/s.
double tegotaeRate(double sigma_rad_per_s, double normalised_load, double phase, double duty_factor);

// The phase after a touchdown with reset gain `gain` (1: to 0 exactly).
double resetPhaseAtTouchdown(double phase, double gain, double duty_factor);

// A contact rising edge at this phase is a touchdown of the path: within half
// a swing of phase 0 (a bounce in mid-stance is not).
bool nearTouchdown(double phase, double duty_factor);

// The surface law takes a contact rising edge for a touchdown from mid-swing
// to mid-stance (psi in [3 pi / 2, 2 pi) or [0, pi / 2)): wider than
// nearTouchdown, so that a foot whose offset made it land late still measures
// the ground it found (or its estimate could never recover).
bool surfaceMeasurable(double phase, double duty_factor);

// The surface law's weight w(psi) on a leg's swing offset (header), and its
// derivative in the leg's phase (per rad).
// release_rad: the phase after touchdown over which the offset eases off.
double surfaceOffsetWeight(double phase, double duty_factor, double release_rad);
double surfaceOffsetWeightSlope(double phase, double duty_factor, double release_rad);

// The stance press may act at this phase: in stance, before its last
// `release_stance_fraction` (the lift-off is the path's, as the landing is).
bool stancePressWindow(double phase, double duty_factor, double release_stance_fraction);

// The stance press after one tick of dt_s (header): pressed down, m <= 0, at
// most cap_m below the path. `pressing`: the foot is in its window and has
// touched down this step; otherwise the press rises back to 0.
double stancePressStep(double press_m, double normalised_load, bool pressing, double below_load_fraction,
                       double speed_m_per_s, double cap_m, double dt_s);

// The loads the laws see saturate here (impacts on the stiff ground spike well
// above the weight; the law is about who carries the body, not the impact).
constexpr double kMaxNormalisedLoad = 2.0;

// What the feedback remembers from tick to tick: the last contacts, whose
// rising edges phase_reset acts on (part of the controller's state, not its
// model: LocomotionState).
struct FeedbackMemory {
  std::array<bool, kNumLegs> last_contact{};
  bool have_last = false;
  // surface: each leg's estimate of its touchdown height in the hip frame (m,
  // z up), valid once it has touched down, and the swing offset in use
  // (latched while the weight is 0).
  LegArray surface_z_m{};
  std::array<bool, kNumLegs> have_surface{};
  // This step's first touchdown has been measured: a bounce after it is not a
  // new ground (cleared in late stance, past the window surfaceMeasurable gives).
  std::array<bool, kNumLegs> surface_measured{};
  LegArray swing_offset_m{};
  // The stance press in use (m, <= 0), and whether the step's touchdown has
  // armed it (cleared once the window ends).
  LegArray stance_press_m{};
  std::array<bool, kNumLegs> press_armed{};
};

class SensoryFeedback {
 public:
  // `leg` is for the surface law's forward kinematics.
  // `ground_damper_n_s_per_m` (B_y) sets the surface law's press speed (0: no press).
  SensoryFeedback(const FeedbackParams& params, double robot_weight_n, const LegGeometry& leg = {},
                  double ground_damper_n_s_per_m = 0.0);

  FeedbackLaw law() const { return params_.law; }
  const FeedbackParams& params() const { return params_; }
  // m g / (6 beta), N: what a stance foot carries when 6 beta feet share the weight.
  double meanStanceLoad(double duty_factor) const;
  // The stance press's speed v (header), m/s; 0 without a ground damper or kappa.
  double stancePressSpeed(double duty_factor) const;
  void reset();
  // Applies the law for one tick: phase_reset moves `state`'s phases now,
  // tegotae fills `extra_rate` (rad/s, added to Eq 4.10's phidot). `strength`
  // in [0, 1] scales both (the walking amplitude: no feedback while standing).
  // Open loop, or no valid state: returns false and touches nothing. The
  // surface law updates its estimates in the memory and returns false (it
  // leaves the CPG to Eq 4.10; LocomotionController::offsetSwings applies it
  // to the targets).
  bool apply(const SensedState& sensed, double duty_factor, double strength, CpgState& state,
             LegArray& extra_rate);
  // The same with the memory held by the caller (the controller keeps it in
  // its LocomotionState); this object is then the law and its gains alone.
  bool apply(const SensedState& sensed, double duty_factor, double strength, FeedbackMemory& memory,
             CpgState& state, LegArray& extra_rate) const;

 private:
  FeedbackParams params_;
  double weight_n_;
  LegGeometry leg_;
  double ground_damper_n_s_per_m_;
  FeedbackMemory memory_;
};

}  // namespace hexapod::motion
