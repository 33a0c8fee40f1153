#include "controller_loops.hpp"

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>

namespace hexapod {

namespace {
std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop = true; }

double secondsNow() { return static_cast<double>(monotonicNs()) * 1e-9; }

// Routes raw LCM payloads to the node; decoding happens there, so a payload of
// the wrong type is counted rather than dropped by lcm-cpp with a print.
class Inbox {
 public:
  Inbox(lcm::LCM& lcm, ControllerNode& node) : node_(node) {
    // LCM's default queue of 30 messages per subscription drops a burst that
    // arrives while the loop is busy; a second of states fits in 1000.
    lcm.subscribe(channels::kState, &Inbox::onState, this)->setQueueCapacity(kQueueCapacity);
    lcm.subscribe(channels::kGaitCommand, &Inbox::onCommand, this)->setQueueCapacity(kQueueCapacity);
    lcm.subscribe(channels::kGaitCommandV2, &Inbox::onCommandV2, this)->setQueueCapacity(kQueueCapacity);
    lcm.subscribe(channels::kLegCommand, &Inbox::onLegCommand, this)->setQueueCapacity(kQueueCapacity);
  }
  static constexpr int kQueueCapacity = 1000;
  bool gotState() const { return got_state_; }
  void clear() { got_state_ = false; }

 private:
  void onState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    node_.onState(rbuf->data, rbuf->data_size);
    got_state_ = true;
  }
  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    node_.onGaitCommand(rbuf->data, rbuf->data_size, secondsNow());
  }
  void onCommandV2(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    node_.onGaitCommandV2(rbuf->data, rbuf->data_size, secondsNow());
  }
  void onLegCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    node_.onLegCommand(rbuf->data, rbuf->data_size);
  }
  ControllerNode& node_;
  bool got_state_ = false;
};

void drain(lcm::LCM& lcm) {
  while (lcm.handleTimeout(0) > 0) {
  }
}

}  // namespace

LcmSink::LcmSink(lcm::LCM& lcm) : lcm_(lcm) {}

void LcmSink::publish(const char* channel, const uint8_t* data, int size) {
  lcm_publish(lcm_.getUnderlyingLCM(), channel, data, static_cast<unsigned>(size));
}

void installStopHandlers() {
  struct sigaction action {};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool stopRequested() { return g_stop.load(); }

void printSentCounts(const ControllerNode& node) {
  std::printf("controller: sent %s=%lld %s=%lld %s=%lld\n", channels::kJointTargets,
              static_cast<long long>(node.sentTargets()), channels::kCpg,
              static_cast<long long>(node.sentCpg()), channels::kControllerStats,
              static_cast<long long>(node.sentStats()));
  std::fflush(stdout);
}

int runRealtime(lcm::LCM& lcm, ControllerNode& node, const Config& config, double duration_s, const CpuSplit& cpus) {
  // LCM starts its receive thread at the first subscription, and the thread
  // inherits the subscriber's CPUs: subscribe from the other CPUs, then move
  // the loop onto its own. The receive thread wakes for every packet on the
  // group, the loop's own looped-back messages too; sharing a CPU with it, the
  // loop's 1 kHz wake p99 was 41-46 us in two of three 60 s runs, and 23-25 us
  // in four of four when split (docs/benchmarks.md).
  const bool split = cpus.loop_cpu >= 0 && setThreadCpus(cpus.others);
  Inbox inbox(lcm, node);
  if (split && setThreadCpus({cpus.loop_cpu})) {
    std::printf("controller: loop on CPU %d, LCM receive thread on CPU %s\n", cpus.loop_cpu,
                cpuList(cpus.others).c_str());
  } else if (cpus.loop_cpu >= 0) {
    std::printf("controller: could not place the loop on CPU %d; the scheduler places it\n", cpus.loop_cpu);
  }
  std::fflush(stdout);
  const int64_t period_ns = static_cast<int64_t>(1e9 / config.controller.rate_hz + 0.5);
  const int64_t stats_every =
      std::max<int64_t>(1, static_cast<int64_t>(config.controller.stats_period_s * config.controller.rate_hz + 0.5));
  TimingWindow window(static_cast<std::size_t>(stats_every) + 16);
  PeriodicClock clock(period_ns);
  const int64_t max_ticks = duration_s > 0 ? static_cast<int64_t>(duration_s * config.controller.rate_hz + 0.5) : -1;
  int64_t total_overruns = 0, total_missed = 0, total_cycles = 0;
  LatencyHistogram wake_latency, compute;
  clock.start();
  while (!stopRequested() && (max_ticks < 0 || node.ticks() < max_ticks)) {
    const int64_t missed = clock.waitNext();
    drain(lcm);
    node.tick();
    const bool overrun = clock.finishCycle();
    window.record(clock.lastWakeLatencyNs(), clock.lastComputeNs(), overrun, missed);
    wake_latency.record(clock.lastWakeLatencyNs());
    compute.record(clock.lastComputeNs());
    total_overruns += overrun ? 1 : 0;
    total_missed += missed;
    ++total_cycles;
    if (static_cast<int64_t>(window.size()) >= stats_every) node.publishStats(window.takeSummary(), period_ns);
  }
  if (window.size() > 0) node.publishStats(window.takeSummary(), period_ns);
  std::printf("controller: %lld cycles, %lld overruns, %lld missed, %lld rejected messages\n",
              static_cast<long long>(total_cycles), static_cast<long long>(total_overruns),
              static_cast<long long>(total_missed), static_cast<long long>(node.rejectedMessages()));
  std::printf("controller: wake latency p50 %lld us, p99 %lld us, max %lld us; compute p50 %lld us, p99 %lld us, max %lld us\n",
              static_cast<long long>(wake_latency.percentileNs(0.5) / 1000),
              static_cast<long long>(wake_latency.percentileNs(0.99) / 1000),
              static_cast<long long>(wake_latency.maxNs() / 1000),
              static_cast<long long>(compute.percentileNs(0.5) / 1000),
              static_cast<long long>(compute.percentileNs(0.99) / 1000),
              static_cast<long long>(compute.maxNs() / 1000));
  printSentCounts(node);
  return 0;
}

int runLockstep(lcm::LCM& lcm, ControllerNode& node, const Config& config) {
  Inbox inbox(lcm, node);
  const int64_t period_ns = static_cast<int64_t>(1e9 / config.controller.rate_hz + 0.5);
  TimingWindow window(100000);
  double last_state_s = secondsNow();
  double last_stats_s = last_state_s;
  double last_wait_note_s = last_state_s;
  int64_t ticks_before = 0;
  int exit_code = 0;
  while (!stopRequested()) {
    inbox.clear();
    lcm.handleTimeout(100);
    const double now = secondsNow();
    if (inbox.gotState()) {
      last_state_s = now;
      if (node.ticks() != ticks_before) {
        window.record(0, static_cast<int64_t>(node.lastComputeNs()), false, 0);
        ticks_before = node.ticks();
      }
    } else if (!node.seenState() && now - last_wait_note_s > 5.0) {
      std::fprintf(stderr, "controller: lock-step: waiting for %s\n", channels::kState);
      last_wait_note_s = now;
    } else if (node.seenState() && now - last_state_s > config.controller.state_timeout_s) {
      std::fprintf(stderr, "controller: lock-step: no %s for %.1f s; stopping\n", channels::kState,
                   config.controller.state_timeout_s);
      break;
    }
    if (now - last_stats_s >= config.controller.stats_period_s) {
      node.publishStats(window.takeSummary(), period_ns);
      last_stats_s = now;
    }
  }
  node.publishStats(window.takeSummary(), period_ns);
  std::printf("controller: lock-step: %lld ticks, %lld rejected messages\n",
              static_cast<long long>(node.ticks()), static_cast<long long>(node.rejectedMessages()));
  printSentCounts(node);
  return exit_code;
}

namespace {
// Collects the ticks a fresh node runs, for comparison with the log. A
// re-sent target (same t) is not a tick: which states were repeated depends on
// when the live controller came up, not on what it computed.
class CaptureSink : public MessageSink {
 public:
  void publish(const char* channel, const uint8_t* data, int size) override {
    if (std::strcmp(channel, channels::kJointTargets) != 0) return;
    joint_targets_t msg;
    if (msg.decode(data, 0, size) != size) return;
    if (!produced.empty() && msg.t == last_t) return;
    last_t = msg.t;
    produced.push_back(msg);
  }
  std::deque<joint_targets_t> produced;
  double last_t = -1;
};

bool sameTargets(const joint_targets_t& a, const joint_targets_t& b) {
  return std::memcmp(&a.t, &b.t, sizeof a.t) == 0 && std::memcmp(a.q, b.q, sizeof a.q) == 0 &&
         std::memcmp(a.qd, b.qd, sizeof a.qd) == 0 && a.gait == b.gait;
}
}  // namespace

int checkLog(const std::string& log_path, const Config& config, const motion::GaitLibrary& library,
             ControllerOptions options) {
  lcm::LogFile log(log_path, "r");
  if (!log.good()) {
    std::fprintf(stderr, "controller: check: cannot open the log %s\n", log_path.c_str());
    return 2;
  }
  options.lockstep = true;
  CaptureSink sink;
  ControllerNode node(config, library, sink, std::move(options));
  int64_t compared = 0;
  int64_t events = 0;
  double last_logged_t = -1;
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    ++events;
    const char* channel = event->channel.c_str();
    if (event->channel == channels::kState) {
      node.onState(event->data, static_cast<uint32_t>(event->datalen));
    } else if (event->channel == channels::kGaitCommand) {
      node.onGaitCommand(event->data, static_cast<uint32_t>(event->datalen),
                         static_cast<double>(event->timestamp) * 1e-6);
    } else if (event->channel == channels::kGaitCommandV2) {
      node.onGaitCommandV2(event->data, static_cast<uint32_t>(event->datalen),
                           static_cast<double>(event->timestamp) * 1e-6);
    } else if (event->channel == channels::kLegCommand) {
      node.onLegCommand(event->data, static_cast<uint32_t>(event->datalen));
    } else if (std::strcmp(channel, channels::kJointTargets) == 0) {
      joint_targets_t logged{};  // value-initialised: GCC 12 cannot see that decode fills it
      if (logged.decode(event->data, 0, event->datalen) != event->datalen) continue;
      if (compared > 0 && logged.t == last_logged_t) continue;  // a re-send, not a tick
      last_logged_t = logged.t;
      // The logger may record a target before the state that caused it only
      // if the network reorders; lock-step over one host does not.
      if (sink.produced.empty()) {
        std::printf("check: FAIL at tick seq %lld (t = %.6f s): the log has a target the fresh controller did not produce\n",
                    static_cast<long long>(logged.seq), logged.t);
        return 1;
      }
      const joint_targets_t mine = sink.produced.front();
      sink.produced.pop_front();
      if (!sameTargets(mine, logged)) {
        int joint = -1;
        for (int j = 0; j < kNumJoints && joint < 0; ++j) {
          if (std::memcmp(&mine.q[j], &logged.q[j], sizeof(double)) != 0 ||
              std::memcmp(&mine.qd[j], &logged.qd[j], sizeof(double)) != 0) {
            joint = j;
          }
        }
        // Both fields of the joint: a difference in the last bit of qd alone
        // would otherwise print two equal angles.
        std::printf("check: FAIL: first difference at tick seq %lld (t = %.6f s), joint %d: logged q %.17g qd %.17g, "
                    "re-run q %.17g qd %.17g\n",
                    static_cast<long long>(logged.seq), logged.t, joint, joint >= 0 ? logged.q[joint] : 0.0,
                    joint >= 0 ? logged.qd[joint] : 0.0, joint >= 0 ? mine.q[joint] : 0.0,
                    joint >= 0 ? mine.qd[joint] : 0.0);
        return 1;
      }
      ++compared;
    }
  }
  if (compared == 0) {
    std::printf("check: FAIL: the log holds no %s to compare (%lld events read)\n", channels::kJointTargets,
                static_cast<long long>(events));
    return 1;
  }
  std::printf("check: OK: %lld targets identical, bit for bit (%lld events read)\n",
              static_cast<long long>(compared), static_cast<long long>(events));
  return 0;
}

}  // namespace hexapod
