// Drives the simulator in-process with the motion library's controller (the
// walking tripod), in lock-step under the timing contract: the target computed
// at tick T_k is set at T_k and reached at T_k + control period. Shared by the
// accuracy test and the benchmark.
#pragma once

#include <cmath>
#include <memory>

#include "hexapod/motion/gait_library.hpp"
#include "hexapod/motion/locomotion_controller.hpp"
#include "hexapod/sim/simulation.hpp"

namespace hexapod::sim {

struct TripodRun {
  double speed_m_per_s = 0;   // forward (x) body speed over the window
  double mean_height_m = 0;   // mean body centre height over the window, sampled per control period
  double seconds = 0;         // simulated
  GroundStats ground;
  StepTiming timing;
};

// The library is trained once per config (about 50 ms).
inline const motion::GaitLibrary& tripodLibrary(const Config& config) {
  static std::unique_ptr<motion::GaitLibrary> lib;
  if (!lib) lib = std::make_unique<motion::GaitLibrary>(motion::GaitLibrary::train(config));
  return *lib;
}

// Walks for `seconds`; speed and height are measured from `window_start_s`
// (after the amplitude ramp-in and the first cycles) to the end.
// implicit_pd_spring: the PD spring at the step's end (SimModel::
// pd_spring_theta 1), whatever the config's joint_control.pd_spring.
inline TripodRun walkTripod(const Config& config, double seconds, double window_start_s,
                            bool implicit_pd_spring = false) {
  SimModel model = SimModel::fromConfig(config);
  if (implicit_pd_spring) model.pd_spring_theta = 1.0;
  Simulation sim(model);
  motion::LocomotionController ctl(config, tripodLibrary(config));
  ctl.reset();
  motion::JointTargets targets;
  motion::CpgOutput cpg;
  const int ticks = static_cast<int>(std::lround(seconds / model.control_period_s));
  const int first = static_cast<int>(std::lround(window_start_s / model.control_period_s));
  SimState s{};
  double x0 = 0, z_sum = 0;
  int n = 0;
  for (int k = 0; k < ticks; ++k) {
    if (k == first) {
      sim.snapshot(s);
      x0 = s.body_pos[0];
    }
    ctl.step(targets, cpg);
    sim.setTargets(targets.q, targets.qd);
    sim.advance(model.steps_per_control);
    if (k >= first) {
      sim.snapshot(s);
      z_sum += s.body_pos[2];
      ++n;
    }
  }
  sim.snapshot(s);
  TripodRun r;
  r.seconds = sim.time();
  r.speed_m_per_s = (s.body_pos[0] - x0) / (sim.time() - first * model.control_period_s);
  r.mean_height_m = n > 0 ? z_sum / n : 0;
  r.ground = sim.groundStats();
  r.timing = sim.timing();
  return r;
}

}  // namespace hexapod::sim
