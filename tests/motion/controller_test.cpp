// The controller step: CPG + 12 DMPs, gait transitions, modulation, limits.
#include "hexapod/motion/locomotion_controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

#include "hexapod/kinematics.hpp"
#include "hexapod/motion/gait_demo.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

Config configWithInitialGait(Gait gait) {
  Config c = defaultConfig();
  c.gait.initial_gait = gait;
  return c;
}

struct Recorder {
  std::vector<JointTargets> targets;
  std::vector<CpgOutput> cpg;
};

Recorder runFor(LocomotionController& controller, double seconds) {
  Recorder r;
  const long ticks = std::lround(seconds / controller.dt());
  JointTargets out;
  CpgOutput cpg;
  for (long k = 0; k < ticks; ++k) {
    controller.step(out, cpg);
    r.targets.push_back(out);
    r.cpg.push_back(cpg);
  }
  return r;
}

// Largest change of any joint target from one tick to the next; `previous`
// is the target before the first of `r`.
double maxStep(const Recorder& r, const JointTargets* previous = nullptr) {
  double worst = 0;
  for (std::size_t k = 0; k < r.targets.size(); ++k) {
    const JointTargets* before = k == 0 ? previous : &r.targets[k - 1];
    if (!before) continue;
    for (int j = 0; j < kNumJoints; ++j) worst = std::max(worst, std::abs(r.targets[k].q[j] - before->q[j]));
  }
  return worst;
}

// Stepping frequency of one joint target: upward crossings of its mean.
double steppingFrequencyHz(const Recorder& r, int joint, double dt) {
  double mean = 0;
  for (const auto& t : r.targets) mean += t.q[joint];
  mean /= r.targets.size();
  std::vector<double> crossings;
  for (std::size_t k = 1; k < r.targets.size(); ++k) {
    const double a = r.targets[k - 1].q[joint] - mean, b = r.targets[k].q[joint] - mean;
    if (a < 0 && b >= 0) crossings.push_back((k - 1 + a / (a - b)) * dt);
  }
  if (crossings.size() < 2) return 0;
  return (crossings.size() - 1) / (crossings.back() - crossings.front());
}

std::array<double, 2> standingAngles() {
  const LegAngles s = standingPose(defaultConfig().robot);
  return {s.hip, s.knee};
}

TEST(LocomotionController, ResetStartsAtTheStandingPoseOnTheInitialGaitsLags) {
  LocomotionController controller(defaultConfig(), defaultLibrary());
  JointTargets out;
  CpgOutput cpg;
  controller.step(out, cpg);
  const auto stand = standingAngles();
  for (int j = 0; j < kNumJoints; ++j) EXPECT_NEAR(out.q[j], stand[j % 2], 1e-3) << j;
  EXPECT_LT(maxLagError(cpg.phase, gaitPhaseOffsets(defaultConfig().gait.initial_gait)), 1e-9);
  EXPECT_EQ(cpg.gait, defaultConfig().gait.initial_gait);
  EXPECT_NEAR(controller.time(), controller.dt(), 1e-15);
}

TEST(LocomotionController, StartUpFromTheStandingPoseIsSmoothAndConvergesToTheDemonstration) {
  const Config& config = defaultConfig();
  for (Gait gait : kWalkingGaits) {
    LocomotionController controller(configWithInitialGait(gait), defaultLibrary());
    const Recorder start = runFor(controller, config.gait.transition_s + 2 * config.gait.period_s);
    const Recorder steady = runFor(controller, 3 * config.gait.period_s);
    // Bound: the start-up ramp never steps further per tick than walking itself does.
    JointTargets stand;
    for (int j = 0; j < kNumJoints; ++j) stand.q[j] = standingAngles()[j % 2];
    EXPECT_LE(maxStep(start, &stand), maxStep(steady) * 1.0001) << gaitName(gait);
    // Steady state: each leg follows its demonstration at its CPG phase.
    double sum_sq = 0;
    long n = 0;
    for (std::size_t k = 0; k < steady.targets.size(); ++k) {
      for (int leg = 0; leg < kNumLegs; ++leg) {
        for (int joint : {kHip, kKnee}) {
          const double e = steady.targets[k].q[2 * leg + joint] -
                           demonstratedJointAngle(config, gait, joint, steady.cpg[k].phase[leg]);
          sum_sq += e * e;
          ++n;
        }
      }
    }
    EXPECT_LT(std::sqrt(sum_sq / n), 0.2 * kDeg) << gaitName(gait);
  }
}

TEST(LocomotionController, GaitTransitionsReachTheNewLagsWithinTwoCyclesWithBoundedSteps) {
  const Config& config = defaultConfig();
  // Bound on the largest per-tick target step during a transition: 1.25 times
  // the larger of the two gaits' own steady-state largest step (measured: at
  // most 1.10 at the defaults). Moving alpha speeds a leg's phase up by
  // d alpha/dt, analytically up to 1.5 * (2 pi / 3) / transition_s rad/s with the
  // smoothstep, but the fastest-moving legs are not then at their steepest.
  constexpr double kStepBoundFactor = 1.25;
  for (Gait from : kWalkingGaits) {
    for (Gait to : kWalkingGaits) {
      if (from == to) continue;
      LocomotionController controller(configWithInitialGait(from), defaultLibrary());
      runFor(controller, config.gait.transition_s + 2.0);
      const Recorder before = runFor(controller, 2.0);
      ASSERT_TRUE(controller.requestGait(to, 0.0, 0.0));
      const Recorder during = runFor(controller, 2 * config.gait.period_s);
      const double lag_at_two_cycles = maxLagError(during.cpg.back().phase, gaitPhaseOffsets(to));
      const Recorder after = runFor(controller, 3.0);
      double worst_after = 0;
      for (const CpgOutput& c : after.cpg) worst_after = std::max(worst_after, maxLagError(c.phase, gaitPhaseOffsets(to)));
      const double step_bound = kStepBoundFactor * std::max(maxStep(before), maxStep(after));
      const double step_during = maxStep(during, &before.targets.back());
      std::cout << "[ " << gaitName(from) << " -> " << gaitName(to) << ": lag error after 2 cycles "
                << lag_at_two_cycles / kDeg << " deg; largest step " << step_during / kDeg << " deg/tick (walking "
                << maxStep(before) / kDeg << " -> " << maxStep(after) / kDeg << ") ]\n";
      EXPECT_LT(lag_at_two_cycles, 1.0 * kDeg) << gaitName(from) << " -> " << gaitName(to);
      EXPECT_LT(worst_after, 1.0 * kDeg);
      EXPECT_LE(step_during, step_bound) << gaitName(from) << " -> " << gaitName(to);
      EXPECT_EQ(during.cpg.back().gait, to);
      EXPECT_NEAR(after.cpg.back().duty_factor, config.gait.duty_factor[static_cast<int>(to)], 1e-12);
    }
  }
}

TEST(LocomotionController, StandRampsIntoTheStandingPoseAndWalksAgain) {
  const Config& config = defaultConfig();
  LocomotionController controller(configWithInitialGait(Gait::Wave), defaultLibrary());
  const Recorder walking = runFor(controller, config.gait.transition_s + 2.0);
  ASSERT_TRUE(controller.requestGait(Gait::Stand, 0.0, 0.0));
  const Recorder ramp = runFor(controller, config.gait.transition_s + 0.5);
  const auto stand = standingAngles();
  for (int j = 0; j < kNumJoints; ++j) EXPECT_NEAR(ramp.targets.back().q[j], stand[j % 2], 1e-4) << j;
  EXPECT_LE(maxStep(ramp, &walking.targets.back()), maxStep(walking) * 1.0001);
  EXPECT_EQ(ramp.cpg.back().gait, Gait::Stand);
  ASSERT_TRUE(controller.requestGait(Gait::Tripod, 0.0, 0.0));
  const Recorder again = runFor(controller, config.gait.transition_s + 2.0);
  EXPECT_LT(maxLagError(again.cpg.back().phase, gaitPhaseOffsets(Gait::Tripod)), 1.0 * kDeg);
  // Walking again: the hip swings through its stride, not around the pose.
  double lo = 1e9, hi = -1e9;
  for (std::size_t k = again.targets.size() - 100; k < again.targets.size(); ++k) {
    lo = std::min(lo, again.targets[k].q[0]);
    hi = std::max(hi, again.targets[k].q[0]);
  }
  EXPECT_GT(hi - lo, 0.2);
}

TEST(LocomotionController, DoublingTauHalvesTheSteppingFrequency) {
  const Config& config = defaultConfig();
  LocomotionController controller(configWithInitialGait(Gait::Ripple), defaultLibrary());
  runFor(controller, config.gait.transition_s + 2.0);
  const double f1 = steppingFrequencyHz(runFor(controller, 10 * config.gait.period_s), hipIndex(0), controller.dt());
  ASSERT_TRUE(controller.requestGait(Gait::Ripple, 2 * config.gait.period_s, 0.0));
  runFor(controller, config.gait.transition_s + 2.0);
  const double f2 = steppingFrequencyHz(runFor(controller, 20 * config.gait.period_s), hipIndex(0), controller.dt());
  std::cout << "[ stepping frequency " << f1 << " Hz at tau, " << f2 << " Hz at 2 tau ]\n";
  EXPECT_NEAR(f1, 1.0 / config.gait.period_s, 0.01 / config.gait.period_s);
  EXPECT_NEAR(f2 / f1, 0.5, 0.005);
  EXPECT_NEAR(controller.periodS(), 2 * config.gait.period_s, 1e-12);
}

TEST(LocomotionController, StrideScaleScalesTheJointOscillation) {
  const Config& config = defaultConfig();
  LocomotionController controller(configWithInitialGait(Gait::Tripod), defaultLibrary());
  runFor(controller, config.gait.transition_s + 2.0);
  auto span = [](const Recorder& r, int j) {
    double lo = 1e9, hi = -1e9;
    for (const auto& t : r.targets) lo = std::min(lo, t.q[j]), hi = std::max(hi, t.q[j]);
    return hi - lo;
  };
  const Recorder full = runFor(controller, 2.0);
  controller.setStrideScale(0.5);
  runFor(controller, config.gait.transition_s + 2.0);
  const Recorder half = runFor(controller, 2.0);
  for (int j : {0, 1}) EXPECT_NEAR(span(half, j) / span(full, j), 0.5, 0.01) << j;
}

TEST(LocomotionController, BadRequestsAreRefusedAndChangeNothing) {
  LocomotionController a(defaultConfig(), defaultLibrary()), b(defaultConfig(), defaultLibrary());
  runFor(a, 1.0);
  runFor(b, 1.0);
  const double nan = std::nan("");
  EXPECT_FALSE(a.requestGait(Gait::Wave, -1.0, 0.0));
  EXPECT_FALSE(a.requestGait(Gait::Wave, a.minPeriodS() * 0.99, 0.0));
  EXPECT_FALSE(a.requestGait(Gait::Wave, LocomotionController::kMaxPeriodS * 1.01, 0.0));
  EXPECT_FALSE(a.requestGait(Gait::Wave, nan, 0.0));
  EXPECT_FALSE(a.requestGait(Gait::Wave, 1.0, -1.0));
  EXPECT_FALSE(a.requestGait(static_cast<Gait>(7), 1.0, 0.0));
  const Recorder ra = runFor(a, 2.0), rb = runFor(b, 2.0);
  for (std::size_t k = 0; k < ra.targets.size(); ++k) {
    ASSERT_EQ(ra.targets[k].q, rb.targets[k].q) << k;
    ASSERT_EQ(ra.cpg[k].phase, rb.cpg[k].phase) << k;
  }
  EXPECT_TRUE(a.requestGait(Gait::Wave, a.minPeriodS(), 0.0));
  EXPECT_TRUE(a.requestGait(Gait::Wave, LocomotionController::kMaxPeriodS, 0.0));
}

TEST(LocomotionController, TargetsStayInsideTheJointLimitsThroughEverything) {
  const Config& config = defaultConfig();
  LocomotionController controller(config, defaultLibrary());
  std::vector<Recorder> parts;
  parts.push_back(runFor(controller, 3.0));
  controller.setStrideScale(LocomotionController::kMaxStrideScale);
  for (Gait g : {Gait::Wave, Gait::Stand, Gait::Ripple, Gait::Tripod, Gait::Wave}) {
    controller.requestGait(g, g == Gait::Ripple ? controller.minPeriodS() : 0.0, 0.3);
    parts.push_back(runFor(controller, 0.4));  // a new request before the last one finished
  }
  parts.push_back(runFor(controller, 3.0));
  for (const Recorder& r : parts) {
    for (const JointTargets& t : r.targets) {
      for (int leg = 0; leg < kNumLegs; ++leg) {
        EXPECT_GE(t.q[hipIndex(leg)], config.robot.hip_min_rad);
        EXPECT_LE(t.q[hipIndex(leg)], config.robot.hip_max_rad);
        EXPECT_GE(t.q[kneeIndex(leg)], config.robot.knee_min_rad);
        EXPECT_LE(t.q[kneeIndex(leg)], config.robot.knee_max_rad);
        EXPECT_TRUE(std::isfinite(t.qd[hipIndex(leg)]) && std::isfinite(t.qd[kneeIndex(leg)]));
      }
    }
  }
}

TEST(LocomotionController, ConvergesFromRandomPhasesAndIsDeterministic) {
  LocomotionController controller(configWithInitialGait(Gait::Wave), defaultLibrary());
  std::mt19937 generator(99);
  std::uniform_real_distribution<double> uniform(0.0, kTwoPi);
  std::array<double, kNumLegs> start{};
  for (double& p : start) p = uniform(generator);
  controller.resetPhases(start);
  const Recorder first = runFor(controller, 10.0);
  EXPECT_LT(maxLagError(first.cpg.back().phase, gaitPhaseOffsets(Gait::Wave)), 1.0 * kDeg);
  controller.reset();
  controller.resetPhases(start);
  const Recorder second = runFor(controller, 10.0);
  for (std::size_t k = 0; k < first.targets.size(); ++k) ASSERT_EQ(first.targets[k].q, second.targets[k].q);
}

// Sensory feedback (sensory_feedback.hpp). A virtual ground imposes a tripod
// contact pattern, each leg loaded with the mean stance load while its imposed
// phase theta_i is in [0, 2 pi beta), at a period 5 % shorter than the CPG's:
// with feedback the phases lock to the pattern, open loop they drift past it.
Config configWithFeedback(FeedbackLaw law) {
  Config c = configWithInitialGait(Gait::Tripod);
  c.controller.feedback.law = law;
  // Gains fixed here, not the shipped ones: the locking range of either law
  // grows with its gain (tegotae's mean correction is about sigma beta 2 / pi,
  // 0.95 rad/s at sigma 3 against the 0.33 rad/s mismatch below).
  c.controller.feedback.tegotae_sigma_rad_per_s = 3.0;
  c.controller.feedback.phase_reset_gain = 0.5;
  return c;
}

// The drift of leg 0's phase against the imposed theta_0 over the last 3 s of
// 15 s, and the error at the end (rad).
struct Entrainment {
  double drift = 0, final_error = 0;
};

Entrainment entrainToImposedContacts(LocomotionController& controller, double period_s) {
  const Config& config = defaultConfig();
  const double beta = config.gait.duty_factor[0];
  const double weight = totalMassKg(config.robot) *
                        config.simulator.gravity_m_per_s2;
  const LegArray theta0 = equilibriumPhases(gaitPhaseOffsets(Gait::Tripod), 0.4);  // 0.4 rad ahead at start
  JointTargets out;
  CpgOutput cpg;
  double unwrapped_error = 0, error_at_12s = 0, last = 0;
  const long ticks = std::lround(15.0 / controller.dt());
  for (long k = 0; k < ticks; ++k) {
    SensedState sensed;
    sensed.valid = true;
    const double t = k * controller.dt();
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double theta = wrapPhase(theta0[leg] + kTwoPi * t / period_s);
      sensed.contact[leg] = theta < kTwoPi * beta;
      sensed.normal_force_n[leg] = sensed.contact[leg] ? weight / (6 * beta) : 0.0;
    }
    controller.setSensedState(sensed);
    controller.step(out, cpg);
    const double theta = theta0[0] + kTwoPi * (t + controller.dt()) / period_s;
    const double error = wrappedDifference(cpg.phase[0], wrapPhase(theta));
    if (k > 0) unwrapped_error += wrappedDifference(error, last);
    else unwrapped_error = error;
    last = error;
    if (k == std::lround(12.0 / controller.dt())) error_at_12s = unwrapped_error;
  }
  return {std::abs(unwrapped_error - error_at_12s), last};
}

TEST(LocomotionController, WithFeedbackThePhasesEntrainToAnImposedContactPattern) {
  const double imposed_period = 0.95 * defaultConfig().gait.period_s;
  LocomotionController open(configWithFeedback(FeedbackLaw::OpenLoop), defaultLibrary());
  const Entrainment o = entrainToImposedContacts(open, imposed_period);
  EXPECT_GT(o.drift, 0.8);  // 3 s x 2 pi (1/0.95 - 1) Hz = 0.99 rad
  for (FeedbackLaw law : {FeedbackLaw::Tegotae, FeedbackLaw::PhaseReset}) {
    LocomotionController controller(configWithFeedback(law), defaultLibrary());
    const Entrainment e = entrainToImposedContacts(controller, imposed_period);
    EXPECT_LT(e.drift, 0.1) << static_cast<int>(law);
    EXPECT_LT(std::abs(e.final_error), 1.0) << static_cast<int>(law);
  }
}

TEST(LocomotionController, OpenLoopIgnoresTheSensedStateBitForBit) {
  LocomotionController plain(configWithFeedback(FeedbackLaw::OpenLoop), defaultLibrary());
  LocomotionController fed(configWithFeedback(FeedbackLaw::OpenLoop), defaultLibrary());
  JointTargets a, b;
  CpgOutput ca, cb;
  for (int k = 0; k < 300; ++k) {
    SensedState sensed;
    sensed.valid = true;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      sensed.contact[leg] = (k + leg) % 7 < 3;
      sensed.normal_force_n[leg] = 10.0 * ((k * (leg + 1)) % 5);
    }
    fed.setSensedState(sensed);
    plain.step(a, ca);
    fed.step(b, cb);
    ASSERT_EQ(a.q, b.q);
    ASSERT_EQ(a.qd, b.qd);
    ASSERT_EQ(ca.phase, cb.phase);
  }
}

TEST(LocomotionController, FeedbackWithoutAStateIsOpenLoop) {
  // Until the first state arrives the feedback has nothing to act on.
  LocomotionController open(configWithFeedback(FeedbackLaw::OpenLoop), defaultLibrary());
  LocomotionController tegotae(configWithFeedback(FeedbackLaw::Tegotae), defaultLibrary());
  const Recorder a = runFor(open, 2.0), b = runFor(tegotae, 2.0);
  for (std::size_t k = 0; k < a.targets.size(); ++k) ASSERT_EQ(a.targets[k].q, b.targets[k].q);
}

// The surface law (sensory_feedback.hpp): a ground every touchdown finds
// `ground_above_plan_m` above the path's planned touchdown height. Against
// the same controller open loop (the CPG and DMPs are the same; the law only
// offsets the targets), returns leg 0's largest target-foot offset in late
// swing (dz, and the dx that comes with it) and the largest target change in
// the rest of stance, where the trained path must stay as it was.
// Also leg 0's lowest target foot against open loop in the rest of stance
// (the stance press), and the offset it still has where the press's window
// ends.
struct SurfaceEffect {
  double late_swing_dz_min = 1e9, late_swing_dz_max = -1e9, late_swing_dx = 0, rest_of_stance_dq = 0;
  double rest_of_stance_dz_min = 0, window_end_dz_max = 0;
};

// The load each stance foot reports, in mean stance loads, at a fraction of
// its stance (in contact while it is above 0).
using StanceLoad = double (*)(double stance_fraction);
double fullyLoaded(double) { return 1.0; }

// From 6 s on (`ground_later_m`) the ground moves: each new step measures it again.
SurfaceEffect surfaceEffect(double ground_above_plan_m, double ground_later_m = NAN,
                            StanceLoad stance_load = fullyLoaded) {
  Config surface_config = configWithFeedback(FeedbackLaw::Surface);
  LocomotionController open(configWithFeedback(FeedbackLaw::OpenLoop), defaultLibrary());
  LocomotionController surface(surface_config, defaultLibrary());
  const LegGeometry leg = LegGeometry::fromConfig(surface_config.robot);
  const FootPathParams path = FootPathParams::fromConfig(surface_config, Gait::Tripod);
  const double beta = path.duty_factor;
  const double release_fraction = surface_config.controller.feedback.surface_release_stance_fraction;
  const double release = release_fraction * kTwoPi * beta;
  const RobotParams& r = surface_config.robot;
  const double mean_stance_load_n = totalMassKg(r) *
                                    surface_config.simulator.gravity_m_per_s2 / (kNumLegs * beta);
  const bool moves = !std::isnan(ground_later_m);
  LegAngles on_ground, on_later_ground;
  EXPECT_EQ(inverseKinematics(leg, {0.0, footPosition(path, 0.0).z + ground_above_plan_m}, on_ground), IkStatus::Ok);
  if (moves) {
    EXPECT_EQ(inverseKinematics(leg, {0.0, footPosition(path, 0.0).z + ground_later_m}, on_later_ground), IkStatus::Ok);
  }
  JointTargets a, b;
  CpgOutput ca, cb;
  SurfaceEffect effect;
  const double switch_s = 6.0, judged_from_s = moves ? switch_s + 6.0 : 3.0;
  for (int k = 0; k < (moves ? 1400 : 600); ++k) {
    SensedState sensed;
    sensed.valid = true;
    const LegAngles& q = moves && k * open.dt() >= switch_s ? on_later_ground : on_ground;
    for (int i = 0; i < kNumLegs; ++i) {
      const double stance_fraction = wrapPhase(cb.phase[i]) / (kTwoPi * beta);
      const double load = k > 0 && stance_fraction < 1.0 ? stance_load(stance_fraction) : 0.0;
      sensed.contact[i] = load > 0.0;  // down in the path's stance while it carries a load
      sensed.normal_force_n[i] = load * mean_stance_load_n;
      sensed.q[hipIndex(i)] = q.hip;
      sensed.q[kneeIndex(i)] = q.knee;
    }
    surface.setSensedState(sensed);
    open.step(a, ca);
    surface.step(b, cb);
    EXPECT_EQ(ca.phase, cb.phase);
    if (k * open.dt() < judged_from_s) continue;  // the amplitude ramp-in, and the first measured steps
    const double phase = wrapPhase(cb.phase[0]);
    const FootPoint fa = forwardKinematics(leg, {a.q[0], a.q[1]}), fb = forwardKinematics(leg, {b.q[0], b.q[1]});
    if (phase > kTwoPi - 0.3) {
      effect.late_swing_dz_min = std::min(effect.late_swing_dz_min, fb.z - fa.z);
      effect.late_swing_dz_max = std::max(effect.late_swing_dz_max, fb.z - fa.z);
      effect.late_swing_dx = std::max(effect.late_swing_dx, std::abs(fb.x - fa.x));
    } else if (phase > release && phase < kTwoPi * beta) {
      effect.rest_of_stance_dq =
          std::max({effect.rest_of_stance_dq, std::abs(a.q[0] - b.q[0]), std::abs(a.q[1] - b.q[1])});
      effect.rest_of_stance_dz_min = std::min(effect.rest_of_stance_dz_min, fb.z - fa.z);
      if (phase > kTwoPi * beta * (1.0 - release_fraction)) {
        effect.window_end_dz_max = std::max(effect.window_end_dz_max, std::abs(fb.z - fa.z));
      }
    }
  }
  return effect;
}

TEST(LocomotionController, TheSurfaceLawLandsTheSwingOnTheMeasuredGround) {
  const FootPathParams path = FootPathParams::fromConfig(configWithFeedback(FeedbackLaw::Surface), Gait::Tripod);
  const double d = std::min(path.surface_offset_m, 0.5 * path.swing_height_b_m);
  ASSERT_GT(d, 0.003);
  for (double ground : {0.002, -0.002}) {
    const SurfaceEffect e = surfaceEffect(ground);
    // Linearised through the Jacobian: a few micrometres of the 2 mm.
    EXPECT_NEAR(e.late_swing_dz_min, ground, 5e-5) << ground;
    EXPECT_NEAR(e.late_swing_dz_max, ground, 5e-5) << ground;
    EXPECT_LT(e.late_swing_dx, 5e-5) << ground;
    EXPECT_EQ(e.rest_of_stance_dq, 0.0) << ground;  // late stance and lift-off: the trained path, bit for bit
  }
  // A ground far from the plan moves the swing by the plan's own d at most.
  const SurfaceEffect far = surfaceEffect(0.02);
  EXPECT_NEAR(far.late_swing_dz_max, d, 1e-4);
  // A ground that drops by 3 mm: the estimate follows it (at the config's gain, 1 or 0.5 a step:
  // at most 1/64 left after 6 steps).
  const SurfaceEffect moved = surfaceEffect(0.002, -0.001);
  EXPECT_NEAR(moved.late_swing_dz_min, -0.001, 1e-4);
  EXPECT_NEAR(moved.late_swing_dz_max, -0.001, 1e-4);
}

// The stance press (sensory_feedback.hpp): a landed foot that loses its load
// in mid-stance (a bounce: no contact, no force from 0.3 to 0.5 of its
// stance) is pressed down at the press's speed, no further than the plan's d,
// and rises back at the same speed once loaded, so the lift-off is the
// trained path's again. A foot that keeps its load is never pressed (the test
// above: its rest of stance is open loop's bit for bit).
double unloadedInMidStance(double stance_fraction) {
  return stance_fraction > 0.3 && stance_fraction < 0.5 ? 0.0 : 1.0;
}

TEST(LocomotionController, TheStancePressKeepsAnUnloadedFootDownAndReleasesItBeforeLiftOff) {
  const Config config = configWithFeedback(FeedbackLaw::Surface);
  const FootPathParams path = FootPathParams::fromConfig(config, Gait::Tripod);
  const double d = liftSurfaceOffset(path);
  const SensoryFeedback feedback(
      config.controller.feedback,
      totalMassKg(config.robot) * config.simulator.gravity_m_per_s2,
      LegGeometry::fromConfig(config.robot), config.ground.by_n_s_per_m);
  const double v = feedback.stancePressSpeed(path.duty_factor);
  ASSERT_GT(v, 0.0);
  const double unloaded_s = 0.2 * path.duty_factor * config.gait.period_s;
  const SurfaceEffect e = surfaceEffect(0.0, NAN, unloadedInMidStance);
  // Pressed at v for the unloaded time (one tick of slack: the state is a tick old), capped at d.
  const double expected = std::min(v * unloaded_s, d);
  EXPECT_NEAR(e.rest_of_stance_dz_min, -expected, v / config.controller.rate_hz + 5e-5);
  EXPECT_LT(e.rest_of_stance_dz_min, -0.5 * expected);
  // Back on the trained path before the lift-off: the press rose at v over 0.35 of the stance.
  EXPECT_LT(e.window_end_dz_max, 1e-9);
}

}  // namespace
}  // namespace hexapod::motion::test
