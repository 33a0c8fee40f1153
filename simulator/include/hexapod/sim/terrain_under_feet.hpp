// The terrain under each foot of a state (HEXAPOD_TERRAIN, terrain_under_feet_t;
// docs/terrain.md): the surface height, its normal and the foot tip's
// clearance along it, at each foot tip's (x, y). The node publishes it with
// each state on terrain that is not a plane; the rollout keeps it with each
// state. Plain data and one pure function, no LCM.
#pragma once

#include <array>

#include "hexapod/sim/sim_state.hpp"
#include "hexapod/sim/terrain.hpp"

namespace hexapod::sim {

struct TerrainUnderFeet {
  double t = 0;                                       // s, the state's
  std::array<double, kNumLegs> height{};              // m, h(x, y) under each foot tip
  std::array<std::array<double, 3>, kNumLegs> normal{};  // 1, upward unit normal there
  std::array<double, kNumLegs> clearance{};           // m, above the tangent plane along the normal (< 0: in the ground)
};

// The surface under each foot tip of `state`: the tangent plane the ground
// force meets at the tip's (x, y) (the contact models take the same,
// contact_model.cpp).
inline TerrainUnderFeet terrainUnderFeet(const Terrain& terrain, const SimState& state) {
  TerrainUnderFeet out;
  out.t = state.t;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double* p = state.foot_pos[leg];
    const TerrainPlane plane = terrain.tangentPlane(p[0], p[1]);
    double local[3];
    plane.toLocal(p, local);
    out.height[leg] = plane.origin[2];
    out.normal[leg] = plane.normal;
    out.clearance[leg] = local[2];
  }
  return out;
}

}  // namespace hexapod::sim
