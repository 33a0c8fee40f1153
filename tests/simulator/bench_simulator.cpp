// Simulator speed, headless, at the configured physics step (walking tripod
// driven by the motion library's controller in-process, standing, an open-loop
// hip swing): physics steps per
// second, the real-time factor, and where a step's time goes (ODE against the
// ground-force integration). real_time_factor is per CPU second (Google
// Benchmark's rate), real_time_factor_wall per wall-clock second. Run:
// build/<preset>/bin/bench_simulator
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <map>
#include <utility>

#include "hexapod/sim/simulation.hpp"
#include "tripod_drive.hpp"

namespace hexapod::sim {
namespace {

const SimModel& model(const std::string& ground, VectorKernels kernels = VectorKernels::Project) {
  static std::map<std::pair<std::string, VectorKernels>, SimModel> models;
  auto it = models.find({ground, kernels});
  if (it == models.end()) {
    Config c = loadConfig(defaultConfigPath());
    c.ground.model = ground;
    SimModel m = SimModel::fromConfig(c);
    m.vector_kernels = kernels;
    it = models.emplace(std::make_pair(ground, kernels), m).first;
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

enum class Drive { Stand, Swing, Tripod };

void runSteps(benchmark::State& state, const std::string& ground, Drive drive,
              VectorKernels kernels = VectorKernels::Project) {
  const SimModel& m = model(ground, kernels);
  Simulation sim(m);
  std::unique_ptr<motion::LocomotionController> ctl;
  if (drive == Drive::Tripod) {
    ctl = std::make_unique<motion::LocomotionController>(m.config, tripodLibrary(m.config));
    ctl->reset();
  }
  motion::JointTargets targets;
  motion::CpgOutput cpg;
  std::array<double, kNumJoints> q, qd;
  auto control = [&]() {
    if (sim.steps() % m.steps_per_control != 0) return;
    if (drive == Drive::Swing) {
      swingTargets(m, sim.time(), q, qd);
      sim.setTargets(q, qd);
    } else if (drive == Drive::Tripod) {
      ctl->step(targets, cpg);  // the controller's own cost is not the simulator's, but it is tiny
      sim.setTargets(targets.q, targets.qd);
    }
  };
  // Settle first (the tripod: past its 1 s amplitude ramp-in).
  const int settle = static_cast<int>(std::lround((drive == Drive::Tripod ? 2.0 : 0.5) / m.physics_dt_s));
  for (int i = 0; i < settle; ++i) {
    control();
    sim.step();
  }
  const StepTiming before = sim.timing();
  const GroundStats gbefore = sim.groundStats();
  int64_t steps = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    control();
    sim.step();
    ++steps;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const StepTiming& t = sim.timing();
  const GroundStats& g = sim.groundStats();
  const double n = static_cast<double>(t.steps - before.steps);
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["real_time_factor"] =
      benchmark::Counter(static_cast<double>(steps) * m.physics_dt_s, benchmark::Counter::kIsRate);
  state.counters["real_time_factor_wall"] = wall > 0 ? static_cast<double>(steps) * m.physics_dt_s / wall : 0.0;
  state.counters["ode_us"] = (t.ode_ns - before.ode_ns) / n * 1e-3;
  state.counters["ground_us"] = (t.ground_ns - before.ground_ns) / n * 1e-3;
  state.counters["mobility_us"] = (t.mobility_ns - before.mobility_ns) / n * 1e-3;
  state.counters["cvode_us"] = ((t.ground_ns - before.ground_ns) - (t.mobility_ns - before.mobility_ns)) / n * 1e-3;
  state.counters["control_us"] = (t.control_ns - before.control_ns) / n * 1e-3;
  const double total = (t.ode_ns - before.ode_ns) + (t.ground_ns - before.ground_ns) + (t.control_ns - before.control_ns);
  state.counters["ground_share"] = (t.ground_ns - before.ground_ns) / total;
  state.counters["ode_share"] = (t.ode_ns - before.ode_ns) / total;
  state.counters["dt_ms"] = 1e3 * m.physics_dt_s;
  state.counters["cvode_steps_per_step"] = (g.internal_steps - gbefore.internal_steps) / n;
  state.counters["lu_per_step"] = (g.lu_setups - gbefore.lu_setups) / n;
  state.counters["reinit_per_step"] = (g.reinits - gbefore.reinits) / n;
}

void BM_PhysicsStep_WalkingTripod_Cvode(benchmark::State& s) { runSteps(s, "cvode", Drive::Tripod); }
void BM_PhysicsStep_Standing_Cvode(benchmark::State& s) { runSteps(s, "cvode", Drive::Stand); }
void BM_PhysicsStep_Swinging_Cvode(benchmark::State& s) { runSteps(s, "cvode", Drive::Swing); }
void BM_PhysicsStep_Standing_OdeSoftContact(benchmark::State& s) { runSteps(s, "ode_soft_contact", Drive::Stand); }
BENCHMARK(BM_PhysicsStep_WalkingTripod_Cvode)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_PhysicsStep_Standing_Cvode)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_PhysicsStep_Swinging_Cvode)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_PhysicsStep_Standing_OdeSoftContact)->Unit(benchmark::kMicrosecond)->MinTime(0.5);

// The walking tripod with SUNDIALS's own serial vector kernels instead of the
// project's (nvector_kernels.hpp), with its fused operations on and off: the
// comparison that keeps the project's kernels (docs/simulator.md, Benchmark).
void BM_TripodStep_SundialsFusedVectorKernels(benchmark::State& s) {
  runSteps(s, "cvode", Drive::Tripod, VectorKernels::SundialsFused);
}
void BM_TripodStep_SundialsVectorKernels(benchmark::State& s) {
  runSteps(s, "cvode", Drive::Tripod, VectorKernels::Sundials);
}
BENCHMARK(BM_TripodStep_SundialsFusedVectorKernels)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK(BM_TripodStep_SundialsVectorKernels)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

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
