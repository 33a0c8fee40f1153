// The controller process's loop body as the process runs it: the controller
// step, encoding, and "publishing" to a NullSink (the bytes are dropped: no
// LCM, no socket), plus decoding and checking the state in lock-step. Reports
// the allocations per tick next to the time, so the benchmark shows the loop
// allocates nothing. The third row is the real-time tick during gait
// transitions: every timed tick blends two gaits.
#include <benchmark/benchmark.h>

#include <hexapod/gait_command_t.hpp>

#include <vector>

#include "allocation_counter.hpp"
#include "controller_node.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace hexapod {
namespace {

class NullSink : public MessageSink {
 public:
  void publish(const char*, const uint8_t* data, int size) override { benchmark::DoNotOptimize(data[size - 1]); }
};

const Config& config() {
  static const Config c = loadConfig(defaultConfigPath());
  return c;
}

void BM_ControlLoop_RealtimeTick(benchmark::State& state) {
  const motion::GaitLibrary library = motion::GaitLibrary::train(config());
  NullSink sink;
  ControllerOptions options;
  ControllerNode node(config(), library, sink, options);
  for (int k = 0; k < 500; ++k) node.tick();
  test::armAllocationCounter();
  for (auto _ : state) node.tick();
  const long allocations = test::disarmAllocationCounter();
  state.counters["allocs_per_tick"] = static_cast<double>(allocations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ControlLoop_RealtimeTick);

void BM_ControlLoop_LockstepState(benchmark::State& state) {
  const motion::GaitLibrary library = motion::GaitLibrary::train(config());
  NullSink sink;
  ControllerOptions options;
  options.lockstep = true;
  ControllerNode node(config(), library, sink, options);
  robot_state_t msg{};
  msg.body_quat[0] = 1;
  std::vector<uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  const double dt = 1.0 / config().controller.rate_hz;
  int64_t k = 0;
  auto feed = [&] {
    msg.seq = k;
    msg.t = static_cast<double>(k) * dt;
    ++k;
    msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    node.onState(bytes.data(), static_cast<uint32_t>(bytes.size()));
  };
  for (int i = 0; i < 500; ++i) feed();
  test::armAllocationCounter();
  for (auto _ : state) feed();
  const long allocations = test::disarmAllocationCounter();
  state.counters["allocs_per_tick"] = static_cast<double>(allocations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ControlLoop_LockstepState);

// The real-time tick while the gait changes: a gait command (10 s blend, so
// that it never finishes) every 100 ticks, alternating tripod, wave and
// ripple, as HEXAPOD_GAIT_COMMAND bytes through onGaitCommand. The command's
// decoding and its log line are outside the timed part (PauseTiming); every
// timed tick is a transition tick.
void BM_ControlLoop_RealtimeTickDuringTransition(benchmark::State& state) {
  const motion::GaitLibrary library = motion::GaitLibrary::train(config());
  NullSink sink;
  ControllerOptions options;
  ControllerNode node(config(), library, sink, options);
  for (int k = 0; k < 500; ++k) node.tick();
  const char* gaits[] = {"wave", "ripple", "tripod"};
  std::vector<std::vector<uint8_t>> commands;
  for (const char* g : gaits) {
    gait_command_t c{};
    c.gait = g;
    c.period = 0;
    c.transition_s = 10.0;
    std::vector<uint8_t> bytes(static_cast<std::size_t>(c.getEncodedSize()));
    c.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    commands.push_back(std::move(bytes));
  }
  const double dt = 1.0 / config().controller.rate_hz;
  long ticks = 0;
  auto command = [&] {
    const auto& bytes = commands[static_cast<std::size_t>(ticks / 100) % commands.size()];
    node.onGaitCommand(bytes.data(), static_cast<uint32_t>(bytes.size()), static_cast<double>(ticks) * dt);
  };
  command();
  long allocations = 0;  // of the ticks only: decoding the command's string allocates, outside the loop
  test::armAllocationCounter();
  for (auto _ : state) {
    if (++ticks % 100 == 0) {
      state.PauseTiming();
      allocations += test::disarmAllocationCounter();
      command();
      test::armAllocationCounter();
      state.ResumeTiming();
    }
    node.tick();
  }
  allocations += test::disarmAllocationCounter();
  state.counters["allocs_per_tick"] = static_cast<double>(allocations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ControlLoop_RealtimeTickDuringTransition);

}  // namespace
}  // namespace hexapod

BENCHMARK_MAIN();
