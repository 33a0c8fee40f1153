#include "hexapod/sim/sim_node.hpp"

#include "hexapod/loop_stats.hpp"
#include "hexapod/message_checks.hpp"

#include <poll.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace hexapod::sim {

static_assert(static_cast<int8_t>(TerrainKind::Steps) == terrain_under_feet_t::KIND_STEPS &&
                  static_cast<int8_t>(TerrainKind::Heightfield) == terrain_under_feet_t::KIND_HEIGHTFIELD,
              "the terrain kinds are the values HEXAPOD_TERRAIN carries");
static_assert(static_cast<int8_t>(WatchdogState::Waiting) == loop_stats_t::WATCHDOG_WAITING &&
                  static_cast<int8_t>(WatchdogState::Ok) == loop_stats_t::WATCHDOG_OK &&
                  static_cast<int8_t>(WatchdogState::Holding) == loop_stats_t::WATCHDOG_HOLDING &&
                  static_cast<int8_t>(WatchdogState::Standing) == loop_stats_t::WATCHDOG_STANDING,
              "the watchdog's states are the values HEXAPOD_SIM_STATS carries");

namespace {
constexpr int64_t kNsPerS = 1000000000;
constexpr int64_t kRepublishNs = 100000000;  // lock-step: 0.1 s

const char* watchdogName(WatchdogState s) {
  switch (s) {
    case WatchdogState::Waiting: return "waiting";
    case WatchdogState::Ok: return "ok";
    case WatchdogState::Holding: return "holding the last command";
    case WatchdogState::Standing: return "ramping to the standing pose";
  }
  return "?";
}
}  // namespace

bool dropTarget(const FaultInjection& f, int64_t tick) {
  if (f.drop_targets <= 0) return false;
  if (f.drop_targets >= 1) return true;
  uint64_t z = f.drop_seed + 0x9e3779b97f4a7c15ULL * (static_cast<uint64_t>(tick) + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53 < f.drop_targets;
}

std::string fallLine(const FallStats& f, int64_t steps, int64_t held_steps) {
  auto when = [](double t) {
    char b[32];
    if (t < 0) return std::string("none");
    std::snprintf(b, sizeof b, "%.3f s", t);
    return std::string(b);
  };
  char line[400];
  std::snprintf(line, sizeof line,
                "hexapod-simulator: ground contacts of the body and leg links: %lld of %lld physics steps (body %lld), "
                "first at t = %s, body first at t = %s, body's lowest point z = %.5f m; watchdog held %lld of %lld steps",
                static_cast<long long>(f.link_steps), static_cast<long long>(steps), static_cast<long long>(f.body_steps),
                when(f.first_t_s).c_str(), when(f.body_first_t_s).c_str(), f.body_lowest_z_m,
                static_cast<long long>(held_steps), static_cast<long long>(steps));
  return line;
}

SimulatorNode::SimulatorNode(const SimModel& model, lcm::LCM& lcm, WorldOptions options)
    : model_(model),
      lcm_(lcm),
      sim_(model, options),
      watchdog_(model.config.simulator.target_timeout_s, model.config.simulator.hold_before_ramp_s) {
  subscription_ = lcm_.subscribe(kTargetsChannel, &SimulatorNode::onTargets, this);
  // LCM's default queue of 30 messages per subscription drops a burst that
  // arrives while a step runs; a second of 1 kHz targets fits in 1000.
  if (subscription_) subscription_->setQueueCapacity(1000);
  leg_subscription_ = lcm_.subscribe(kLegCommandChannel, &SimulatorNode::onLegCommand, this);
}

SimulatorNode::~SimulatorNode() {
  if (subscription_) lcm_.unsubscribe(subscription_);
  if (leg_subscription_) lcm_.unsubscribe(leg_subscription_);
}

void SimulatorNode::onLegCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  leg_command_t msg;
  if (!decodeMessage(rbuf->data, rbuf->data_size, msg)) {
    ++counters_.wrong_type_messages;
    return;
  }
  int leg = 0;
  LegFailure failure = LegFailure::None;
  if (checkLegCommand(msg, leg, failure) != Verdict::Ok) {
    ++counters_.rejected_messages;
    return;
  }
  ++counters_.leg_commands;
  if (sim_.legFailure(leg) == failure) return;  // a repeat
  sim_.setLegFailure(leg, failure);
  std::fprintf(stderr, "simulator: t=%.3f s: leg command (seq %lld): leg %d %s\n", sim_.time(),
               static_cast<long long>(msg.seq), leg + 1, legFailureName(failure));
}

void SimulatorNode::onTargets(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  joint_targets_t msg;
  if (msg.decode(rbuf->data, 0, rbuf->data_size) < 0) {  // fingerprint or length mismatch
    ++counters_.wrong_type_messages;
    return;
  }
  TargetVerdict v = validateTargets(msg, model_, history_, watchdog_.inputLost());
  if (v == TargetVerdict::Accept && mode_ == Mode::Lockstep) {
    v = pending_ || lost_tick_ ? TargetVerdict::Stale : checkLockstepTime(msg, sim_.time());
  }
  if (v != TargetVerdict::Accept) {
    ++counters_.rejected_messages;
    return;
  }
  if (dropTarget(faults_, std::llround(msg.t / model_.control_period_s))) {
    ++counters_.dropped_targets;
    if (mode_ == Mode::Lockstep) lost_tick_ = true;
    return;
  }
  ++counters_.messages_received;
  const bool new_session = !history_.any || watchdog_.inputLost();
  if (new_session) {
    ++counters_.sessions;
    if (history_.any) {
      // A restarted controller (or one back after a silence): say how far its
      // first target is from what the joints are commanded to now.
      std::array<double, kNumJoints> q_cmd, qd_cmd;
      sim_.commanded(q_cmd, qd_cmd);
      double jump = 0;
      int joint = 0;
      for (int j = 0; j < kNumJoints; ++j) {
        if (std::fabs(msg.q[j] - q_cmd[j]) > jump) {
          jump = std::fabs(msg.q[j] - q_cmd[j]);
          joint = j;
        }
      }
      std::fprintf(stderr,
                   "simulator: t=%.3f s: watchdog: targets again (seq %lld, t %.3f s), session %lld; "
                   "first target %.5f rad from the command (joint %d)\n",
                   sim_.time(), static_cast<long long>(msg.seq), msg.t,
                   static_cast<long long>(counters_.sessions), jump, joint);
    }
  }
  history_.any = true;
  history_.last_seq = msg.seq;
  history_.last_t = msg.t;
  std::array<double, kNumJoints> q, qd;
  for (int j = 0; j < kNumJoints; ++j) {
    q[j] = msg.q[j];
    qd[j] = msg.qd[j];
  }
  // Both modes start the target's segment at the simulator's next control
  // period boundary (runLockstep, runRealtime). In real time it used to start
  // at the physics step after the arrival, so a run whose targets came in the
  // second half of the period had its segments half a period off the grid
  // the states are sampled on, and the log's torques, sampled once a period,
  // gave the ripple a cost of transport 6-9 % lower than the same walk in
  // lock-step (docs/simulator.md "Real time").
  pending_ = true;
  pending_q_ = q;
  pending_qd_ = qd;
  if (mode_ == Mode::Realtime) watchdog_.targetAccepted(realtime_now_s_);
}

void toStateMessage(const SimState& s, robot_state_t& m) {
  m.t = s.t;
  for (int a = 0; a < 3; ++a) {
    m.body_pos[a] = s.body_pos[a];
    m.body_vel[a] = s.body_vel[a];
    m.body_omega[a] = s.body_omega[a];
  }
  for (int a = 0; a < 4; ++a) m.body_quat[a] = s.body_quat[a];
  for (int j = 0; j < kNumJoints; ++j) {
    m.q[j] = s.q[j];
    m.qd[j] = s.qd[j];
    m.tau[j] = s.tau[j];
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    for (int a = 0; a < 3; ++a) {
      m.foot_pos[leg][a] = s.foot_pos[leg][a];
      m.grf[leg][a] = s.grf[leg][a];
    }
    m.contact[leg] = s.contact[leg];
  }
}

void toTerrainMessage(const TerrainUnderFeet& u, TerrainKind kind, terrain_under_feet_t& m) {
  m.t = u.t;
  m.kind = static_cast<int8_t>(kind);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    m.height[leg] = u.height[leg];
    for (int a = 0; a < 3; ++a) m.normal[leg][a] = u.normal[leg][a];
    m.clearance[leg] = u.clearance[leg];
  }
}

void SimulatorNode::publishState() {
  sim_.snapshot(state_);
  toStateMessage(state_, state_msg_);
  state_msg_.utime = wallClockUs();
  state_msg_.seq = state_seq_++;
  lcm_.publish(kStateChannel, &state_msg_);
  ++counters_.states_published;
  // On a plane (flat, a slope in its own frame) the surface is z = 0 under
  // every foot: nothing to say, and the channel stays silent.
  if (model_.terrain.planar()) return;
  toTerrainMessage(terrainUnderFeet(model_.terrain, state_), model_.terrain.params().kind, terrain_msg_);
  terrain_msg_.utime = state_msg_.utime;
  terrain_msg_.seq = state_msg_.seq;
  lcm_.publish(kTerrainChannel, &terrain_msg_);
  ++counters_.terrain_published;
}

void SimulatorNode::publishStats(int64_t period_ns, const TimingSummary& t) {
  reported_watchdog_ = watchdog_.state();
  stats_msg_.utime = wallClockUs();
  stats_msg_.seq = stats_seq_++;
  fillLoopTiming(stats_msg_, t, period_ns);
  stats_msg_.rejected_messages = counters_.rejected_messages;
  stats_msg_.wrong_type_messages = counters_.wrong_type_messages;
  stats_msg_.messages_received = counters_.messages_received;
  stats_msg_.t = sim_.time();
  stats_msg_.watchdog = static_cast<int8_t>(watchdog_.state());
  lcm_.publish(kStatsChannel, &stats_msg_);
  ++counters_.stats_published;
}

void SimulatorNode::applyWatchdog(double now_s) {
  bool entered = false;
  const WatchdogState s = watchdog_.update(now_s, entered);
  if (!entered) return;
  std::fprintf(stderr, "simulator: t=%.3f s: watchdog: %s (no target for %.3f ms)\n", sim_.time(),
               watchdogName(s), (now_s - watchdog_.lastTargetS()) * 1e3);
  if (s == WatchdogState::Holding) sim_.holdCommand();
  if (s == WatchdogState::Standing) sim_.rampToStand(model_.config.simulator.ramp_to_stand_s);
}

void SimulatorNode::idleUntil(int64_t deadline_ns, int64_t start_ns, int64_t period_ns, TimingWindow& window) {
  constexpr int64_t kMarginNs = 200000;       // the last 0.2 ms are clock_nanosleep's
  constexpr int64_t kWatchdogLateNs = 50000;  // update() fires strictly after its deadline
  const int fd = lcm_.getFileno();
  for (;;) {
    const int64_t now = monotonicNs();
    realtime_now_s_ = static_cast<double>(now - start_ns) * 1e-9;
    applyWatchdog(realtime_now_s_);
    if (watchdogChanged()) publishStats(period_ns, window.takeSummary());
    int64_t until = deadline_ns - kMarginNs;
    const double fire_s = watchdog_.nextTransitionS();
    if (std::isfinite(fire_s)) until = std::min(until, start_ns + static_cast<int64_t>(fire_s * 1e9) + kWatchdogLateNs);
    if (now >= until) return;
    pollfd p{fd, POLLIN, 0};
    const int64_t wait_ns = until - now;
    const timespec ts{static_cast<time_t>(wait_ns / kNsPerS), static_cast<long>(wait_ns % kNsPerS)};
    if (ppoll(&p, 1, &ts, nullptr) > 0) {
      realtime_now_s_ = static_cast<double>(monotonicNs() - start_ns) * 1e-9;
      lcm_.handleTimeout(0);
    }
  }
}

void SimulatorNode::publishStatsWhenDue(int64_t period_ns, TimingWindow& window, int64_t& stats_due_ns) {
  if (watchdogChanged()) {
    publishStats(period_ns, window.takeSummary());
  } else if (monotonicNs() >= stats_due_ns) {
    publishStats(period_ns, window.takeSummary());
    stats_due_ns += kNsPerS;
  }
}

void SimulatorNode::runLockstep(double duration_s, const std::atomic<bool>& stop) {
  mode_ = Mode::Lockstep;
  const int64_t period_ns = std::llround(model_.control_period_s * 1e9);
  TimingWindow window(20000);
  publishState();
  int64_t last_pub = monotonicNs();
  int64_t stats_due = last_pub + kNsPerS;
  while (!stop.load() && (duration_s <= 0 || sim_.time() < duration_s - 1e-9)) {
    if (!pending_ && !lost_tick_) {
      const int64_t left_ms = (kRepublishNs - (monotonicNs() - last_pub)) / 1000000;
      lcm_.handleTimeout(static_cast<int>(std::max<int64_t>(left_ms, 0)));
    }
    if (pending_ || lost_tick_) {
      const int64_t t0 = monotonicNs();
      if (first_target_ns_ == 0) first_target_ns_ = t0;
      if (pending_) {
        sim_.setTargets(pending_q_, pending_qd_);
        watchdog_.targetAccepted(sim_.time());
      } else {
        ++counters_.periods_without_target;  // the previous segment goes on (and holds at its end)
      }
      pending_ = lost_tick_ = false;
      if (commandHeld()) counters_.held_steps += model_.steps_per_control;
      sim_.advance(model_.steps_per_control);
      // Simulated time: a target arrives every period, so the watchdog stays
      // Ok; a silent controller stalls the simulation instead (the protocol).
      // Only dropped targets (fault injection) can make it fire here.
      applyWatchdog(sim_.time());
      ++counters_.control_periods;
      publishState();
      last_pub = monotonicNs();
      window.record(0, last_pub - t0, false, 0);
    } else if (monotonicNs() - last_pub >= kRepublishNs) {
      publishState();  // same t, new seq: wakes a controller that started late
      ++counters_.states_republished;
      last_pub = monotonicNs();
    }
    publishStatsWhenDue(period_ns, window, stats_due);
  }
  publishStats(period_ns, window.takeSummary());
  printFallLine();
}

void SimulatorNode::runRealtime(double duration_s, const std::atomic<bool>& stop) {
  mode_ = Mode::Realtime;
  const int64_t period_ns = std::llround(model_.physics_dt_s * 1e9);
  const int64_t per_s = std::max<int64_t>(1, kNsPerS / period_ns);
  TimingWindow window(static_cast<std::size_t>(2 * per_s + 16));
  PeriodicClock clock(period_ns);
  const int64_t start = monotonicNs();
  int64_t stats_due = start + kNsPerS;
  publishState();
  clock.start();
  int64_t periods = 0;
  while (!stop.load() && (duration_s <= 0 || sim_.time() < duration_s - 1e-9)) {
    idleUntil(clock.deadlineNs(), start, period_ns, window);
    const int64_t missed = clock.waitNext();
    realtime_now_s_ = (monotonicNs() - start) * 1e-9;
    while (lcm_.handleTimeout(0) > 0) {
    }
    applyWatchdog(realtime_now_s_);
    if (pending_ && sim_.steps() % model_.steps_per_control == 0) {
      sim_.setTargets(pending_q_, pending_qd_);
      pending_ = false;
    }
    if (commandHeld()) ++counters_.held_steps;
    sim_.step();
    if (sim_.steps() % model_.steps_per_control == 0) {
      ++periods;
      ++counters_.control_periods;
      if (periods % model_.config.simulator.state_publish_every == 0) publishState();
    }
    const bool overrun = clock.finishCycle();
    window.record(clock.lastWakeLatencyNs(), clock.lastComputeNs(), overrun, missed);
    publishStatsWhenDue(period_ns, window, stats_due);
  }
  publishStats(period_ns, window.takeSummary());
  printFallLine();
}

std::string groundLine(const GroundStats& g, int64_t retaken_steps) {
  char line[480];
  std::snprintf(line, sizeof line,
                "hexapod-simulator: stiff ground: %lld touchdowns, %lld lift-offs; worst physics step %lld CVODE "
                "steps and %lld roots; %lld CVODE failures (%lld at the per-step limit), each stepped by the "
                "explicit force; %lld steps retaken in substeps at a touchdown or lift-off",
                static_cast<long long>(g.touchdowns + g.late_touchdowns),
                static_cast<long long>(g.liftoffs + g.late_liftoffs),
                static_cast<long long>(g.max_solver_calls_in_a_step), static_cast<long long>(g.max_roots_in_a_step),
                static_cast<long long>(g.cvode_failures), static_cast<long long>(g.call_limit_fallbacks),
                static_cast<long long>(retaken_steps));
  return line;
}

void SimulatorNode::printFallLine() const {
  std::printf("%s\n", fallLine(sim_.fallStats(), sim_.steps(), counters_.held_steps).c_str());
  // What bounds a step's cost: a real-time run whose step overran can be read from it.
  if (model_.ground_model == GroundModel::Cvode) std::printf("%s\n", groundLine(sim_.groundStats(), sim_.timing().retaken_steps).c_str());
  std::fflush(stdout);
}

}  // namespace hexapod::sim
