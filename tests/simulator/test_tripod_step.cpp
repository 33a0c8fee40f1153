// The configured physics step and ground tolerances against the 1 ms
// reference on a walking tripod: the motion library's controller drives the
// simulator in-process for 10 s; the configured run must match a 1 ms run at
// tight CVODE tolerances (rtol 1e-6, atol 1e-9 m, the first version's) in
// forward speed within 2 % (issue 8's accuracy condition). Height is judged
// against what the ground force decides, the feet's penetration: 2 % of the
// body height (4.7 mm) is more than the whole standing penetration W / (6 Ky)
// (3.3 mm: Table 2.1's mass, Table 2.2's Ky), so a step that got the ground wrong could pass
// it. The mean height must instead agree within a tenth of that penetration.
#include <gtest/gtest.h>

#include <cstdio>

#include "tripod_drive.hpp"

namespace hexapod::sim {
namespace {

TEST(SimTripodStep, ConfiguredStepMatchesThe1msTightToleranceReferenceInSpeedWithin2PercentAndInHeightWithinATenthOfThePenetration) {
  const Config cfg = loadConfig(defaultConfigPath());
  Config ref_cfg = cfg;
  ref_cfg.simulator.physics_dt_s = 0.001;
  ref_cfg.ground.cvode_rtol = 1e-6;
  ref_cfg.ground.cvode_atol_m = 1e-9;
  const double seconds = 10.0, window = 3.0;
  const TripodRun ref = walkTripod(ref_cfg, seconds, window);
  const TripodRun run = walkTripod(cfg, seconds, window);
  const double dv = run.speed_m_per_s / ref.speed_m_per_s - 1;
  const double dz = run.mean_height_m / ref.mean_height_m - 1;
  // The least the feet sink: the weight on all six feet (a tripod's stance
  // loads three, twice as deep).
  const SimModel model = SimModel::fromConfig(cfg);
  const double penetration = model.total_mass_kg * cfg.simulator.gravity_m_per_s2 / kNumLegs / cfg.ground.ky_n_per_m;
  const double dz_m = run.mean_height_m - ref.mean_height_m;
  std::printf("tripod 10 s: 1 ms rtol 1e-6 speed %.5f m/s height %.5f m; %.4g ms rtol %.0e speed %.5f m/s (%+.3g%%) "
              "height %.5f m (%+.3g%%, %+.3g mm = %+.3g of the standing penetration %.3g mm); late touchdowns %lld, "
              "failures %lld\n",
              ref.speed_m_per_s, ref.mean_height_m, 1e3 * cfg.simulator.physics_dt_s, cfg.ground.cvode_rtol, run.speed_m_per_s,
              100 * dv, run.mean_height_m, 100 * dz, 1e3 * dz_m, dz_m / penetration, 1e3 * penetration,
              static_cast<long long>(run.ground.late_touchdowns), static_cast<long long>(run.ground.cvode_failures));
  RecordProperty("physics_dt_s", std::to_string(cfg.simulator.physics_dt_s));
  RecordProperty("speed_rel_diff", std::to_string(dv));
  RecordProperty("height_rel_diff", std::to_string(dz));
  RecordProperty("height_diff_over_penetration", std::to_string(dz_m / penetration));
  EXPECT_GT(ref.speed_m_per_s, 0.01);  // it walks forward at all
  EXPECT_LT(std::abs(dv), 0.02);
  EXPECT_LT(std::abs(dz_m), 0.1 * penetration);
  EXPECT_EQ(run.ground.cvode_failures, 0);
  EXPECT_EQ(ref.ground.cvode_failures, 0);
}

}  // namespace
}  // namespace hexapod::sim
