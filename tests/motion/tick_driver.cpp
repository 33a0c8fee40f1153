// motion_tick_driver: the controller tick without a benchmark harness, for
// two comparisons between builds of different commits (docs/motion-benchmarks.md):
//
//   --ticks N --gait G   runs N ticks (after 500 of start-up) of steady walking
//                        in G, or of tripod <-> wave transitions (a new 10 s
//                        transition every 100 ticks, as the transition
//                        benchmark); under `valgrind --tool=callgrind
//                        --toggle-collect='hexapod::motion::LocomotionController::step*'`
//                        it gives instructions per tick, which the machine's
//                        load does not change.
//   --hash-outputs       prints one FNV-1a hash per configuration of every bit
//                        of the joint targets and CPG outputs over 3000 ticks of
//                        gait changes (rule counts around the SIMD packet sizes,
//                        von Mises and bell rules, the three feedback laws, the
//                        shipped and a 0.35 s period with DMP sub-steps, a
//                        request in mid-transition). Two commits whose lines are
//                        equal compute the same controller to the bit.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "hexapod/command_line.hpp"
#include "hexapod/motion/locomotion_controller.hpp"

namespace hexapod::motion {
namespace {

class Fnv1a {
 public:
  void add(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (int i = 0; i < 8; ++i) {
      hash_ ^= (bits >> (8 * i)) & 0xffu;
      hash_ *= 1099511628211ull;
    }
  }
  std::uint64_t value() const { return hash_; }

 private:
  std::uint64_t hash_ = 1469598103934665603ull;
};

int hashOutputs() {
  const Config base = loadConfig(defaultConfigPath());
  const Gait sequence[] = {Gait::Ripple, Gait::Wave, Gait::Tripod, Gait::Stand, Gait::Wave, Gait::Ripple};
  for (int rules : {10, 29, 30, 31, 50}) {
    for (const char* membership : {"von_mises", "bell"}) {
      for (FeedbackLaw law :
           {FeedbackLaw::OpenLoop, FeedbackLaw::Tegotae, FeedbackLaw::PhaseReset, FeedbackLaw::Surface}) {
        for (double period_s : {0.0, 0.35}) {
          Config config = base;
          config.elanfis.rules = rules;
          config.elanfis.membership = membership;
          config.controller.feedback.law = law;
          if (config.elanfis.membership == "bell") {  // widths in rad of phase
            config.elanfis.width_min = 0.3;
            config.elanfis.width_max = 0.6;
            config.elanfis.bell_exponent_min = 1.5;
            config.elanfis.bell_exponent_max = 3.0;
          }
          const GaitLibrary library = GaitLibrary::train(config);
          LocomotionController controller(config, library);
          JointTargets out;
          CpgOutput cpg;
          SensedState sensed;
          sensed.valid = true;
          Fnv1a hash;
          for (int k = 0; k < 3000; ++k) {
            if (k % 400 == 150) controller.requestGait(sequence[(k / 400) % 6], (k / 400) % 2 ? period_s : 0.0, 0.0);
            if (k == 2100) controller.requestGait(Gait::Tripod, 0.0, 0.5);  // in mid-transition
            for (int leg = 0; leg < kNumLegs; ++leg) {
              sensed.contact[leg] = cpg.phase[leg] < 3.0;
              sensed.normal_force_n[leg] = sensed.contact[leg] ? 20.0 + (k % 5) : 0.0;
            }
            controller.setSensedState(sensed);
            controller.step(out, cpg);
            for (int j = 0; j < kNumJoints; ++j) {
              hash.add(out.q[j]);
              hash.add(out.qd[j]);
            }
            for (int leg = 0; leg < kNumLegs; ++leg) {
              hash.add(cpg.phase[leg]);
              hash.add(cpg.omega[leg]);
            }
          }
          std::printf("rules %d %s feedback %d period %.2f s: %016llx\n", rules, membership, static_cast<int>(law),
                      period_s, static_cast<unsigned long long>(hash.value()));
          std::fflush(stdout);
        }
      }
    }
  }
  return 0;
}

int runTicks(const std::string& gait, long ticks) {
  Config config = loadConfig(defaultConfigPath());
  const bool transitions = gait == "transition";
  config.gait.initial_gait = Gait::Tripod;
  if (!transitions) parseGaitName(gait, config.gait.initial_gait);  // the option's check allows only gait names
  const GaitLibrary library = GaitLibrary::train(config);
  LocomotionController controller(config, library);
  JointTargets out;
  CpgOutput cpg;
  for (int k = 0; k < 500; ++k) controller.step(out, cpg);  // past the start-up ramp
  double sink = 0;
  for (long k = 0; k < ticks; ++k) {
    if (transitions && k % 100 == 0) controller.requestGait(k % 200 == 0 ? Gait::Wave : Gait::Tripod, 0.0, 10.0);
    controller.step(out, cpg);
    sink += out.q[3];
  }
  std::printf("%ld ticks of %s after 500 of start-up (checksum %.17g)\n", ticks, gait.c_str(), sink);
  return 0;
}

}  // namespace
}  // namespace hexapod::motion

int main(int argc, char** argv) {
  CLI::App app("The controller tick without a benchmark harness: instructions per tick under callgrind, or a "
               "hash of the controller's outputs to compare two commits bit for bit.",
               "motion_tick_driver");
  hexapod::addStandardFlags(app);
  std::string gait = "transition";
  long ticks = 20000;
  bool hash = false;
  app.add_option("--gait", gait, "tripod, ripple, wave (steady walking) or transition (tripod <-> wave)")
      ->check(CLI::IsMember({"tripod", "ripple", "wave", "transition"}));
  app.add_option("--ticks", ticks, "ticks to run after the start-up")->check(CLI::Range(1L, 100000000L));
  app.add_flag("--hash-outputs", hash, "print a hash of every output bit per configuration instead");
  if (const auto code = hexapod::parseOrExitCode(app, argc, argv)) return *code;
  try {
    return hash ? hexapod::motion::hashOutputs() : hexapod::motion::runTicks(gait, ticks);
  } catch (const hexapod::ConfigError& e) {
    std::fprintf(stderr, "motion_tick_driver: %s\n", e.what());
    return 2;
  }
}
