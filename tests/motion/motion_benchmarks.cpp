// Micro-benchmarks of the motion core; docs/motion-benchmarks.md has the
// tables and the command.
#include <benchmark/benchmark.h>

#include <cmath>

#include "hexapod/motion/elanfis.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/motion/lwr.hpp"

namespace hexapod::motion {
namespace {

const Config& baseConfig() {
  static const Config config = loadConfig(defaultConfigPath());
  return config;
}

Config withRules(int rules) {
  Config c = baseConfig();
  c.elanfis.rules = rules;
  return c;
}

// Times controller steps in steady walking, past the start-up ramp.
void timeSteadySteps(benchmark::State& state, const Config& config) {
  const GaitLibrary library = GaitLibrary::train(config);
  LocomotionController controller(config, library);
  JointTargets out;
  CpgOutput cpg;
  for (int k = 0; k < 500; ++k) controller.step(out, cpg);  // past the start-up ramp
  for (auto _ : state) {
    controller.step(out, cpg);
    benchmark::DoNotOptimize(out);
  }
}

// One controller step (CPG + 12 DMPs) in steady walking, per rule count.
void BM_ControllerStep(benchmark::State& state) {
  timeSteadySteps(state, withRules(static_cast<int>(state.range(0))));
}
BENCHMARK(BM_ControllerStep)->Arg(10)->Arg(30)->Arg(50);

// Steady walking in each gait at 30 rules (arg: 0 tripod, 1 ripple, 2 wave).
// Legs on the same phase share one evaluation of the forcing terms, so a
// tripod (two phases) costs least and wave (six phases) most.
void BM_ControllerStepSteadyGait(benchmark::State& state) {
  Config config = withRules(30);
  config.gait.initial_gait = static_cast<Gait>(state.range(0));
  timeSteadySteps(state, config);
  state.SetLabel(gaitName(static_cast<Gait>(state.range(0))));
}
BENCHMARK(BM_ControllerStepSteadyGait)->DenseRange(0, 2);

// The same during a gait transition (two gaits' forcing terms blended).
void BM_ControllerStepDuringTransition(benchmark::State& state) {
  const Config config = withRules(static_cast<int>(state.range(0)));
  const GaitLibrary library = GaitLibrary::train(config);
  LocomotionController controller(config, library);
  JointTargets out;
  CpgOutput cpg;
  for (int k = 0; k < 500; ++k) controller.step(out, cpg);
  long ticks = 0;
  for (auto _ : state) {
    if (ticks++ % 100 == 0) {
      state.PauseTiming();
      controller.requestGait(ticks % 200 == 1 ? Gait::Wave : Gait::Tripod, 0.0, 10.0);
      state.ResumeTiming();
    }
    controller.step(out, cpg);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_ControllerStepDuringTransition)->Arg(30);

// One step with sensory feedback (controller.feedback; sensory_feedback.hpp),
// a new sensed state each tick as the controller node gives it: the arg picks
// the law (1 tegotae, 2 phase_reset, 3 surface) at 30 rules.
void BM_ControllerStepWithFeedback(benchmark::State& state) {
  Config config = withRules(30);
  config.controller.feedback.law = state.range(0) == 1   ? FeedbackLaw::Tegotae
                                   : state.range(0) == 2 ? FeedbackLaw::PhaseReset
                                                         : FeedbackLaw::Surface;
  const GaitLibrary library = GaitLibrary::train(config);
  LocomotionController controller(config, library);
  JointTargets out;
  CpgOutput cpg;
  SensedState sensed;
  sensed.valid = true;
  long ticks = 0;
  auto sense = [&] {  // a tripod's contacts and loads, from the CPG's own phases
    ++ticks;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      sensed.contact[leg] = cpg.phase[leg] < kPi;
      sensed.normal_force_n[leg] = sensed.contact[leg] ? 26.0 + (ticks % 7) : 0.0;
    }
    controller.setSensedState(sensed);
  };
  for (int k = 0; k < 500; ++k) {
    sense();
    controller.step(out, cpg);
  }
  for (auto _ : state) {
    sense();
    controller.step(out, cpg);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_ControllerStepWithFeedback)->Arg(1)->Arg(2)->Arg(3);

// One forcing-term evaluation (the inner loop of the step: 12 per tick).
void BM_ElanfisPredictRealTime(benchmark::State& state) {
  const Config config = withRules(static_cast<int>(state.range(0)));
  const GaitLibrary library = GaitLibrary::train(config);
  const FunctionApproximator& f = library.dmps(Gait::Tripod).joint(kHip).forcingTerm();
  double phase = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.predictRealTime(phase));
    phase += 0.0628;
  }
}
BENCHMARK(BM_ElanfisPredictRealTime)->Arg(10)->Arg(30)->Arg(50);

void BM_TrainGaitLibrary(benchmark::State& state) {
  const Config config = withRules(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(GaitLibrary::train(config));
}
BENCHMARK(BM_TrainGaitLibrary)->Arg(30)->Unit(benchmark::kMillisecond);

double reproductionRmsDeg(const Config& config, Gait gait, int joint, std::unique_ptr<FunctionApproximator> f) {
  const ForcingTrainingData data = forcingTrainingData(config, gait, joint);
  const RhythmicDmp dmp({config.dmp.alpha_z, config.dmp.beta_z}, data.tau, data.goal, std::move(f));
  auto demo = [&](double p) { return demonstratedJointAngle(config, gait, joint, p); };
  const double p0 = 0.37, eps = 1e-6;
  const DmpState start{demo(p0), data.tau * (demo(p0 + eps) - demo(p0 - eps)) / (2 * eps)};
  return measureReproduction(dmp, demo, data.tau, 1.0 / config.controller.rate_hz, p0, start, 6, 2).rms_rad * 180.0 /
         kPi;
}

// Training time of one gait (hip and knee forcing terms) and the worse of the
// two joints' integrated reproduction RMS, at equal basis counts.
// Args: gait, basis count, approximator (0 ELANFIS, 1 LWR).
void BM_TrainForcingTerms(benchmark::State& state) {
  const Gait gait = static_cast<Gait>(state.range(0));
  const int bases = static_cast<int>(state.range(1));
  const bool lwr = state.range(2) == 1;
  const Config config = withRules(bases);
  const ForcingTrainingData hip = forcingTrainingData(config, gait, kHip);
  const ForcingTrainingData knee = forcingTrainingData(config, gait, kKnee);
  auto fitOne = [&](const ForcingTrainingData& d, int joint) -> std::unique_ptr<FunctionApproximator> {
    if (lwr) return LocallyWeightedRegression::fit(bases, d.phase, d.target).clone();
    return Elanfis::fit(config.elanfis, elanfisSeed(config, gait), d.phase, d.target, d.validation_phase,
                        d.validation_target)
        .clone();
  };
  for (auto _ : state) {
    benchmark::DoNotOptimize(fitOne(hip, kHip));
    benchmark::DoNotOptimize(fitOne(knee, kKnee));
  }
  state.counters["hip_rms_deg"] = reproductionRmsDeg(config, gait, kHip, fitOne(hip, kHip));
  state.counters["knee_rms_deg"] = reproductionRmsDeg(config, gait, kKnee, fitOne(knee, kKnee));
  state.SetLabel(std::string(gaitName(gait)) + (lwr ? " LWR" : " ELANFIS"));
}
BENCHMARK(BM_TrainForcingTerms)
    ->ArgsProduct({{0, 1, 2}, {10, 30, 50}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hexapod::motion

BENCHMARK_MAIN();
