// The controller process's loop body as the process runs it: the controller
// step, encoding, and publishing (to a sink that drops the bytes), plus
// decoding and checking the state in lock-step. Reports the allocations per
// tick next to the time, so the benchmark shows the loop allocates nothing.
#include <benchmark/benchmark.h>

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

}  // namespace
}  // namespace hexapod

BENCHMARK_MAIN();
