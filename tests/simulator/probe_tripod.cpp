// Development probe (not a test): walks the tripod with a given config and
// physics step against a 1 ms run of the same config, and prints speed, height
// and the time split. Usage: probe_tripod CONFIG [dt_s] [seconds] [REF_CONFIG]
// [tripod|ripple|wave] (the gait walked, default tripod; the speed is the
// body's whatever the gait). REF_CONFIG "none": the probed run alone.
// HEXAPOD_PROBE_IMPLICIT_SPRING=1 in the environment: the probed run (not the
// reference) with the implicit PD spring (SimModel::pd_spring_theta 1;
// joint_control.pd_spring in CONFIG sets it too).
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "thread_cpu_time.hpp"
#include "tripod_drive.hpp"

int main(int argc, char** argv) {
  using namespace hexapod;
  using test_support::threadCpuS;
  using namespace hexapod::sim;
  Config cfg = loadConfig(argc > 1 ? argv[1] : defaultConfigPath());
  if (argc > 2) cfg.simulator.physics_dt_s = std::atof(argv[2]);
  const double seconds = argc > 3 ? std::atof(argv[3]) : 10.0;
  Config ref_cfg = cfg;
  ref_cfg.simulator.physics_dt_s = 0.001;
  const bool with_ref = !(argc > 4 && std::string(argv[4]) == "none");
  if (argc > 4 && with_ref) {  // a reference config (tolerances) other than the probed one
    ref_cfg = loadConfig(argv[4]);
    ref_cfg.simulator.physics_dt_s = 0.001;
  }
  if (argc > 5) {
    const std::string gait = argv[5];
    const Gait g = gait == "ripple" ? Gait::Ripple : gait == "wave" ? Gait::Wave : Gait::Tripod;
    cfg.gait.initial_gait = g;
    ref_cfg.gait.initial_gait = g;
  }
  const bool implicit_spring = std::getenv("HEXAPOD_PROBE_IMPLICIT_SPRING") != nullptr;
  auto run = [&](const Config& c, const char* name) {
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = threadCpuS();
    const TripodRun r = walkTripod(c, seconds, 3.0, implicit_spring && &c == &cfg);
    const double cpu = threadCpuS() - cpu0;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double n = static_cast<double>(r.timing.steps);
    std::printf("%s dt %.4g ms: speed %.6f m/s height %.6f m | %.2fx real time (wall; %.2fx CPU), %.1f us/step wall, "
                "%.1f CPU (ode %.1f, ground %.1f wall), "
                "cvode steps/step %.2f, lu/step %.2f, reinit/step %.2f, touchdowns %lld late %lld late-lift %lld fail %lld\n",
                name, 1e3 * c.simulator.physics_dt_s, r.speed_m_per_s, r.mean_height_m, r.seconds / wall, r.seconds / cpu,
                1e6 * wall / n, 1e6 * cpu / n, r.timing.ode_ns / n * 1e-3, r.timing.ground_ns / n * 1e-3,
                r.ground.internal_steps / n, r.ground.lu_setups / n, r.ground.reinits / n,
                (long long)r.ground.touchdowns, (long long)r.ground.late_touchdowns, (long long)r.ground.late_liftoffs, (long long)r.ground.cvode_failures);
    return r;
  };
  if (!with_ref) {  // the probed run alone (timing: perf stat)
    run(cfg, "test");
    return 0;
  }
  const TripodRun ref = run(ref_cfg, "ref ");
  const TripodRun r = run(cfg, "test");
  std::printf("speed %+.3f%%, height %+.4f%%\n", 100 * (r.speed_m_per_s / ref.speed_m_per_s - 1),
              100 * (r.mean_height_m / ref.mean_height_m - 1));
}
