// The gait library: the trained hip and knee DMPs of tripod, ripple and wave.
// All six legs follow the same foot path relative to their hips, so one hip DMP
// and one knee DMP per gait serve every leg; the legs differ only in phase.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hexapod/config.hpp"
#include "hexapod/motion/elanfis.hpp"
#include "hexapod/motion/rhythmic_dmp.hpp"

namespace hexapod::motion {

constexpr int kHip = 0, kKnee = 1;
const char* jointName(int joint);  // "hip" or "knee"

// tau such that tau phidot = 1 (Eq 3.5) gives the period: tau = period / (2 pi).
inline double tauForPeriod(double period_s) { return period_s / kTwoPi; }

// A learned refinement of one gait's demonstration (tools/hexapod learn,
// docs/learning.md): values of the foot path's shape fields that replace the
// config's for this gait's training only, as (config path, value) pairs:
//   gait.swing_height_b_m, gait.stance_depth_b2_m, and gait.foot_path.
//   surface_offset_fraction, lift_ramp_cycle_fraction, lift_shape_b,
//   touchdown_ramp_cycle_fraction, landing_speed_m_per_s,
//   full_lift_swing_fraction, early_stance_dip_m (this gait's),
//   early_stance_dip_cycle_fraction.
// Stride, period and duty factor are not among them: they set the gait's
// speed and timing, which a refinement keeps. Each value is checked against
// the range the config loader accepts (config.cpp).
struct FootPathRefinement {
  std::vector<std::pair<std::string, double>> fields;
  bool empty() const { return fields.empty(); }
  // The config with this gait's fields replaced; throws std::invalid_argument
  // naming the field for one that is not refinable or out of its range.
  Config applied(const Config& config, Gait gait) const;
};
using GaitRefinements = std::array<FootPathRefinement, kNumWalkingGaits>;  // by Gait

// Training samples of one joint's forcing term (Eq 3.6). The demonstration is
// sampled at the control rate at kTrainingOffsetsTicks sub-tick phase shifts,
// so that the fit is pinned between the control-rate samples too (the CPG's
// phases do not fall on the demonstration's sample phases); the validation
// shifts lie in between and pick the best of the ELANFIS draws.
struct ForcingTrainingData {
  double tau = 0, goal = 0, dt = 0;
  Eigen::VectorXd phase, target;
  Eigen::VectorXd validation_phase, validation_target;
};
ForcingTrainingData forcingTrainingData(const Config& config, Gait gait, int joint,
                                        WalkDirection direction = WalkDirection::Forward);

// The demonstrated joint angle at any phase, by inverse kinematics.
double demonstratedJointAngle(const Config& config, Gait gait, int joint, double phase,
                              WalkDirection direction = WalkDirection::Forward);

// Seed of the ELANFIS draws for one gait and direction. Draws use seed,
// seed + 1, ... (elanfis.draws <= 1000): forward gaits start 1000 apart,
// the backward sets 3000 after their forward gait's.
std::uint32_t elanfisSeed(const Config& config, Gait gait, WalkDirection direction = WalkDirection::Forward);

// One gait's DMPs: hip and knee walking forward (the thesis's demonstration),
// and hip and knee walking backward (the mirrored demonstration, gait_demo.hpp
// WalkDirection), which a negative stride scale walks (locomotion_controller.hpp).
struct GaitDmps {
  Gait gait;
  double duty_factor;
  RhythmicDmp hip, knee;
  RhythmicDmp backward_hip, backward_knee;
  const RhythmicDmp& joint(int j, WalkDirection direction = WalkDirection::Forward) const {
    if (direction == WalkDirection::Backward) return j == kHip ? backward_hip : backward_knee;
    return j == kHip ? hip : knee;
  }
};

// One gait's hip and knee DMPs in one direction. Their ELANFIS forcing terms
// share one premise (Elanfis::fitShared): the two joints share the leg's
// oscillator (section 3.3), and the controller then evaluates the firing
// strengths once per leg. With a refinement, the demonstration is the refined
// config's (FootPathRefinement::applied); everything else is the config's.
std::pair<RhythmicDmp, RhythmicDmp> trainJointDmps(const Config& config, Gait gait, WalkDirection direction,
                                                   std::vector<ElanfisFitReport>* reports = nullptr,
                                                   const FootPathRefinement& refinement = {});
// Both directions; `reports` gets the forward fit's, then the backward one's.
GaitDmps trainGaitDmps(const Config& config, Gait gait, std::vector<ElanfisFitReport>* reports = nullptr,
                       const FootPathRefinement& refinement = {});

struct FitSummary {
  Gait gait;
  int joint;
  double forcing_validation_rms;  // forcing-term units (rad, scaled by tau^2 / s^2)
  double reproduction_rms_rad;    // integrated DMP vs the demonstration, after 2 periods
  double reproduction_max_rad;
  WalkDirection direction = WalkDirection::Forward;
};

// Which walking gaits to train, indexed by Gait (tripod, ripple, wave).
using GaitSelection = std::array<bool, kNumWalkingGaits>;
inline constexpr GaitSelection kEveryWalkingGait{true, true, true};

class GaitLibrary {
 public:
  // 4: gait.foot_path.ramp_floor_period_s is recorded. 3: each gait holds
  // its backward DMPs too (joint hip_backward and knee_backward after hip and
  // knee), and the gait.foot_path.backward fields are recorded. 2: the file
  // records every config value the training read (by config path) and load()
  // checks them all; 1 recorded only some.
  // load() reads 4; 3 and 2, trained before the ramp floor, only against a
  // config whose floor leaves the ramps as they were (at or below
  // gait.period_s), and 2 by training the backward DMPs from the recorded
  // inputs and refinements (in full in a version 2 file) and the config's
  // gait.foot_path.backward: the ones a retrain would give. It refuses 1.
  static constexpr int kFormatVersion = 4;
  static constexpr int kOldestReadableVersion = 2;

  // Trains all three walking gaits (ELANFIS forcing terms) from the config,
  // each gait's demonstration refined by its FootPathRefinement (none by
  // default). The file records the config's inputs as always, and after them
  // the refinements as `refine <gait> <field> <value>` lines; load() checks
  // the first against the config and reads the second back.
  // `gaits` trains only some: a run that knows every gait it will walk (an
  // in-process rollout with its schedule) skips the others' training, about a
  // third of the start-up each. Each gait trains alone, so a gait's DMPs are
  // the same bits in any selection. Such a library is not saved (a file holds
  // every gait), and dmps() of a gait it lacks throws.
  static GaitLibrary train(const Config& config, const GaitRefinements& refinements = {},
                           const GaitSelection& gaits = kEveryWalkingGait);
  // Reads a file written by save(). Throws std::runtime_error naming the file,
  // line and field on a malformed file, on another format version (an older
  // file does not record every input: retrain), or on one trained for another
  // config: every config value the training reads is recorded (the foot
  // path's and the fit's fields, and the ground stiffness, masses, gravity,
  // geometry, duty factors, DMP gains and ELANFIS draw they derive from or
  // feed), and the first that differs is named by its config path:
  //   "lib.txt: line 14: ground.ky_n_per_m: library 3910, config 1955 (cfg.yaml); retrain with ..."
  static GaitLibrary load(const std::string& path, const Config& config);
  void save(const std::string& path) const;   // throws std::logic_error unless it has every gait
  void write(std::ostream& out) const;        // likewise

  bool has(Gait gait) const;              // trained for this walking gait (false for Stand)
  const GaitDmps& dmps(Gait gait) const;  // tripod, ripple or wave; throws unless has(gait)
  const GaitRefinements& refinements() const { return refinements_; }

  // Integrated reproduction error of every gait and joint against the config's
  // demonstrations (6 periods from an off-sample phase, first 2 skipped).
  std::vector<FitSummary> evaluate(const Config& config) const;

 private:
  void requireEveryGait(const char* caller) const;
  explicit GaitLibrary(std::vector<std::optional<GaitDmps>> gaits) : gaits_(std::move(gaits)) {}
  std::vector<std::optional<GaitDmps>> gaits_;  // indexed by Gait; empty where not trained
  Config config_;                // what it was trained for (saved with it)
  GaitRefinements refinements_;  // what refined its demonstrations (saved with it)
};

}  // namespace hexapod::motion
