// The simulator alone, driven by a recorded joint-target stream: what
// `tools/hexapod bench` times against MuJoCo on the same targets.
//
//   hexapod-sim-replay --targets FILE [--config FILE] [--repeat N] [--states FILE] [--commands FILE]
//
// FILE holds one record per control tick, 25 little-endian doubles: t, q[12],
// qd[12] (a lock-step log's HEXAPOD_JOINT_TARGETS, one per tick). Each record
// is applied as the lock-step simulator node applies it (sim_node.cpp,
// runLockstep): Simulation::setTargets at simulation time t (which must be the
// tick's time), then steps_per_control physics steps; the interpolation is the
// simulator's own (interpolation.cpp). There is no LCM, no controller and no
// state message: only the physics and the target interpolation.
//
// A first pass records the body's position after every tick (--states FILE:
// 3 doubles a tick, to hold against the log's HEXAPOD_STATE) and the joint
// command at the start of every physics step (--commands FILE: q[12], qd[12]
// a step, Simulation::commanded: the interpolation MuJoCo is fed); then --repeat
// timed passes, each with a new Simulation built outside the timed part, time
// the loop by the wall clock (steady_clock) and by the thread's CPU clock.
// Prints one JSON line: the real-time factor of each pass is simulated time
// over wall-clock time.

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "hexapod/sim/simulation.hpp"
#include "thread_cpu_time.hpp"

namespace {

constexpr int kRecord = 1 + 2 * hexapod::kNumJoints;

void usage(FILE* to) {
  std::fprintf(to,
               "usage: hexapod-sim-replay --targets FILE [--config FILE] [--repeat N] [--states FILE] [--commands FILE]\n"
               "Replays a joint-target stream (25 doubles a tick: t, q[12], qd[12]) through the simulator as\n"
               "lock-step does, without LCM, and prints its real-time factor by wall clock as JSON.\n");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hexapod;
  using test_support::threadCpuS;
  using namespace hexapod::sim;
  std::string config_path = defaultConfigPath(), targets_path, states_path, commands_path;
  int repeat = 3;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (!std::strcmp(a, "--help") || !std::strcmp(a, "-h")) {
      usage(stdout);
      return 0;
    }
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(a, "--config") && has_value) {
      config_path = argv[++i];
    } else if (!std::strcmp(a, "--targets") && has_value) {
      targets_path = argv[++i];
    } else if (!std::strcmp(a, "--states") && has_value) {
      states_path = argv[++i];
    } else if (!std::strcmp(a, "--commands") && has_value) {
      commands_path = argv[++i];
    } else if (!std::strcmp(a, "--repeat") && has_value) {
      repeat = std::atoi(argv[++i]);
      if (repeat < 1) {
        std::fprintf(stderr, "hexapod-sim-replay: --repeat needs a count >= 1\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "hexapod-sim-replay: unknown or incomplete option '%s'\n", a);
      usage(stderr);
      return 2;
    }
  }
  if (targets_path.empty()) {
    std::fprintf(stderr, "hexapod-sim-replay: --targets FILE is required\n");
    usage(stderr);
    return 2;
  }
  std::vector<double> records;
  {
    FILE* f = std::fopen(targets_path.c_str(), "rb");
    if (!f) {
      std::fprintf(stderr, "hexapod-sim-replay: cannot open %s\n", targets_path.c_str());
      return 1;
    }
    double buf[kRecord];
    while (std::fread(buf, sizeof(double), kRecord, f) == static_cast<std::size_t>(kRecord)) {
      records.insert(records.end(), buf, buf + kRecord);
    }
    std::fclose(f);
  }
  const std::size_t ticks = records.size() / kRecord;
  if (ticks == 0) {
    std::fprintf(stderr, "hexapod-sim-replay: %s holds no target record\n", targets_path.c_str());
    return 1;
  }
  try {
    const Config config = loadConfig(config_path);
    const SimModel model = SimModel::fromConfig(config);
    std::vector<std::array<double, kNumJoints>> q(ticks), qd(ticks);
    for (std::size_t k = 0; k < ticks; ++k) {
      const double* r = &records[k * kRecord];
      const double expected = static_cast<double>(k) * model.control_period_s;
      if (std::abs(r[0] - expected) > 1e-6) {
        std::fprintf(stderr, "hexapod-sim-replay: record %zu has t = %.9f s, not the tick's %.9f s\n", k, r[0],
                     expected);
        return 1;
      }
      for (int j = 0; j < kNumJoints; ++j) {
        q[k][j] = r[1 + j];
        qd[k][j] = r[1 + kNumJoints + j];
      }
    }
    // The validation pass: the body after every tick.
    std::vector<double> body, commands;
    body.reserve(3 * ticks);
    if (!commands_path.empty()) commands.reserve(2 * kNumJoints * ticks * model.steps_per_control);
    SimState s{};
    double start_pos[3], end_pos[3];
    {
      Simulation sim(model);
      sim.snapshot(s);
      std::memcpy(start_pos, s.body_pos, sizeof start_pos);
      for (std::size_t k = 0; k < ticks; ++k) {
        sim.setTargets(q[k], qd[k]);
        for (int i = 0; i < model.steps_per_control; ++i) {  // advance(), one step at a time
          if (!commands_path.empty()) {
            std::array<double, kNumJoints> qc, qdc;
            sim.commanded(qc, qdc);
            commands.insert(commands.end(), qc.begin(), qc.end());
            commands.insert(commands.end(), qdc.begin(), qdc.end());
          }
          sim.step();
        }
        sim.snapshot(s);
        body.insert(body.end(), s.body_pos, s.body_pos + 3);
      }
      std::memcpy(end_pos, s.body_pos, sizeof end_pos);
    }
    for (const auto& [path, values] : {std::pair{&states_path, &body}, std::pair{&commands_path, &commands}}) {
      if (path->empty()) continue;
      FILE* f = std::fopen(path->c_str(), "wb");
      if (!f || std::fwrite(values->data(), sizeof(double), values->size(), f) != values->size()) {
        std::fprintf(stderr, "hexapod-sim-replay: cannot write %s\n", path->c_str());
        if (f) std::fclose(f);
        return 1;
      }
      std::fclose(f);
    }
    std::vector<double> wall(repeat), cpu(repeat);
    double ode_us = 0, ground_us = 0, steps = 0;
    bool same = true;
    for (int r = 0; r < repeat; ++r) {
      Simulation sim(model);
      const double c0 = threadCpuS();
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t k = 0; k < ticks; ++k) {
        sim.setTargets(q[k], qd[k]);
        sim.advance(model.steps_per_control);
      }
      const auto t1 = std::chrono::steady_clock::now();
      cpu[r] = threadCpuS() - c0;
      wall[r] = std::chrono::duration<double>(t1 - t0).count();
      sim.snapshot(s);
      same = same && std::memcmp(s.body_pos, end_pos, sizeof end_pos) == 0;
      const StepTiming& t = sim.timing();
      ode_us += t.ode_ns * 1e-3;
      ground_us += t.ground_ns * 1e-3;
      steps += static_cast<double>(t.steps);
    }
    const double sim_s = static_cast<double>(ticks) * model.control_period_s;
    std::printf("{\"dt_s\": %.9g, \"ticks\": %zu, \"steps_per_tick\": %d, \"sim_s\": %.9g, \"wall_s\": [", model.physics_dt_s,
                ticks, model.steps_per_control, sim_s);
    for (int r = 0; r < repeat; ++r) std::printf("%s%.9g", r ? ", " : "", wall[r]);
    std::printf("], \"cpu_s\": [");
    for (int r = 0; r < repeat; ++r) std::printf("%s%.9g", r ? ", " : "", cpu[r]);
    std::printf("], \"rtf_wall\": [");
    for (int r = 0; r < repeat; ++r) std::printf("%s%.6g", r ? ", " : "", sim_s / wall[r]);
    std::printf("], \"rtf_cpu\": [");
    for (int r = 0; r < repeat; ++r) std::printf("%s%.6g", r ? ", " : "", sim_s / cpu[r]);
    std::printf("], \"start_body_pos\": [%.17g, %.17g, %.17g], \"end_body_pos\": [%.17g, %.17g, %.17g], "
                "\"repeats_identical\": %s, \"ode_us_per_step\": %.4g, \"ground_us_per_step\": %.4g}\n",
                start_pos[0], start_pos[1], start_pos[2], end_pos[0], end_pos[1], end_pos[2], same ? "true" : "false",
                ode_us / steps, ground_us / steps);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-sim-replay: %s\n", e.what());
    return 1;
  }
  return 0;
}
