// Rhythmic DMP (Eq 3.3-3.6): learning target, integration, fit quality and the
// modulation inputs.
#include "hexapod/motion/rhythmic_dmp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <iostream>

#include "hexapod/motion/lwr.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

// A forcing term that returns the exact Eq 3.6 target of the sample at the
// queried phase (a lookup table): isolates the target and the integrator from
// any approximation error.
class LookupForcing final : public FunctionApproximator {
 public:
  explicit LookupForcing(Eigen::VectorXd table) : table_(std::move(table)) {}
  std::unique_ptr<FunctionApproximator> clone() const override { return std::make_unique<LookupForcing>(*this); }
  std::string typeName() const override { return "lookup"; }
  int basisCount() const override { return static_cast<int>(table_.size()); }
  Eigen::VectorXd predict(const Eigen::Ref<const Eigen::VectorXd>& p) const override {
    Eigen::VectorXd out(p.size());
    for (Eigen::Index k = 0; k < p.size(); ++k) out[k] = predictRealTime(p[k]);
    return out;
  }
  double predictRealTime(double phase) const override {
    const long n = table_.size();
    return table_[std::lround(wrapPhase(phase) / kTwoPi * n) % n];
  }
  double predictOnCircle(double c, double s) const override { return predictRealTime(std::atan2(s, c)); }
  void write(std::ostream&) const override {}

 private:
  Eigen::VectorXd table_;
};

TEST(RhythmicDmp, IntegratingTheExactEq36TargetReproducesTheSamples) {
  const Config& config = defaultConfig();
  const LegDemonstration demo =
      sampleDemonstration(FootPathParams::fromConfig(config, Gait::Wave), LegGeometry::fromConfig(config.robot),
                          config.gait.period_s, config.controller.rate_hz);
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  const double tau = tauForPeriod(config.gait.period_s);
  const double goal = 0.3;  // any centre works: f absorbs it
  const Eigen::VectorXd& q = demo.knee.q;
  const RhythmicDmp dmp(gains, tau, goal, std::make_unique<LookupForcing>(forcingTarget(gains, tau, goal, demo.dt_s, q)));
  const long n = q.size();
  DmpState s{q[0], tau * (q[0] - q[n - 1]) / demo.dt_s};
  double phase = 0, worst = 0;
  for (long k = 1; k <= 3 * n; ++k) {
    dmp.step(phase, tau, 1.0, goal, demo.dt_s, s);
    phase += demo.dt_s / tau;
    worst = std::max(worst, std::abs(s.y - q[k % n]));
  }
  EXPECT_LT(worst, 1e-9);
}

// The samples' trigonometric interpolant of a target table (spacing 2 pi / N,
// sample 0 at phase 0): what forcingTarget assumes between samples when it
// matches n > 1 steps per sample.
class TrigInterpolatedForcing final : public FunctionApproximator {
 public:
  explicit TrigInterpolatedForcing(const Eigen::VectorXd& table) : c_(table.size()), w_(table.size()) {
    const Eigen::Index n = table.size();
    for (Eigen::Index m = 0; m < n; ++m) {
      w_[m] = kTwoPi * static_cast<double>(2 * m > n ? m - n : m) / static_cast<double>(n);
      c_[m] = 0;
      for (Eigen::Index k = 0; k < n; ++k) c_[m] += table[k] * std::polar(1.0, -w_[m] * static_cast<double>(k));
      c_[m] /= static_cast<double>(n);
    }
  }
  std::unique_ptr<FunctionApproximator> clone() const override {
    return std::make_unique<TrigInterpolatedForcing>(*this);
  }
  std::string typeName() const override { return "trig"; }
  int basisCount() const override { return static_cast<int>(c_.size()); }
  Eigen::VectorXd predict(const Eigen::Ref<const Eigen::VectorXd>& p) const override {
    Eigen::VectorXd out(p.size());
    for (Eigen::Index k = 0; k < p.size(); ++k) out[k] = predictRealTime(p[k]);
    return out;
  }
  double predictRealTime(double phase) const override {
    const double s = phase / kTwoPi * static_cast<double>(c_.size());  // in samples
    double sum = 0;
    for (Eigen::Index m = 0; m < c_.size(); ++m) sum += (c_[m] * std::polar(1.0, w_[m] * s)).real();
    return sum;
  }
  double predictOnCircle(double c, double s) const override { return predictRealTime(std::atan2(s, c)); }
  void write(std::ostream&) const override {}

 private:
  Eigen::VectorXcd c_;
  Eigen::VectorXd w_;
};

// Below a 0.982 s period one sample is more than the largest training step
// (maxTrainingStep), so the targets are matched to n > 1 steps per sample, and
// the DMP takes those n steps per tick at the trained tau. Integrating the
// exact targets, interpolated between samples as forcingTarget assumes,
// returns the samples up to one term: with an even sample count N the
// samples' Nyquist component c (-1)^k is taken as c cos(pi s) between them,
// but a quarter-period shift of it is just as consistent with the samples, and
// the forcing it needs between them, -c Im L sin(pi s), is zero at every
// sample. Its response at the samples is c (Im L)^2 / |L|^2 (-1)^k, under |c|.
TEST(RhythmicDmp, IntegratingTheExactSubSteppedEq36TargetReproducesTheSamples) {
  const Config& config = defaultConfig();
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  for (double period : {0.3, 0.5, 0.8, 0.95}) {
    const LegDemonstration demo = sampleDemonstration(FootPathParams::fromConfig(config, Gait::Wave),
                                                      LegGeometry::fromConfig(config.robot), period,
                                                      config.controller.rate_hz);
    const double tau = tauForPeriod(period), goal = 0.3;
    const int substeps = trainingSubsteps(gains, demo.dt_s / tau);
    ASSERT_GT(substeps, 1) << period;
    ASSERT_EQ(substepsPerTick(demo.dt_s, tau, trainedStep(gains, tau, demo.dt_s)), substeps) << period;
    const Eigen::VectorXd& q = demo.knee.q;
    const RhythmicDmp dmp(gains, tau, goal,
                          std::make_unique<TrigInterpolatedForcing>(forcingTarget(gains, tau, goal, demo.dt_s, q)));
    // On the cycle at sample 0: z is the interpolant's backward difference over one step.
    const TrigInterpolatedForcing path(q);
    const double h = demo.dt_s / tau / substeps;
    DmpState s{q[0], (q[0] - path.predictRealTime(-h)) / h};
    const long n = q.size();
    double nyquist = 0;
    for (long k = 0; n % 2 == 0 && k < n; ++k) nyquist += (k % 2 == 0 ? q[k] : -q[k]) / static_cast<double>(n);
    // The start's z is the cosine form's, so the first cycles hold a transient: judge the fourth.
    double phase = 0, worst = 0;
    for (long k = 1; k <= 4 * n; ++k) {
      dmp.step(phase, tau, 1.0, goal, demo.dt_s, s);
      phase += demo.dt_s / tau;
      if (k > 3 * n) worst = std::max(worst, std::abs(s.y - q[k % n]));
    }
    std::cout << "[ T " << period << " s, " << substeps << " steps per sample: worst " << worst
              << " rad, Nyquist component " << nyquist << " rad ]\n";
    EXPECT_LT(worst, std::abs(nyquist) + 1e-9) << period;
  }
}

TEST(RhythmicDmp, ReproductionOfEveryGaitAndJointIsUnderPointTwoDegreesRms) {
  const Config& config = defaultConfig();
  ASSERT_LE(config.elanfis.rules, 30) << "the must-show is for the default rule count, at most 30";
  for (const FitSummary& fit : defaultLibrary().evaluate(config)) {
    // Forward and backward (the mirrored demonstration) alike.
    std::cout << "[ " << gaitName(fit.gait) << " " << directionName(fit.direction) << " " << jointName(fit.joint)
              << " reproduction RMS " << fit.reproduction_rms_rad / kDeg << " deg, max "
              << fit.reproduction_max_rad / kDeg << " deg ]\n";
    EXPECT_LT(fit.reproduction_rms_rad, 0.2 * kDeg)
        << gaitName(fit.gait) << " " << directionName(fit.direction) << " " << jointName(fit.joint);
  }
}

TEST(RhythmicDmp, TheThesisEllipseProfileIsAlsoLearnedUnderPointTwoDegrees) {
  Config config = defaultConfig();
  config.gait.stance_profile = StanceProfile::Ellipse;
  const GaitLibrary library = GaitLibrary::train(config);
  for (const FitSummary& fit : library.evaluate(config)) {
    std::cout << "[ ellipse " << gaitName(fit.gait) << " " << jointName(fit.joint) << " reproduction RMS "
              << fit.reproduction_rms_rad / kDeg << " deg ]\n";
    EXPECT_LT(fit.reproduction_rms_rad, 0.2 * kDeg) << gaitName(fit.gait) << " " << jointName(fit.joint);
  }
}

struct DmpRun {
  std::vector<double> y;
};

DmpRun integrate(const RhythmicDmp& dmp, double tau, double amplitude, double goal, DmpState s, int ticks, double dt) {
  DmpRun run;
  double phase = 0;
  for (int k = 0; k < ticks; ++k) {
    dmp.step(phase, tau, amplitude, goal, dt, s);
    phase += dt / tau;
    run.y.push_back(s.y);
  }
  return run;
}

TEST(RhythmicDmp, AmplitudeScalesTheOscillationAboutTheCentreExactly) {
  const Config& config = defaultConfig();
  const RhythmicDmp& dmp = defaultLibrary().dmps(Gait::Ripple).joint(kHip);
  const double dt = 1.0 / config.controller.rate_hz, tau = dmp.tauDemo(), g = dmp.goal();
  const DmpRun full = integrate(dmp, tau, 1.0, g, {g, 0}, 500, dt);
  const DmpRun half = integrate(dmp, tau, 0.5, g, {g, 0}, 500, dt);
  double worst = 0, span = 0;
  for (std::size_t k = 0; k < full.y.size(); ++k) {
    worst = std::max(worst, std::abs((half.y[k] - g) - 0.5 * (full.y[k] - g)));
    span = std::max(span, std::abs(full.y[k] - g));
  }
  EXPECT_GT(span, 0.05);
  EXPECT_LT(worst, 1e-12);
}

TEST(RhythmicDmp, MovingTheCentreShiftsTheWholeTrajectory) {
  const Config& config = defaultConfig();
  const RhythmicDmp& dmp = defaultLibrary().dmps(Gait::Tripod).joint(kKnee);
  const double dt = 1.0 / config.controller.rate_hz, tau = dmp.tauDemo(), g = dmp.goal(), shift = 0.1;
  const DmpRun base = integrate(dmp, tau, 1.0, g, {g, 0}, 300, dt);
  const DmpRun moved = integrate(dmp, tau, 1.0, g + shift, {g + shift, 0}, 300, dt);
  for (std::size_t k = 0; k < base.y.size(); ++k) EXPECT_NEAR(moved.y[k] - base.y[k], shift, 1e-12);
}

TEST(RhythmicDmp, StartingOffTheLimitCycleConvergesToTheDemonstration) {
  const Config& config = defaultConfig();
  for (Gait gait : kWalkingGaits) {
    for (int joint : {kHip, kKnee}) {
      const RhythmicDmp& dmp = defaultLibrary().dmps(gait).joint(joint);
      auto demo = [&](double p) { return demonstratedJointAngle(config, gait, joint, p); };
      // From the standing pose at rest, far from the cycle's state at phase 0.
      const ReproductionError e = measureReproduction(dmp, demo, dmp.tauDemo(), 1.0 / config.controller.rate_hz,
                                                      0.0, {dmp.goal() + 0.2, 0.0}, 4, 1);
      EXPECT_LT(e.rms_rad, 0.2 * kDeg) << gaitName(gait) << " " << jointName(joint);
    }
  }
}

}  // namespace
}  // namespace hexapod::motion::test
