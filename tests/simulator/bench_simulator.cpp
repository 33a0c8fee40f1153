// Simulator speed, headless, at the configured 1 ms step: physics steps per
// second, the real-time factor, and where a step's time goes (ODE against the
// ground-force integration). Run: build/<preset>/bin/bench_simulator
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>

#include "hexapod/sim/simulation.hpp"

namespace hexapod::sim {
namespace {

const SimModel& model(const std::string& ground) {
  static std::map<std::string, SimModel> models;
  auto it = models.find(ground);
  if (it == models.end()) {
    Config c = loadConfig(defaultConfigPath());
    c.ground.model = ground;
    it = models.emplace(ground, SimModel::fromConfig(c)).first;
  }
  return it->second;
}

// Open-loop hip swing in two anti-phase groups (tripod-like), knees fixed.
void swingTargets(const SimModel& m, double t, std::array<double, kNumJoints>& q,
                  std::array<double, kNumJoints>& qd) {
  q = m.stand_q;
  qd.fill(0.0);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double ph = 2 * M_PI * t + ((leg == 0 || leg == 2 || leg == 4) ? 0.0 : M_PI);
    q[hipIndex(leg)] += 0.15 * std::sin(ph);
    qd[hipIndex(leg)] = 0.15 * 2 * M_PI * std::cos(ph);
  }
}

void runSteps(benchmark::State& state, const std::string& ground, bool walk) {
  const SimModel& m = model(ground);
  Simulation sim(m);
  sim.advance(500);  // settle first
  const StepTiming before = sim.timing();
  std::array<double, kNumJoints> q, qd;
  int64_t steps = 0;
  for (auto _ : state) {
    if (sim.steps() % m.steps_per_control == 0) {
      if (walk) {
        swingTargets(m, sim.time(), q, qd);
        sim.setTargets(q, qd);
      }
    }
    sim.step();
    ++steps;
  }
  const StepTiming& t = sim.timing();
  const double n = static_cast<double>(t.steps - before.steps);
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["real_time_factor"] =
      benchmark::Counter(static_cast<double>(steps) * m.physics_dt_s, benchmark::Counter::kIsRate);
  state.counters["ode_us"] = (t.ode_ns - before.ode_ns) / n * 1e-3;
  state.counters["ground_us"] = (t.ground_ns - before.ground_ns) / n * 1e-3;
  state.counters["control_us"] = (t.control_ns - before.control_ns) / n * 1e-3;
  const double total = (t.ode_ns - before.ode_ns) + (t.ground_ns - before.ground_ns) + (t.control_ns - before.control_ns);
  state.counters["ground_share"] = (t.ground_ns - before.ground_ns) / total;
  state.counters["ode_share"] = (t.ode_ns - before.ode_ns) / total;
}

void BM_PhysicsStep_Standing_Cvode(benchmark::State& s) { runSteps(s, "cvode", false); }
void BM_PhysicsStep_Swinging_Cvode(benchmark::State& s) { runSteps(s, "cvode", true); }
void BM_PhysicsStep_Standing_OdeSoftContact(benchmark::State& s) { runSteps(s, "ode_soft_contact", false); }
BENCHMARK(BM_PhysicsStep_Standing_Cvode)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_PhysicsStep_Swinging_Cvode)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_PhysicsStep_Standing_OdeSoftContact)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

// The ground-force unit alone: one foot dropped and resting, one step per iteration.
void BM_GroundForce_OneFoot(benchmark::State& state) {
  const SimModel& m = model("cvode");
  GroundForceIntegrator integ(m.config.ground, 1);
  GroundProblem p;
  p.num_feet = 1;
  for (int a = 0; a < 3; ++a) p.A(a, a) = 0.75;
  p.accel_ext[2] = -9.81;
  p.feet[0].p[2] = -0.003;
  std::array<FootContact, kMaxFeet> c{};
  c[0].anchored = true;
  GroundResult r;
  for (auto _ : state) {
    integ.integrate(p, m.physics_dt_s, c, r);
    benchmark::DoNotOptimize(r.mean_force[2]);
  }
}
BENCHMARK(BM_GroundForce_OneFoot)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace hexapod::sim

BENCHMARK_MAIN();
