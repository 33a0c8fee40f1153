// Rhythmic DMP (Eq 3.3-3.6): learning target, integration, fit quality and the
// modulation inputs.
#include "hexapod/motion/rhythmic_dmp.hpp"

#include <gtest/gtest.h>

#include <cmath>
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

TEST(RhythmicDmp, ReproductionOfEveryGaitAndJointIsUnderPointTwoDegreesRms) {
  const Config& config = defaultConfig();
  ASSERT_LE(config.elanfis.rules, 30) << "the must-show is for the default rule count, at most 30";
  for (const FitSummary& fit : defaultLibrary().evaluate(config)) {
    std::cout << "[ " << gaitName(fit.gait) << " " << jointName(fit.joint) << " reproduction RMS "
              << fit.reproduction_rms_rad / kDeg << " deg, max " << fit.reproduction_max_rad / kDeg << " deg ]\n";
    EXPECT_LT(fit.reproduction_rms_rad, 0.2 * kDeg) << gaitName(fit.gait) << " " << jointName(fit.joint);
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
