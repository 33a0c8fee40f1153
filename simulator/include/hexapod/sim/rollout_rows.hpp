// One state as a row of doubles, for hexapod-rollout --states and the Python
// binding: t, body_pos 3, body_quat 4, body_vel 3, body_omega 3, q 12, qd 12,
// tau 12, foot_pos 6x3, grf 6x3, contact 6 (0 or 1).
#pragma once

#include "hexapod/sim/sim_state.hpp"

namespace hexapod::sim {

inline constexpr int kRolloutRowDoubles = 92;
inline constexpr const char* kRolloutRowColumns[] = {"t", "body_pos", "body_quat", "body_vel", "body_omega", "q",
                                                     "qd", "tau", "foot_pos", "grf", "contact"};

inline void rolloutRow(const SimState& s, double* row) {
  int k = 0;
  row[k++] = s.t;
  for (double v : s.body_pos) row[k++] = v;
  for (double v : s.body_quat) row[k++] = v;
  for (double v : s.body_vel) row[k++] = v;
  for (double v : s.body_omega) row[k++] = v;
  for (double v : s.q) row[k++] = v;
  for (double v : s.qd) row[k++] = v;
  for (double v : s.tau) row[k++] = v;
  for (const auto& p : s.foot_pos) for (double v : p) row[k++] = v;
  for (const auto& p : s.grf) for (double v : p) row[k++] = v;
  for (bool c : s.contact) row[k++] = c ? 1.0 : 0.0;
}

}  // namespace hexapod::sim
