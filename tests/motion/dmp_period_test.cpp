// The DMP at every period a user may ask for (issue 14, item 4): the shipped
// library (trained at gait.period_s) run at tau = T / (2 pi) for T from 0.3 s
// to 5 s at the 100 Hz control rate. Semi-implicit Euler at one step per tick
// is unstable below T = 0.948 s (4 - 2 a h - a b h^2 = 0, h = dt / tau); the
// sub-steps of docs/motion.md ("Sub-steps per tick") keep it stable and the
// reproduction within the bound below at every period.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <iostream>
#include <string>
#include <vector>

#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/motion/rhythmic_dmp.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

constexpr double kPeriodsS[] = {0.3, 0.4, 0.5, 0.7, 0.8, 0.95, 1.0, 1.5, 2.0, 3.0, 5.0};

// The bound on the reproduction at a period T is derived, not fitted
// (docs/motion.md, "Sub-steps per tick"): the error is the integrator's share,
// predicted from the demonstration's harmonics (predictedIntegratorError, zero
// at the trained step), plus the approximator's error at the trained period
// passed through the same per-harmonic ratio L_t / L_h (at most its largest
// modulus). kFitSampling covers where the ticks sample that second part: with
// n sub-steps a tick ends on every n-th step, other phases than the trained
// period's ticks (at 0.5 s, the approximator's error alone, its RMS is 1.07
// times the trained period's). And the sub-step rule keeps the integrator's
// share at or under its continuous limit (T -> infinity), the slowest period's.
constexpr double kFitSampling = 1.5;
struct PeriodRun {
  double rms = 0, max_abs = 0;  // y against the demonstration, rad
  double max_abs_z = 0;         // largest |z| = |dy / dphase| (rad per rad of phase)
  bool finite = true;
};

// The DMP alone with tau phidot = 1 (Eq 3.5), started on the demonstrated
// cycle, 6 cycles of which the first 2 are skipped.
PeriodRun runAtPeriod(const RhythmicDmp& dmp, Gait gait, int joint, double period_s) {
  const Config& config = defaultConfig();
  const double dt = 1.0 / config.controller.rate_hz, tau = tauForPeriod(period_s);
  auto demo = [&](double p) { return demonstratedJointAngle(config, gait, joint, p); };
  const double start_phase = 0.37, eps = 1e-6;
  DmpState s{demo(start_phase), (demo(start_phase + eps) - demo(start_phase - eps)) / (2 * eps)};
  const long ticks_per_cycle = std::lround(period_s / dt);
  double phase = start_phase, sum_sq = 0;
  long counted = 0;
  PeriodRun r;
  for (long k = 0; k < 6 * ticks_per_cycle; ++k) {
    dmp.step(phase, tau, 1.0, dmp.goal(), dt, s);
    phase += dt / tau;  // Eq 3.5
    r.finite = r.finite && std::isfinite(s.y) && std::isfinite(s.z);
    if (!r.finite) break;
    r.max_abs_z = std::max(r.max_abs_z, std::abs(s.z));
    if (k < 2 * ticks_per_cycle) continue;
    const double e = s.y - demo(phase);
    sum_sq += e * e;
    r.max_abs = std::max(r.max_abs, std::abs(e));
    ++counted;
  }
  r.rms = std::sqrt(sum_sq / std::max<long>(1, counted));
  return r;
}

// Largest |dq / dphase| of the demonstration (what z = tau ydot holds on the cycle).
double demonstratedMaxSlope(Gait gait, int joint) {
  const Config& config = defaultConfig();
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    const double p = kTwoPi * k / 2000.0, eps = 1e-6;
    worst = std::max(worst, std::abs(demonstratedJointAngle(config, gait, joint, p + eps) -
                                     demonstratedJointAngle(config, gait, joint, p - eps)) /
                                (2 * eps));
  }
  return worst;
}

// The integrator's share of the reproduction error at period T, from the
// analysis of docs/motion.md: per harmonic k of the demonstration Q_k, the
// forcing term holds L_t(k) Q_k (Eq 3.6 matched to the trained step h_t) and
// n steps of h per tick return L_t(k) / L_h(k) Q_k, with
//   L_h(k) = (2 cos(k h) - 2) / h^2 + a (1 - exp(-i k h)) / h + a b.
// Returns the RMS and the largest |error| over the cycle.
struct Predicted {
  double rms = 0, max_abs = 0;
  double max_gain_ratio = 0;  // max over k of |L_t(k) / L_h(k)|
};
constexpr int kGrid = 1024, kHarmonics = 200;
using Harmonics = std::vector<std::complex<double>>;  // Q_k, k = 0..kHarmonics

Harmonics demonstratedHarmonics(Gait gait, int joint) {
  std::vector<double> q(kGrid);
  for (int j = 0; j < kGrid; ++j) q[j] = demonstratedJointAngle(defaultConfig(), gait, joint, kTwoPi * j / kGrid);
  Harmonics c(kHarmonics + 1);
  for (int k = 0; k <= kHarmonics; ++k) {
    for (int j = 0; j < kGrid; ++j) c[k] += q[j] * std::polar(1.0, -kTwoPi * k * j / kGrid);
    c[k] /= kGrid;
  }
  return c;
}

Predicted predictedIntegratorError(const Harmonics& q, double period_s) {
  const Config& config = defaultConfig();
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  const double dt = 1.0 / config.controller.rate_hz, tau = tauForPeriod(period_s);
  const double h_t = trainedStep(gains, tauForPeriod(config.gait.period_s), dt);
  const double h = dt / tau / substepsPerTick(dt, tau, h_t);
  const double a = gains.alpha_z, ab = gains.alpha_z * gains.beta_z;
  auto op = [&](double k, double step) {
    return (2.0 * std::cos(k * step) - 2.0) / (step * step) + a * (1.0 - std::polar(1.0, -k * step)) / step + ab;
  };
  Harmonics e(kHarmonics + 1);
  Predicted p;
  for (int k = 1; k <= kHarmonics; ++k) {
    const std::complex<double> ratio = op(k, h_t) / op(k, h);
    e[k] = q[k] * (ratio - 1.0);
    p.max_gain_ratio = std::max(p.max_gain_ratio, std::abs(ratio));
    p.rms += 2.0 * std::norm(e[k]);  // Parseval, harmonics +-k
  }
  p.rms = std::sqrt(p.rms);
  for (int j = 0; j < kGrid; ++j) {
    double sum = 0;
    for (int k = 1; k <= kHarmonics; ++k) sum += 2.0 * (e[k] * std::polar(1.0, kTwoPi * k * j / kGrid)).real();
    p.max_abs = std::max(p.max_abs, std::abs(sum));
  }
  return p;
}

// Spectral radius of one semi-implicit Euler step of phase h (rhythmic_dmp.hpp's M).
double spectralRadius(const DmpGains& g, double h) {
  const double a = g.alpha_z, ab = g.alpha_z * g.beta_z;
  const double tr = 2.0 - a * h - ab * h * h, det = 1.0 - a * h;
  const std::complex<double> root = std::sqrt(std::complex<double>(tr * tr / 4.0 - det));
  return std::max(std::abs(tr / 2.0 + root), std::abs(tr / 2.0 - root));
}

TEST(DmpPeriod, TheStepLimitsAreTheMapsOwnAndEveryTicksStepsStayUnderTheTrainedOne) {
  const Config& config = defaultConfig();
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  const double h_stab = stableStepLimit(gains), h_g = maxTrainingStep(gains);
  EXPECT_LT(spectralRadius(gains, h_stab * (1 - 1e-6)), 1.0);
  EXPECT_GT(spectralRadius(gains, h_stab * (1 + 1e-6)), 1.0);
  const double a = gains.alpha_z, ab = gains.alpha_z * gains.beta_z;
  EXPECT_NEAR(ab / (4.0 / (h_g * h_g) - 2.0 * a / h_g - ab), kMaxNyquistGain, 1e-9);  // Nyquist gain / DC gain
  const double dt = 1.0 / config.controller.rate_hz, tau_demo = tauForPeriod(config.gait.period_s);
  const double h_t = trainedStep(gains, tau_demo, dt);
  std::cout << "[ h_stab " << h_stab << " (period " << kTwoPi * dt / h_stab << " s), h_G " << h_g << " (period "
            << kTwoPi * dt / h_g << " s), trained step " << h_t << ": spectral radius "
            << spectralRadius(gains, h_t) << ", Nyquist gain " << ab / (4.0 / (h_t * h_t) - 2.0 * a / h_t - ab)
            << " x DC ]\n";
  EXPECT_EQ(substepsPerTick(dt, tau_demo, h_t), 1);  // the shipped period: one step, as before
  for (double period = 0.3; period <= 5.0; period += 0.001) {
    const double h = dt / tauForPeriod(period);
    const int n = substepsPerTick(dt, tauForPeriod(period), h_t);
    EXPECT_LE(h / n, h_t * (1 + 1e-9)) << period;
    if (n > 1) {
      EXPECT_GT(h / n, h_t / 2) << period;
    }
    EXPECT_LT(spectralRadius(gains, h / n), 1.0) << period;
  }
}

TEST(DmpPeriod, EveryGaitAndJointReproducesTheTimeScaledDemonstrationFromPointThreeToFiveSeconds) {
  const double trained_period = defaultConfig().gait.period_s;
  for (Gait gait : kWalkingGaits) {
    for (int joint : {kHip, kKnee}) {
      const RhythmicDmp& dmp = defaultLibrary().dmps(gait).joint(joint);
      const double slope = demonstratedMaxSlope(gait, joint);
      const PeriodRun fit = runAtPeriod(dmp, gait, joint, trained_period);
      const Harmonics harmonics = demonstratedHarmonics(gait, joint);
      const Predicted limit = predictedIntegratorError(harmonics, 1e4);  // h -> 0
      for (double period : kPeriodsS) {
        const std::string what = std::string(gaitName(gait)) + " " + jointName(joint) + " T " + std::to_string(period);
        const PeriodRun r = runAtPeriod(dmp, gait, joint, period);
        const Predicted p = predictedIntegratorError(harmonics, period);
        std::cout << "[ " << what << " s: RMS " << r.rms / kDeg << " deg, max " << r.max_abs / kDeg
                  << " deg; integrator's share predicted RMS " << p.rms / kDeg << ", max " << p.max_abs / kDeg
                  << " (limit " << limit.rms / kDeg << "); max |z| " << r.max_abs_z << " (demo " << slope << ") ]\n";
        ASSERT_TRUE(r.finite) << what;
        EXPECT_LE(r.rms, p.rms + kFitSampling * p.max_gain_ratio * fit.rms) << what;
        EXPECT_LE(r.max_abs, p.max_abs + kFitSampling * p.max_gain_ratio * fit.max_abs) << what;
        EXPECT_LE(p.rms, limit.rms) << what;
        // On the cycle z is the demonstration's slope dq/dphase: bounded by it
        // with the reproduction's margin, not growing.
        EXPECT_LT(r.max_abs_z, 1.1 * slope) << what;
      }
    }
  }
}

// Through the whole controller step (the CPG's phase, the blended gait, the
// start-up ramp and the period change): a user's period from 0.3 s is
// accepted, and once settled the joint targets follow the demonstration at the
// CPG's phase within the DMP's own bound at that period (the sweep above), so
// the controller's sub-steps sample the forcing term where the DMP's own do.
// The 0.02 degree is the CPG's residual lag after settling.
TEST(DmpPeriod, TheControllerFollowsTheDemonstrationAtEveryPeriodFromPointThreeToFiveSeconds) {
  const Config& config = defaultConfig();
  std::array<Harmonics, 2> harmonics;
  std::array<PeriodRun, 2> fit;
  for (int joint : {kHip, kKnee}) {
    harmonics[joint] = demonstratedHarmonics(Gait::Tripod, joint);
    fit[joint] =
        runAtPeriod(defaultLibrary().dmps(Gait::Tripod).joint(joint), Gait::Tripod, joint, config.gait.period_s);
  }
  for (double period : kPeriodsS) {
    double bound = 0;
    for (int joint : {kHip, kKnee}) {
      const Predicted p = predictedIntegratorError(harmonics[joint], period);
      bound = std::max(bound, p.max_abs + kFitSampling * p.max_gain_ratio * fit[joint].max_abs);
    }
    LocomotionController controller(config, defaultLibrary());
    ASSERT_TRUE(controller.requestGait(Gait::Tripod, period, 0.0)) << "T " << period;
    JointTargets out;
    CpgOutput cpg;
    // The start-up ramp and the period change take gait.transition_s; then 2 cycles to settle.
    const long settle = std::lround((config.gait.transition_s + 2 * period) / controller.dt());
    const long measured = std::lround(3 * period / controller.dt());
    double worst = 0;
    for (long k = 0; k < settle + measured; ++k) {
      controller.step(out, cpg);
      if (k < settle) continue;
      for (int leg = 0; leg < kNumLegs; ++leg) {
        for (int joint : {kHip, kKnee}) {
          const double demo = demonstratedJointAngle(config, Gait::Tripod, joint, cpg.phase[leg]);
          worst = std::max(worst, std::abs(out.q[2 * leg + joint] - demo));
        }
      }
    }
    std::cout << "[ controller tripod T " << period << " s: largest target error " << worst / kDeg
              << " deg, bound " << bound / kDeg << " deg ]\n";
    EXPECT_NEAR(controller.periodS(), period, 1e-9);
    EXPECT_LT(worst, bound + 0.02 * kDeg) << "T " << period;
  }
}

// gait.period_s itself under the one-step limit (0.982 s): the training splits
// each sample into steps within maxTrainingStep and matches Eq 3.6 to them;
// the library then reproduces its own period within the must-show 0.2 degree.
// (Before, a library trained at 0.8 s diverged at its own period.)
TEST(DmpPeriod, ALibraryTrainedUnderTheOneStepLimitReproducesItsPeriod) {
  for (double period : {0.5, 0.8}) {
    Config config = defaultConfig();
    config.gait.period_s = period;
    const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
    ASSERT_GT(trainingSubsteps(gains, kTwoPi / std::lround(period * config.controller.rate_hz)), 1) << period;
    for (const FitSummary& fit : GaitLibrary::train(config).evaluate(config)) {
      std::cout << "[ trained at " << period << " s: " << gaitName(fit.gait) << " " << jointName(fit.joint) << " RMS "
                << fit.reproduction_rms_rad / kDeg << " deg, max " << fit.reproduction_max_rad / kDeg << " deg ]\n";
      EXPECT_LT(fit.reproduction_rms_rad, 0.2 * kDeg) << period << " " << gaitName(fit.gait) << " " << jointName(fit.joint);
    }
  }
}

}  // namespace
}  // namespace hexapod::motion::test
