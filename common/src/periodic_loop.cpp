#include "hexapod/periodic_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cctype>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace hexapod {

namespace {
constexpr int64_t kNsPerS = 1000000000;
// Stack of the threads a locked process creates. LCM 1.3.1's receive thread
// keeps its buffers on the heap: in a 20 s lock-step run it touched 12 KiB
// of its stack (Rss of the mapping in /proc/PID/smaps).
constexpr size_t kLockedThreadStackBytes = 512 * 1024;

int64_t toNs(const timespec& ts) { return ts.tv_sec * kNsPerS + ts.tv_nsec; }

timespec fromNs(int64_t ns) {
  timespec ts;
  ts.tv_sec = ns / kNsPerS;
  ts.tv_nsec = ns % kNsPerS;
  return ts;
}

int64_t percentile(const int64_t* sorted, std::size_t n, double p) {
  if (n == 0) return 0;
  const std::size_t index = std::min(n - 1, static_cast<std::size_t>(p * static_cast<double>(n - 1) + 0.5));
  return sorted[index];
}
}  // namespace

int64_t monotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return toNs(ts);
}

int64_t wallClockUs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return toNs(ts) / 1000;
}

TimingWindow::TimingWindow(std::size_t capacity)
    : wake_(capacity), compute_(capacity), scratch_(capacity) {}

void TimingWindow::record(int64_t wake_latency_ns, int64_t compute_ns, bool overrun,
                          int64_t missed) {
  if (count_ < wake_.size()) {
    wake_[count_] = wake_latency_ns;
    compute_[count_] = compute_ns;
    ++count_;
  } else {
    ++dropped_;  // window full: keep counting cycles, not samples
  }
  overruns_ += overrun ? 1 : 0;
  missed_ += missed;
}

TimingSummary TimingWindow::takeSummary() {
  TimingSummary s;
  s.cycles = static_cast<int64_t>(count_) + dropped_;
  s.overruns = overruns_;
  s.missed_cycles = missed_;
  auto fill = [&](const std::vector<int64_t>& src, int64_t& p50, int64_t& p99, int64_t& max) {
    std::copy(src.begin(), src.begin() + static_cast<std::ptrdiff_t>(count_), scratch_.begin());
    int64_t* first = scratch_.data();
    std::sort(first, first + count_);
    p50 = percentile(first, count_, 0.50);
    p99 = percentile(first, count_, 0.99);
    max = count_ ? first[count_ - 1] : 0;
  };
  fill(wake_, s.wake_latency_p50_ns, s.wake_latency_p99_ns, s.wake_latency_max_ns);
  fill(compute_, s.compute_p50_ns, s.compute_p99_ns, s.compute_max_ns);
  count_ = 0;
  overruns_ = missed_ = dropped_ = 0;
  return s;
}

LatencyHistogram::LatencyHistogram(int64_t ceiling_ns)
    : bins_(static_cast<std::size_t>(std::max<int64_t>(1, ceiling_ns / 1000))) {}

void LatencyHistogram::record(int64_t ns) {
  const int64_t bin = std::clamp<int64_t>(ns / 1000, 0, static_cast<int64_t>(bins_.size()) - 1);
  ++bins_[static_cast<std::size_t>(bin)];
  ++count_;
  max_ns_ = std::max(max_ns_, ns);
}

int64_t LatencyHistogram::percentileNs(double p) const {
  if (count_ == 0) return 0;
  const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(p * static_cast<double>(count_) + 0.5));
  int64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= rank) return static_cast<int64_t>(i + 1) * 1000;
  }
  return max_ns_;
}

PeriodicClock::PeriodicClock(int64_t period_ns) : period_ns_(period_ns) {}

void PeriodicClock::start() { deadline_ns_ = monotonicNs() + period_ns_; }

int64_t PeriodicClock::waitNext() {
  const timespec deadline = fromNs(deadline_ns_);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
  }
  wake_ns_ = monotonicNs();
  last_latency_ns_ = wake_ns_ - deadline_ns_;
  int64_t missed = 0;
  if (last_latency_ns_ >= period_ns_) {
    // Late by whole periods: skip those deadlines instead of bursting.
    missed = last_latency_ns_ / period_ns_;
    deadline_ns_ += missed * period_ns_;
  }
  deadline_ns_ += period_ns_;
  return missed;
}

bool PeriodicClock::finishCycle() {
  const int64_t now = monotonicNs();
  last_compute_ns_ = now - wake_ns_;
  return now > deadline_ns_;
}

void raiseThreadPriority(int steps) {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0 || policy != SCHED_FIFO) return;
  param.sched_priority = std::min(param.sched_priority + steps, sched_get_priority_max(SCHED_FIFO));
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
}

CpuSplit splitCpus(const std::vector<int>& allowed, int requested_loop_cpu, const std::vector<long long>& device_irqs) {
  CpuSplit split;
  if (requested_loop_cpu == kNoLoopCpu) return split;
  if (requested_loop_cpu == kAutoLoopCpu) {
    if (allowed.size() < 2) return split;
    // Away from the devices: a disk or network interrupt on the loop's CPU
    // delays its wake-up (here the disk's and the network's all go to CPU 1,
    // and the 1 kHz wake p99 there was about twice CPU 0's).
    auto irqs = [&](int cpu) {
      return cpu < static_cast<int>(device_irqs.size()) ? device_irqs[static_cast<std::size_t>(cpu)] : 0LL;
    };
    split.loop_cpu = allowed.front();
    for (int cpu : allowed) {
      if (irqs(cpu) < irqs(split.loop_cpu)) split.loop_cpu = cpu;
    }
  } else {
    if (std::find(allowed.begin(), allowed.end(), requested_loop_cpu) == allowed.end()) {
      throw std::invalid_argument("CPU " + std::to_string(requested_loop_cpu) +
                                  " is not one this process may use (" + cpuList(allowed) + ")");
    }
    if (allowed.size() < 2) return split;  // nothing to keep off it
    split.loop_cpu = requested_loop_cpu;
  }
  for (int cpu : allowed) {
    if (cpu != split.loop_cpu) split.others.push_back(cpu);
  }
  return split;
}

std::string cpuList(const std::vector<int>& cpus) {
  std::string list;
  for (int cpu : cpus) list += (list.empty() ? "" : ",") + std::to_string(cpu);
  return list;
}

std::vector<long long> deviceInterruptsPerCpu(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) return {};
  std::istringstream header(line);
  std::size_t cpus = 0;
  for (std::string word; header >> word;) {
    if (word.rfind("CPU", 0) == 0) ++cpus;
  }
  std::vector<long long> counts(cpus, 0);
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string label;
    row >> label;
    if (label.empty() || label.back() != ':' || !std::isdigit(static_cast<unsigned char>(label.front()))) continue;
    for (std::size_t cpu = 0; cpu < cpus; ++cpu) {
      long long n = 0;
      if (!(row >> n)) break;
      counts[cpu] += n;
    }
  }
  return counts;
}

std::string readProcInterrupts() {
  std::ifstream file("/proc/interrupts");
  std::ostringstream text;
  text << file.rdbuf();
  return file ? text.str() : std::string();
}

std::vector<int> allowedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (pthread_getaffinity_np(pthread_self(), sizeof set, &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
  }
  return cpus;
}

bool setThreadCpus(const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int cpu : cpus) {
    if (cpu < 0 || cpu >= CPU_SETSIZE) return false;
    CPU_SET(cpu, &set);
  }
  return !cpus.empty() && pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

size_t boundNewThreadStacks() {
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return 0;
  const bool set = pthread_attr_setstacksize(&attr, kLockedThreadStackBytes) == 0 &&
                   pthread_setattr_default_np(&attr) == 0;
  pthread_attr_destroy(&attr);
  return set ? kLockedThreadStackBytes : 0;
}

std::string requestRealtime(int fifo_priority) {
  std::string msg;
  // MCL_FUTURE faults in and locks every page a thread maps, so each thread
  // created later (LCM's receive thread) would hold glibc's default 8 MiB
  // stack resident: 17.6 MB peak for a real-time controller against 9 MB in
  // lock-step.
  boundNewThreadStacks();
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    msg = "memory locked";
  } else {
    msg = std::string("mlockall refused (") + std::strerror(errno) + ")";
  }
  sched_param param{};
  param.sched_priority = fifo_priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) == 0) {
    msg += ", SCHED_FIFO priority " + std::to_string(fifo_priority);
  } else {
    msg += std::string(", SCHED_FIFO refused (") + std::strerror(errno) +
           "; needs CAP_SYS_NICE or an rtprio limit): running at normal priority";
  }
  return msg;
}

}  // namespace hexapod
