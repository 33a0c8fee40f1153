// The gait library: the trained hip and knee DMPs of tripod, ripple and wave.
// All six legs follow the same foot path relative to their hips, so one hip DMP
// and one knee DMP per gait serve every leg; the legs differ only in phase.
#pragma once

#include <string>
#include <vector>

#include "hexapod/config.hpp"
#include "hexapod/motion/elanfis.hpp"
#include "hexapod/motion/rhythmic_dmp.hpp"

namespace hexapod::motion {

constexpr int kHip = 0, kKnee = 1;
const char* jointName(int joint);  // "hip" or "knee"

// tau such that tau phidot = 1 (Eq 3.5) gives the period: tau = period / (2 pi).
inline double tauForPeriod(double period_s) { return period_s / kTwoPi; }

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
ForcingTrainingData forcingTrainingData(const Config& config, Gait gait, int joint);

// The demonstrated joint angle at any phase, by inverse kinematics.
double demonstratedJointAngle(const Config& config, Gait gait, int joint, double phase);

// Seed of the ELANFIS draws for one gait.
std::uint32_t elanfisSeed(const Config& config, Gait gait);

struct GaitDmps {
  Gait gait;
  double duty_factor;
  RhythmicDmp hip, knee;
  const RhythmicDmp& joint(int j) const { return j == kHip ? hip : knee; }
};

// One gait's hip and knee DMPs. Their ELANFIS forcing terms share one premise
// (Elanfis::fitShared): the two joints share the leg's oscillator (section
// 3.3), and the controller then evaluates the firing strengths once per leg.
GaitDmps trainGaitDmps(const Config& config, Gait gait, std::vector<ElanfisFitReport>* reports = nullptr);

struct FitSummary {
  Gait gait;
  int joint;
  double forcing_validation_rms;  // forcing-term units (rad, scaled by tau^2 / s^2)
  double reproduction_rms_rad;    // integrated DMP vs the demonstration, after 2 periods
  double reproduction_max_rad;
};

class GaitLibrary {
 public:
  // 2: the file records every config value the training read (by config
  // path) and load() checks them all; 1 recorded only some.
  static constexpr int kFormatVersion = 2;

  // Trains all three walking gaits (ELANFIS forcing terms) from the config.
  static GaitLibrary train(const Config& config);
  // Reads a file written by save(). Throws std::runtime_error naming the file,
  // line and field on a malformed file, on another format version (an older
  // file does not record every input: retrain), or on one trained for another
  // config: every config value the training reads is recorded (the foot
  // path's and the fit's fields, and the ground stiffness, masses, gravity,
  // geometry, duty factors, DMP gains and ELANFIS draw they derive from or
  // feed), and the first that differs is named by its config path:
  //   "lib.txt: line 14: ground.ky_n_per_m: library 3910, config 1955 (cfg.yaml); retrain with ..."
  static GaitLibrary load(const std::string& path, const Config& config);
  void save(const std::string& path) const;
  void write(std::ostream& out) const;

  const GaitDmps& dmps(Gait gait) const;  // tripod, ripple or wave

  // Integrated reproduction error of every gait and joint against the config's
  // demonstrations (6 periods from an off-sample phase, first 2 skipped).
  std::vector<FitSummary> evaluate(const Config& config) const;

 private:
  explicit GaitLibrary(std::vector<GaitDmps> gaits) : gaits_(std::move(gaits)) {}
  std::vector<GaitDmps> gaits_;  // indexed by Gait
  Config config_;                // what it was trained for (saved with it)
};

}  // namespace hexapod::motion
