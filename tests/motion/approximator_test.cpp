// ELANFIS (section 3.2) and the LWR baseline, on the gaits' forcing terms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <random>
#include <sstream>
#include <vector>

#include "hexapod/motion/elanfis.hpp"
#include "hexapod/motion/lwr.hpp"
#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

double rangeOf(const FunctionApproximator& f) {
  const Eigen::VectorXd phases = Eigen::VectorXd::LinSpaced(20000, 0.0, kTwoPi);
  const Eigen::VectorXd values = f.predict(phases);
  return values.maxCoeff() - values.minCoeff();
}

// Reproduction RMS of the integrated DMP with the given forcing term.
double reproductionRms(const Config& config, Gait gait, int joint, std::unique_ptr<FunctionApproximator> f) {
  const ForcingTrainingData data = forcingTrainingData(config, gait, joint);
  const RhythmicDmp dmp({config.dmp.alpha_z, config.dmp.beta_z}, data.tau, data.goal, std::move(f));
  auto demo = [&](double p) { return demonstratedJointAngle(config, gait, joint, p); };
  const double p0 = 0.37, eps = 1e-6;
  const DmpState start{demo(p0), data.tau * (demo(p0 + eps) - demo(p0 - eps)) / (2 * eps)};
  return measureReproduction(dmp, demo, data.tau, 1.0 / config.controller.rate_hz, p0, start, 6, 2).rms_rad;
}

TEST(Elanfis, LearnedForcingTermIsContinuousAcrossThePhaseWrap) {
  for (Gait gait : kWalkingGaits) {
    for (int joint : {kHip, kKnee}) {
      const FunctionApproximator& f = defaultLibrary().dmps(gait).joint(joint).forcingTerm();
      const double jump = std::abs(f.predictRealTime(kTwoPi - 1e-9) - f.predictRealTime(1e-9));
      EXPECT_LT(jump, 1e-6 * rangeOf(f)) << gaitName(gait) << " " << jointName(joint);
      EXPECT_NEAR(f.predictRealTime(kTwoPi), f.predictRealTime(0.0), 1e-9 * rangeOf(f));
    }
  }
}

TEST(Elanfis, BellMembershipsAreAlsoContinuousAcrossTheWrapAndFitTheDemonstration) {
  Config config = defaultConfig();
  config.elanfis.membership = "bell";
  config.elanfis.width_min = 0.15;  // rad of phase
  config.elanfis.width_max = 0.3;
  const ForcingTrainingData data = forcingTrainingData(config, Gait::Tripod, kHip);
  const Elanfis f = Elanfis::fit(config.elanfis, 7, data.phase, data.target, data.validation_phase,
                                 data.validation_target);
  EXPECT_EQ(f.premise().membership, Membership::Bell);
  EXPECT_LT(std::abs(f.predictRealTime(kTwoPi - 1e-9) - f.predictRealTime(1e-9)), 1e-6 * rangeOf(f));
  const double rms = reproductionRms(config, Gait::Tripod, kHip, f.clone());
  std::cout << "[ bell 30 rules tripod hip reproduction RMS " << rms / kDeg << " deg ]\n";
  EXPECT_LT(rms, 0.2 * kDeg);
}

TEST(Elanfis, AGaitsHipAndKneeShareOnePremiseAndTheSharedEvaluationMatches) {
  for (Gait gait : kWalkingGaits) {
    const auto& hip = dynamic_cast<const Elanfis&>(defaultLibrary().dmps(gait).hip.forcingTerm());
    const auto& knee = dynamic_cast<const Elanfis&>(defaultLibrary().dmps(gait).knee.forcingTerm());
    ASSERT_TRUE(hip.sharesPremiseWith(knee)) << gaitName(gait);
    const double tolerance = 1e-12 * std::max(rangeOf(hip), rangeOf(knee));
    for (double p = -1.0; p < 8.0; p += 0.07) {
      double h = 0, k = 0;
      Elanfis::predictSharedPremise(hip, knee, std::cos(p), std::sin(p), h, k);
      EXPECT_NEAR(h, hip.predictRealTime(p), tolerance);
      EXPECT_NEAR(k, knee.predictRealTime(p), tolerance);
    }
  }
  // Different gaits' premises are drawn apart.
  const auto& tripod = dynamic_cast<const Elanfis&>(defaultLibrary().dmps(Gait::Tripod).hip.forcingTerm());
  const auto& wave = dynamic_cast<const Elanfis&>(defaultLibrary().dmps(Gait::Wave).hip.forcingTerm());
  EXPECT_FALSE(tripod.sharesPremiseWith(wave));
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A von Mises rule base with random centres and widths in [width_min,
// width_max], and consequents of either sign (no fit: the evaluation is what
// is tested).
ElanfisPremise randomVonMisesPremise(int rules, double width_min, double width_max, std::mt19937& generator) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ElanfisPremise premise;
  premise.center_rad.resize(rules);
  premise.width.resize(rules);
  premise.exponent = Eigen::ArrayXd::Ones(rules);
  for (int i = 0; i < rules; ++i) {
    premise.center_rad[i] = kTwoPi * unit(generator);
    premise.width[i] = width_min + (width_max - width_min) * unit(generator);
  }
  return premise;
}

Elanfis withRandomConsequents(const ElanfisPremise& premise, std::mt19937& generator) {
  std::uniform_real_distribution<double> consequent(-40.0, 40.0);
  Eigen::ArrayXd p(premise.rules()), q(premise.rules()), r(premise.rules());
  for (int i = 0; i < premise.rules(); ++i) {
    p[i] = consequent(generator);
    q[i] = consequent(generator);
    r[i] = consequent(generator);
  }
  return Elanfis(premise, p, q, r);
}

Elanfis randomVonMises(int rules, double width_min, double width_max, std::mt19937& generator) {
  return withRandomConsequents(randomVonMisesPremise(rules, width_min, width_max, generator), generator);
}

// The controller's one-pass evaluation (elanfis.cpp) claims the result of the
// Eigen array expressions to the bit: on the circle and anywhere in the unit
// square, for every rule count around the SIMD packet sizes, at the shipped
// widths and at the widest the pass accepts (exponent arguments up to +-700).
TEST(Elanfis, OnePassEvaluationIsBitIdenticalToTheArrayExpressions) {
  std::mt19937 generator(20261215);
  std::uniform_real_distribution<double> square(-1.0, 1.0);
  const ElanfisParams shipped = defaultConfig().elanfis;
  long compared = 0, differing = 0;
  for (int rules = 1; rules <= 70; ++rules) {
    for (const auto& [width_min, width_max] :
         {std::pair{shipped.width_min, shipped.width_max}, std::pair{0.01, 289.0}}) {
      // One premise, two consequent sets: a gait's hip and knee.
      const ElanfisPremise premise = randomVonMisesPremise(rules, width_min, width_max, generator);
      const Elanfis first = withRandomConsequents(premise, generator);
      const Elanfis second = withRandomConsequents(premise, generator);
      ASSERT_TRUE(first.sharesPremiseWith(second));
      if (!first.onePassEvaluation()) {
        GTEST_SKIP() << "this build's SIMD packet (or Eigen version) is not one the one-pass evaluation covers: "
                        "every call takes the array expressions";
      }
      for (int k = 0; k < 400; ++k) {
        double x1, x2;
        if (k % 2 == 0) {
          const double phase = kTwoPi * k / 400.0 + 1e-3 * square(generator);
          x1 = std::cos(phase);
          x2 = std::sin(phase);
        } else {
          x1 = square(generator);
          x2 = square(generator);
        }
        double a = 0, b = 0, a_ref = 0, b_ref = 0;
        Elanfis::predictSharedPremise(first, second, x1, x2, a, b);
        Elanfis::predictSharedPremiseWithArrays(first, second, x1, x2, a_ref, b_ref);
        const double single = second.predictOnCircle(x1, x2), single_ref = second.predictOnCircleWithArrays(x1, x2);
        compared += 3;
        const int bad = !sameBits(a, a_ref) + !sameBits(b, b_ref) + !sameBits(single, single_ref);
        differing += bad;
        if (bad) {
          ADD_FAILURE() << rules << " rules, widths [" << width_min << ", " << width_max << "], x = (" << x1 << ", "
                        << x2 << "): " << a << " vs " << a_ref << ", " << b << " vs " << b_ref << ", " << single
                        << " vs " << single_ref;
          return;
        }
      }
    }
  }
  std::cout << "[ one-pass against array expressions: " << differing << " of " << compared
            << " results differ in any bit ]\n";
}

TEST(Elanfis, OnePassEvaluationIsOnlyTakenWhereItIsExact) {
  std::mt19937 generator(7);
  const Elanfis shipped_widths = randomVonMises(30, 10.0, 30.0, generator);
  // h (1 + |cos c| + |sin c|) >= 2 h >= 720: arguments beyond +-700 are possible.
  const Elanfis too_wide = randomVonMises(30, 360.0, 400.0, generator);
  EXPECT_FALSE(too_wide.onePassEvaluation());
  // Off the unit square or not a number: the array expressions, whatever the build.
  for (const auto& [x1, x2] : {std::pair{1.5, 0.0}, std::pair{0.0, -2.0}, std::pair{std::nan(""), 0.0}}) {
    const double one = shipped_widths.predictOnCircle(x1, x2), ref = shipped_widths.predictOnCircleWithArrays(x1, x2);
    EXPECT_TRUE(sameBits(one, ref) || (std::isnan(one) && std::isnan(ref))) << x1 << ", " << x2;
  }
  Config bell = defaultConfig();
  bell.elanfis.membership = "bell";
  const Elanfis bell_rules(drawElanfisPremise(bell.elanfis, 3), Eigen::ArrayXd::Ones(30), Eigen::ArrayXd::Ones(30),
                           Eigen::ArrayXd::Ones(30));
  EXPECT_FALSE(bell_rules.onePassEvaluation());
}

TEST(Elanfis, RealTimePredictionEqualsBatchPrediction) {
  const FunctionApproximator& f = defaultLibrary().dmps(Gait::Wave).joint(kKnee).forcingTerm();
  const Eigen::VectorXd phases = Eigen::VectorXd::LinSpaced(97, -1.0, 8.0);
  const Eigen::VectorXd batch = f.predict(phases);
  // Same sums in a different order: equal to rounding, relative to the range.
  const double tolerance = 1e-12 * rangeOf(f);
  for (Eigen::Index k = 0; k < phases.size(); ++k) {
    EXPECT_NEAR(f.predictRealTime(phases[k]), batch[k], tolerance);
    EXPECT_NEAR(f.predictOnCircle(std::cos(phases[k]), std::sin(phases[k])), batch[k], tolerance);
  }
}

TEST(Elanfis, PremiseDrawIsSeededAndStaysInItsDocumentedRanges) {
  ElanfisParams params = defaultConfig().elanfis;
  params.membership = "bell";
  const ElanfisPremise a = drawElanfisPremise(params, 11), b = drawElanfisPremise(params, 11);
  const ElanfisPremise c = drawElanfisPremise(params, 12);
  EXPECT_TRUE((a.center_rad == b.center_rad).all() && (a.width == b.width).all());
  EXPECT_FALSE((a.center_rad == c.center_rad).all());
  const double spacing = kTwoPi / params.rules;
  for (int i = 0; i < a.rules(); ++i) {
    EXPECT_LE(std::abs(wrappedDifference(a.center_rad[i], spacing * i)), params.center_jitter * spacing + 1e-12);
    EXPECT_GE(a.width[i], params.width_min);
    EXPECT_LE(a.width[i], params.width_max);
    EXPECT_GE(a.exponent[i], params.bell_exponent_min);
    EXPECT_LE(a.exponent[i], params.bell_exponent_max);
  }
}

// Held-out RMS of a model, sample by sample through the real-time path: the
// test's own measure, not the fit's report.
double validationRms(const FunctionApproximator& f, const ForcingTrainingData& data) {
  double sum = 0;
  for (Eigen::Index k = 0; k < data.validation_phase.size(); ++k) {
    const double e = f.predictRealTime(data.validation_phase[k]) - data.validation_target[k];
    sum += e * e;
  }
  return std::sqrt(sum / static_cast<double>(data.validation_phase.size()));
}

TEST(Elanfis, BestOfSeveralDrawsKeepsTheDrawWithTheLeastValidationError) {
  // Section 3.2: the premise is drawn, never trained, so the fit draws several
  // premises (seeds seed .. seed + draws - 1) and keeps the one with the least
  // held-out error. Each draw is fitted here on its own (draws = 1) and scored
  // by the test; the 8-draw fit must keep exactly the draw that scores best,
  // which is not the first one here (or the test could not tell "best of 8"
  // from "the first"), and so be no worse than any draw, the first included.
  const Config& config = defaultConfig();
  const ForcingTrainingData data = forcingTrainingData(config, Gait::Wave, kKnee);
  ASSERT_GT(data.validation_phase.size(), 0);
  constexpr std::uint32_t kSeed = 5;
  constexpr int kDraws = 8;
  ElanfisParams one = config.elanfis;
  one.draws = 1;
  std::vector<Elanfis> singles;
  std::vector<double> errors;
  for (int d = 0; d < kDraws; ++d) {
    singles.push_back(Elanfis::fit(one, kSeed + d, data.phase, data.target, data.validation_phase,
                                   data.validation_target));
    errors.push_back(validationRms(singles.back(), data));
  }
  const auto [lo, hi] = std::minmax_element(errors.begin(), errors.end());
  const int best = static_cast<int>(lo - errors.begin());
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  std::cout << "[ wave knee, 8 draws: validation RMS first " << errors[0] << ", best " << *lo << " (draw " << best
            << "), median " << 0.5 * (sorted[3] + sorted[4]) << ", worst " << *hi << " ]\n";
  // The draws differ by far more than rounding: the choice matters.
  ASSERT_GT(*hi, 1.01 * *lo);
  ASSERT_NE(best, 0) << "the first draw is the best: this seed cannot tell best-of-8 from first-of-8";

  ElanfisParams many = config.elanfis;
  many.draws = kDraws;
  ElanfisFitReport r8;
  const Elanfis kept = Elanfis::fit(many, kSeed, data.phase, data.target, data.validation_phase,
                                    data.validation_target, &r8);
  EXPECT_EQ(r8.chosen_draw, best);
  EXPECT_TRUE(kept.sharesPremiseWith(singles[best]));
  EXPECT_FALSE(kept.sharesPremiseWith(singles[0]));
  const double kept_error = validationRms(kept, data);
  EXPECT_NEAR(kept_error, *lo, 1e-9 * *lo);
  EXPECT_NEAR(r8.validation_rms, kept_error, 1e-9 * kept_error);  // the report is the model's own error
  for (int d = 0; d < kDraws; ++d) EXPECT_LE(kept_error, errors[d] * (1 + 1e-12)) << "draw " << d;
}

TEST(Elanfis, SaveAndLoadRoundTripGivesTheSamePredictions) {
  const FunctionApproximator& f = defaultLibrary().dmps(Gait::Ripple).joint(kHip).forcingTerm();
  std::stringstream text;
  f.write(text);
  const auto back = readFunctionApproximator(text, "model.txt");
  EXPECT_EQ(back->typeName(), "elanfis");
  EXPECT_EQ(back->basisCount(), f.basisCount());
  for (double p = 0; p < kTwoPi; p += 0.1) EXPECT_EQ(back->predictRealTime(p), f.predictRealTime(p));
}

std::string readError(const std::string& text) {
  std::stringstream in(text);
  try {
    readFunctionApproximator(in, "bad-model.txt");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Elanfis, MalformedModelFilesGiveErrorsNamingTheFileLineAndField) {
  std::stringstream good;
  defaultLibrary().dmps(Gait::Tripod).joint(kHip).forcingTerm().write(good);
  const std::string text = good.str();

  EXPECT_NE(readError("elanfis 2\n").find("format version 2"), std::string::npos);
  EXPECT_NE(readError("forest 1\n").find("unknown model type 'forest'"), std::string::npos);
  EXPECT_NE(readError("elanfis 1\nmembership triangle\n").find("line 2: membership"), std::string::npos);
  const std::string truncated = text.substr(0, text.size() / 2);
  EXPECT_NE(readError(truncated).find("bad-model.txt: line"), std::string::npos);
  std::string bad_number = text;
  bad_number.replace(bad_number.find("\nrule ") + 6, 1, "x");
  EXPECT_NE(readError(bad_number).find("rule centre"), std::string::npos);
  EXPECT_NE(readError("elanfis 1\nmembership von_mises\nrules 1\nrule 0 1 1 0 0\n").find("needs 6 value(s)"),
            std::string::npos);
}

TEST(Lwr, SaveAndLoadRoundTripAndWrapContinuity) {
  const ForcingTrainingData data = forcingTrainingData(defaultConfig(), Gait::Tripod, kKnee);
  const LocallyWeightedRegression f = LocallyWeightedRegression::fit(30, data.phase, data.target);
  std::stringstream text;
  f.write(text);
  const auto back = readFunctionApproximator(text, "lwr.txt");
  EXPECT_EQ(back->typeName(), "lwr");
  for (double p = 0; p < kTwoPi; p += 0.1) EXPECT_EQ(back->predictRealTime(p), f.predictRealTime(p));
  EXPECT_LT(std::abs(f.predictRealTime(kTwoPi - 1e-9) - f.predictRealTime(1e-9)), 1e-6 * rangeOf(f));
}

// The comparison at equal basis counts, on the integrated DMP. The
// figures are printed; docs/motion-benchmarks.md has the table.
TEST(ElanfisVersusLwr, ElanfisIsAtLeastAsAccurateAtEqualBasisCounts) {
  const Config& config = defaultConfig();
  for (int bases : {10, 30, 50}) {
    for (Gait gait : kWalkingGaits) {
      for (int joint : {kHip, kKnee}) {
        const ForcingTrainingData data = forcingTrainingData(config, gait, joint);
        ElanfisParams params = config.elanfis;
        params.rules = bases;
        const Elanfis elanfis = Elanfis::fit(params, elanfisSeed(config, gait), data.phase, data.target,
                                             data.validation_phase, data.validation_target);
        const LocallyWeightedRegression lwr = LocallyWeightedRegression::fit(bases, data.phase, data.target);
        const double e = reproductionRms(config, gait, joint, elanfis.clone());
        const double l = reproductionRms(config, gait, joint, lwr.clone());
        std::cout << "[ " << bases << " bases " << gaitName(gait) << " " << jointName(joint) << ": ELANFIS "
                  << e / kDeg << " deg, LWR " << l / kDeg << " deg ]\n";
        EXPECT_LE(e, l) << bases << " bases, " << gaitName(gait) << " " << jointName(joint);
      }
    }
  }
}

}  // namespace
}  // namespace hexapod::motion::test
