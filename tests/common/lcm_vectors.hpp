// The shared LCM test vector: every message field is filled by one rule that
// the C++, Python (tests/python/test_lcm_types.py) and Java (LcmVectors.java)
// sides each implement on their own. Walking the fields in declaration order
// with a counter k = 1, 2, ... per scalar element: doubles get k + 0.25,
// integers k % 100, booleans (k is odd), strings "s<k>".
#pragma once

#include <hexapod/cpg_state_t.hpp>
#include <hexapod/gait_command_t.hpp>
#include <hexapod/gait_command_v2_t.hpp>
#include <hexapod/joint_targets_t.hpp>
#include <hexapod/leg_command_t.hpp>
#include <hexapod/loop_stats_t.hpp>
#include <hexapod/robot_state_t.hpp>
#include <hexapod/terrain_under_feet_t.hpp>

#include <string>

namespace hexapod::test {

class VectorFill {
 public:
  template <typename T>
  void operator()(T& value) {
    ++k_;
    if constexpr (std::is_same_v<T, bool>) {
      value = (k_ % 2) == 1;
    } else if constexpr (std::is_floating_point_v<T>) {
      value = static_cast<T>(k_) + 0.25;
    } else if constexpr (std::is_same_v<T, std::string>) {
      value = "s" + std::to_string(k_);
    } else {
      value = static_cast<T>(k_ % 100);
    }
  }
  template <typename T, std::size_t N>
  void operator()(T (&values)[N]) {
    for (auto& v : values) (*this)(v);
  }

 private:
  long k_ = 0;
};

inline joint_targets_t vectorJointTargets() {
  joint_targets_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.t); f(m.q); f(m.qd); f(m.gait);
  return m;
}

inline robot_state_t vectorRobotState() {
  robot_state_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.t); f(m.body_pos); f(m.body_quat); f(m.body_vel); f(m.body_omega);
  f(m.q); f(m.qd); f(m.tau); f(m.foot_pos); f(m.grf);
  for (auto& c : m.contact) { bool b; f(b); c = b; }
  return m;
}

inline cpg_state_t vectorCpgState() {
  cpg_state_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.t); f(m.phase); f(m.alpha); f(m.omega); f(m.gait); f(m.duty_factor);
  return m;
}

inline gait_command_t vectorGaitCommand() {
  gait_command_t m;
  VectorFill f;
  f(m.utime); f(m.gait); f(m.period); f(m.transition_s);
  return m;
}

inline gait_command_v2_t vectorGaitCommandV2() {
  gait_command_v2_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.gait); f(m.period_s); f(m.transition_s); f(m.stride_scale); f(m.steering);
  f(m.turn_rate_rad_s); f(m.heading_rad);
  return m;
}

inline leg_command_t vectorLegCommand() {
  leg_command_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.leg_index); f(m.action);
  return m;
}

inline loop_stats_t vectorLoopStats() {
  loop_stats_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.period_ns); f(m.cycles); f(m.overruns); f(m.missed_cycles);
  f(m.wake_latency_p50_ns); f(m.wake_latency_p99_ns); f(m.wake_latency_max_ns);
  f(m.compute_p50_ns); f(m.compute_p99_ns); f(m.compute_max_ns);
  f(m.rejected_messages); f(m.wrong_type_messages); f(m.messages_received); f(m.t); f(m.watchdog);
  return m;
}

inline terrain_under_feet_t vectorTerrainUnderFeet() {
  terrain_under_feet_t m;
  VectorFill f;
  f(m.utime); f(m.seq); f(m.t); f(m.kind); f(m.height);
  for (auto& n : m.normal) f(n);
  f(m.clearance);
  return m;
}

}  // namespace hexapod::test
