// Fixed-rate loops for both processes: absolute deadlines on CLOCK_MONOTONIC,
// missed-cycle accounting, and timing statistics kept without allocating.
//
// The pattern is ros2_control's: next += period; when a wake is late by more
// than a period, count the deadlines skipped and move on rather than running
// a burst of catch-up cycles (../shared/STYLE.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hexapod {

int64_t monotonicNs();
int64_t wallClockUs();  // CLOCK_REALTIME, for LCM utime fields

// Percentiles over a window of cycles. The buffers are sized once, up front;
// record() and summarize() never allocate.
struct TimingSummary {
  int64_t cycles = 0;
  int64_t overruns = 0;
  int64_t missed_cycles = 0;
  int64_t wake_latency_p50_ns = 0, wake_latency_p99_ns = 0, wake_latency_max_ns = 0;
  int64_t compute_p50_ns = 0, compute_p99_ns = 0, compute_max_ns = 0;
};

class TimingWindow {
 public:
  explicit TimingWindow(std::size_t capacity);
  void record(int64_t wake_latency_ns, int64_t compute_ns, bool overrun, int64_t missed);
  // Summarises the window and starts a new one. Sorting happens in the
  // preallocated scratch buffer.
  TimingSummary takeSummary();
  std::size_t size() const { return count_; }

 private:
  std::vector<int64_t> wake_, compute_, scratch_;
  std::size_t count_ = 0;
  int64_t overruns_ = 0, missed_ = 0, dropped_ = 0;
};

// A whole run's distribution in 1 us bins up to a ceiling (later samples land
// in the last bin; the exact maximum is kept). Fixed memory, no allocation
// after construction, so it can watch an hour-long loop.
class LatencyHistogram {
 public:
  explicit LatencyHistogram(int64_t ceiling_ns = 20'000'000);
  void record(int64_t ns);
  int64_t percentileNs(double p) const;  // bin upper edge
  int64_t maxNs() const { return max_ns_; }
  int64_t count() const { return count_; }

 private:
  std::vector<int64_t> bins_;
  int64_t count_ = 0;
  int64_t max_ns_ = 0;
};

class PeriodicClock {
 public:
  explicit PeriodicClock(int64_t period_ns);
  int64_t periodNs() const { return period_ns_; }
  // The first deadline is one period from now.
  void start();
  // Sleeps until the next absolute deadline. If the wake is later than a whole
  // period, the deadlines in between are skipped and counted.
  // Returns the deadlines missed on this wake (0 when on time).
  int64_t waitNext();
  // Call when the cycle's work is done; true if it ran past the next deadline.
  bool finishCycle();
  int64_t lastWakeLatencyNs() const { return last_latency_ns_; }
  int64_t lastComputeNs() const { return last_compute_ns_; }
  int64_t deadlineNs() const { return deadline_ns_; }

 private:
  int64_t period_ns_;
  int64_t deadline_ns_ = 0;
  int64_t wake_ns_ = 0;
  int64_t last_latency_ns_ = 0;
  int64_t last_compute_ns_ = 0;
};

// mlockall and SCHED_FIFO where allowed, and a 512 KiB default stack for the
// threads created afterwards (a locked stack is resident in full). Returns one
// line saying what was granted or why it was refused; the caller prints it and
// carries on.
std::string requestRealtime(int fifo_priority);

// The default stack of threads created from now on (those that do not set
// their own): 512 KiB instead of glibc's 8 MiB. Returns the size, 0 if refused.
size_t boundNewThreadStacks();

// For the calling thread only: SCHED_FIFO priority + `steps`, if it runs
// SCHED_FIFO at all (no-op otherwise). Threads created earlier keep theirs.
void raiseThreadPriority(int steps);

// Where a real-time loop and the threads that serve it run: the loop alone on
// one CPU, every other thread of the process (LCM's receive thread) on the
// rest, so the serving threads' wake-ups never land on the loop's CPU.
struct CpuSplit {
  int loop_cpu = -1;        // -1: no split (one CPU, or not asked for)
  std::vector<int> others;  // the CPUs left for the other threads
};

// Pure. `allowed`: the CPUs the process may use; `requested_loop_cpu`: a CPU
// in `allowed`, kAutoLoopCpu or kNoLoopCpu. Auto (when two or more are
// allowed): the allowed CPU that has served the fewest device interrupts
// (`device_irqs[cpu]`, from deviceInterruptsPerCpu; ties and an empty table:
// the first such CPU). Throws std::invalid_argument if the request is not in
// `allowed`.
constexpr int kAutoLoopCpu = -1;
constexpr int kNoLoopCpu = -2;
CpuSplit splitCpus(const std::vector<int>& allowed, int requested_loop_cpu,
                   const std::vector<long long>& device_irqs = {});

// Device interrupts served per CPU so far, from the text of /proc/interrupts
// (the numbered lines; the per-CPU timer, IPIs and the like are not devices).
// Pure; empty if the text has no CPU header.
std::vector<long long> deviceInterruptsPerCpu(const std::string& proc_interrupts);
std::string readProcInterrupts();  // "" where unreadable

// "0,2,3": for messages.
std::string cpuList(const std::vector<int>& cpus);

// The CPUs the calling thread may run on (sched_getaffinity).
std::vector<int> allowedCpus();

// Moves the calling thread onto `cpus`. Returns false (and changes nothing) if
// the kernel refuses.
bool setThreadCpus(const std::vector<int>& cpus);

}  // namespace hexapod
