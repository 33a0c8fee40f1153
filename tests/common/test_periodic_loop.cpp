#include <gtest/gtest.h>

#include <pthread.h>
#include <time.h>

#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "hexapod/periodic_loop.hpp"

namespace hexapod {
namespace {

size_t stackOfANewThread() {
  size_t bytes = 0;
  std::thread([&bytes] {
    pthread_attr_t attr;
    ASSERT_EQ(pthread_getattr_np(pthread_self(), &attr), 0);
    ASSERT_EQ(pthread_attr_getstacksize(&attr, &bytes), 0);
    pthread_attr_destroy(&attr);
  }).join();
  return bytes;
}

// Under mlockall(MCL_FUTURE) a thread's whole stack is resident: the threads a
// real-time process starts (LCM's receive thread) must not take glibc's 8 MiB.
TEST(RealtimeMemory, ThreadsCreatedAfterTheBoundTakeItsStack) {
  const size_t bound = boundNewThreadStacks();
  ASSERT_EQ(bound, 512u * 1024u);
  EXPECT_EQ(stackOfANewThread(), bound);
}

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
  // On a loaded machine even this first wake may be late: whatever it missed
  // must be what its latency says (it failed as "missed 0" under load 10).
  const int64_t first = clock.waitNext();
  EXPECT_EQ(first, clock.lastWakeLatencyNs() / clock.periodNs());
  // Oversleep to ~2.5 periods past the next deadline: that cycle runs late and
  // the two deadlines after it are skipped, not run back to back. Load only
  // makes the wake later, so ">= 2" holds on any machine.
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
TEST(SplitCpus, AutoPutsTheLoopAloneOnTheAllowedCpuWithTheFewestDeviceInterrupts) {
  const CpuSplit split = splitCpus({1, 2, 3}, kAutoLoopCpu, {0, 900, 40, 7});
  EXPECT_EQ(split.loop_cpu, 3);  // CPU 0 has none, but the process may not use it
  EXPECT_EQ(split.others, (std::vector<int>{1, 2}));
  EXPECT_EQ(splitCpus({0, 1}, kAutoLoopCpu).loop_cpu, 0);  // no table: the first
}

TEST(DeviceInterrupts, CountsTheNumberedLinesPerCpuOnly) {
  const std::string text =
      "           CPU0       CPU1       \n"
      "  0:         16          0   IO-APIC   2-edge      timer\n"
      " 36:          3     772793  PCI-MSIX-0000:00:02.0   1-edge      virtio1-req.0\n"
      " 38:        100      23255  PCI-MSIX-0000:00:03.0   1-edge      virtio2-input.0\n"
      "NMI:          9          9   Non-maskable interrupts\n"
      "LOC:    5000000    4000000   Local timer interrupts\n"
      "ERR:          0\n";
  EXPECT_EQ(deviceInterruptsPerCpu(text), (std::vector<long long>{119, 796048}));
  EXPECT_TRUE(deviceInterruptsPerCpu("").empty());
}

TEST(SplitCpus, ARequestedCpuIsHonouredAndLeftToTheLoop) {
  const CpuSplit split = splitCpus({0, 1, 2}, 1);
  EXPECT_EQ(split.loop_cpu, 1);
  EXPECT_EQ(split.others, (std::vector<int>{0, 2}));
}

TEST(SplitCpus, OneCpuOrNoneAskedForMeansNoSplit) {
  EXPECT_EQ(splitCpus({5}, kAutoLoopCpu).loop_cpu, -1);
  EXPECT_EQ(splitCpus({5}, 5).loop_cpu, -1);
  const CpuSplit none = splitCpus({0, 1}, kNoLoopCpu);
  EXPECT_EQ(none.loop_cpu, -1);
  EXPECT_TRUE(none.others.empty());
}

TEST(SplitCpus, ACpuTheProcessMayNotUseIsRefusedByName) {
  try {
    splitCpus({0, 1}, 7);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CPU 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0,1"), std::string::npos) << e.what();
  }
}

TEST(SplitCpus, TheCallingThreadCanBeMovedAndMovedBack) {
  const std::vector<int> allowed = allowedCpus();
  ASSERT_FALSE(allowed.empty());
  ASSERT_TRUE(setThreadCpus({allowed.front()}));
  EXPECT_EQ(allowedCpus(), (std::vector<int>{allowed.front()}));
  ASSERT_TRUE(setThreadCpus(allowed));
  EXPECT_EQ(allowedCpus(), allowed);
  EXPECT_FALSE(setThreadCpus({}));
}

}  // namespace
}  // namespace hexapod
