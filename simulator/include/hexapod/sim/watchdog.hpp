// The no-controller watchdog: a pure state machine on a caller-supplied clock
// (wall clock in real time; see docs/simulator.md for lock-step).
//   Waiting  -> Ok        on the first target (until then: the standing pose)
//   Ok       -> Holding   when no target for target_timeout_s (hold the last one)
//   Holding  -> Standing  after hold_before_ramp_s more (ramp to the standing pose)
//   any      -> Ok        when a target arrives
#pragma once

#include <cstdint>
#include <limits>

namespace hexapod::sim {

// The values HEXAPOD_SIM_STATS carries (loop_stats_t's WATCHDOG_* constants;
// sim_node.cpp checks that they agree).
enum class WatchdogState : int8_t {
  Waiting = 0,
  Ok = 1,
  Holding = 2,
  Standing = 3,
};

class Watchdog {
 public:
  Watchdog(double timeout_s, double hold_before_ramp_s)
      : timeout_(timeout_s), hold_(hold_before_ramp_s) {}
  void targetAccepted(double now_s) {
    last_ = now_s;
    state_ = WatchdogState::Ok;
  }
  // Returns the state at now_s; a transition is reported once through `entered`.
  WatchdogState update(double now_s, bool& entered) {
    entered = false;
    WatchdogState next = state_;
    if (state_ == WatchdogState::Ok && now_s - last_ > timeout_) next = WatchdogState::Holding;
    if (state_ == WatchdogState::Holding && now_s - last_ > timeout_ + hold_) next = WatchdogState::Standing;
    if (next != state_) {
      state_ = next;
      entered = true;
    }
    return state_;
  }
  WatchdogState state() const { return state_; }
  double lastTargetS() const { return last_; }
  // When update() will next change the state if no target arrives (+inf: never).
  double nextTransitionS() const {
    if (state_ == WatchdogState::Ok) return last_ + timeout_;
    if (state_ == WatchdogState::Holding) return last_ + timeout_ + hold_;
    return std::numeric_limits<double>::infinity();
  }
  // The controller was declared lost: a restarted one may begin its seq and t anew.
  bool inputLost() const { return state_ == WatchdogState::Holding || state_ == WatchdogState::Standing; }

 private:
  double timeout_, hold_;
  double last_ = 0;
  WatchdogState state_ = WatchdogState::Waiting;
};

}  // namespace hexapod::sim
