// The timing half of loop_stats_t, filled the same way by both processes.
#pragma once

#include <hexapod/loop_stats_t.hpp>

#include "hexapod/periodic_loop.hpp"

namespace hexapod {

inline void fillLoopTiming(loop_stats_t& msg, const TimingSummary& timing, int64_t period_ns) {
  msg.period_ns = period_ns;
  msg.cycles = timing.cycles;
  msg.overruns = timing.overruns;
  msg.missed_cycles = timing.missed_cycles;
  msg.wake_latency_p50_ns = timing.wake_latency_p50_ns;
  msg.wake_latency_p99_ns = timing.wake_latency_p99_ns;
  msg.wake_latency_max_ns = timing.wake_latency_max_ns;
  msg.compute_p50_ns = timing.compute_p50_ns;
  msg.compute_p99_ns = timing.compute_p99_ns;
  msg.compute_max_ns = timing.compute_max_ns;
}

}  // namespace hexapod
