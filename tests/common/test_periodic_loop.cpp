#include <gtest/gtest.h>

#include <time.h>

#include "hexapod/periodic_loop.hpp"

namespace hexapod {
namespace {

TEST(TimingWindow, PercentilesComeFromTheRecordedSamples) {
  TimingWindow window(1000);
  for (int i = 1; i <= 100; ++i) window.record(i * 10, i, i == 50, i == 60 ? 2 : 0);
  const TimingSummary s = window.takeSummary();
  EXPECT_EQ(s.cycles, 100);
  EXPECT_EQ(s.overruns, 1);
  EXPECT_EQ(s.missed_cycles, 2);
  EXPECT_NEAR(s.wake_latency_p50_ns, 505, 10);
  EXPECT_NEAR(s.wake_latency_p99_ns, 990, 10);
  EXPECT_EQ(s.wake_latency_max_ns, 1000);
  EXPECT_EQ(s.compute_max_ns, 100);
  EXPECT_EQ(window.takeSummary().cycles, 0);  // a new window starts empty
}

TEST(TimingWindow, AFullWindowStillCountsCycles) {
  TimingWindow window(10);
  for (int i = 0; i < 25; ++i) window.record(1, 1, false, 0);
  EXPECT_EQ(window.takeSummary().cycles, 25);
}

TEST(PeriodicClock, ALateWakeSkipsTheMissedDeadlines) {
  PeriodicClock clock(2'000'000);  // 2 ms
  clock.start();
  EXPECT_EQ(clock.waitNext(), 0);
  // Oversleep to ~2.5 periods past the next deadline: that cycle runs late and
  // the two deadlines after it are skipped, not run back to back.
  const timespec nap{0, 7'000'000};
  nanosleep(&nap, nullptr);
  const int64_t missed = clock.waitNext();
  EXPECT_GE(missed, 2);
  EXPECT_EQ(missed, clock.lastWakeLatencyNs() / clock.periodNs());
  EXPECT_GT(clock.deadlineNs(), monotonicNs());  // the next deadline is in the future again
}

}  // namespace
}  // namespace hexapod

namespace hexapod {
namespace {
TEST(LatencyHistogram, PercentilesAreBinEdgesAboveTheSamples) {
  LatencyHistogram h(1'000'000);
  for (int i = 1; i <= 1000; ++i) h.record(i * 900);  // 0.9 us .. 900 us
  EXPECT_EQ(h.count(), 1000);
  EXPECT_NEAR(h.percentileNs(0.5), 451'000, 1'000);
  EXPECT_NEAR(h.percentileNs(0.99), 892'000, 1'000);
  EXPECT_EQ(h.maxNs(), 900'000);
  h.record(5'000'000);  // past the ceiling: counted in the last bin, max kept
  EXPECT_EQ(h.maxNs(), 5'000'000);
  EXPECT_EQ(h.percentileNs(1.0), 1'000'000);
}
}  // namespace
}  // namespace hexapod
