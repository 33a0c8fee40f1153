// CPU time of the calling thread, for the tools that print a CPU-time figure
// beside a wall-clock one (probe_tripod, hexapod-sim-replay).
#pragma once

#include <time.h>

namespace hexapod::test_support {

inline double threadCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace hexapod::test_support
