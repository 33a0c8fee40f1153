// The ground reaction force of section 2.2 (Table 2.2), integrated stiffly.
//
// This unit knows nothing about ODE. It sees the feet as points with a
// mobility matrix A (foot acceleration per unit foot force, 3n x 3n, world
// axes) and integrates, over one physics step h,
//
//     p' = v,   v' = a_ext + A F(p, v),
//
// with SUNDIALS CVODES (BDF, the Newton matrix solved through its Schur
// complement, analytic Jacobian, the impulse as a quadrature), locating
// touchdown (z = 0 going down) and lift-off (z = cvode_atol_m going up) inside the step by
// CVODE's root finding. It returns the impulse-averaged force of each foot,
// (1/h) * integral of F dt, which the caller hands to the rigid-body engine as a
// constant force for the step. docs/simulator.md explains the split and its
// error.
//
// Force law per foot (world z up, anchor a set at touchdown):
//   normal      Fn = -ky z - by vz           (clamped at >= 0 by default)
//   tangential  Ft = -kx (p_xy - a) - bx v_xy (x and y; damper relative to the
//                                              still ground, not the touchdown velocity)
//   Coulomb     |Ft| <= mu max(Fn, 0) when mu > 0; a slipping foot is re-anchored
//               at the end of the step so that its spring alone sits on the cone.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "hexapod/config.hpp"

namespace hexapod::sim {

constexpr int kMaxFeet = kNumLegs;

// Per-foot contact state that lives from step to step (part of the state, not
// the model).
struct FootContact {
  bool anchored = false;   // between touchdown and lift-off
  double anchor[2] = {0, 0};  // m, touchdown point (x, y), world
  // The foot's height in the ground model minus the one the caller hands in:
  // a step starts the foot at problem.feet' height plus this. The simulator
  // sets it from GroundResult::height_offset_m after each step; 0 (a caller
  // that hands back the ground model's own end state) leaves the heights as
  // given. Cleared when a crossing is caught at a step's start. m.
  double height_offset_m = 0;
};

struct FootPointState {
  double p[3] = {0, 0, 0};  // m, world
  double v[3] = {0, 0, 0};  // m/s, world
};

// The force the ground exerts on one foot at (p, v), given its contact state.
// Pure; used by the integrator, by the explicit variant and by the tests.
void groundForce(const GroundParams& g, const FootContact& c, const double p[3], const double v[3],
                 double f[3]);

// Counters for the benchmark and the docs.
struct GroundStats {
  int64_t steps = 0;          // calls to integrate()
  int64_t cvode_calls = 0;    // steps that needed CVODE (some foot near or in contact)
  int64_t touchdowns = 0;     // located inside a step by root finding
  int64_t liftoffs = 0;
  int64_t late_touchdowns = 0;  // found below ground at a step's start, unanchored
  int64_t late_liftoffs = 0;    // found above ground at a step's start, anchored: released
  int64_t slips = 0;          // Coulomb re-anchorings
  int64_t cvode_failures = 0; // integration errors (the force then falls back to explicit)
  int64_t internal_steps = 0; // CVODE's own steps, summed (those before a root's restart too)
  int64_t rhs_evals = 0;      // right-hand side evaluations, summed
  int64_t lu_setups = 0;      // LU factorisations of the Newton matrix (its 3n x 3n Schur complement)
  int64_t reinits = 0;        // CVodeReInit calls (a step's start, a touchdown or lift-off)
  // The worst call of integrate(): what bounds one step's cost (the real-time
  // simulator must finish each step within its period). A call is a physics
  // step, or its trial or one of its substeps where Simulation::step retakes
  // it at a touchdown or lift-off (then the step costs its trial and its
  // substeps together).
  int64_t max_solver_calls_in_a_step = 0;  // CVode calls (one internal step each) in one call
  int64_t max_roots_in_a_step = 0;         // root returns (touchdowns and lift-offs) in one call
  int64_t call_limit_fallbacks = 0;        // steps that reached kMaxCvodeCallsPerStep (counted in cvode_failures too)
};

// What the integrator carries from one physics step to the next: each
// solver's first step size (the step CVODE had reached at the end of its last
// physics step; every step reinitialises CVODE otherwise, so its BDF history
// does not carry over) and the counters.
struct GroundIntegratorState {
  std::array<double, kMaxFeet + 1> first_step{};  // index = active feet; 0: CVODE estimates it
  GroundStats stats;
};

// The problem handed to integrate(): n feet, their states, their mobility.
struct GroundProblem {
  int num_feet = 0;
  std::array<FootPointState, kMaxFeet> feet{};
  // Row-major 3n x 3n (stride 3 * kMaxFeet): d(accel of foot i, axis a) / d(force
  // on foot j, axis b) at index (3i+a) * (3*kMaxFeet) + (3j+b).
  std::array<double, 9 * kMaxFeet * kMaxFeet> mobility{};
  // Free acceleration of each foot during the step (e.g. gravity for a lone
  // mass); the simulator passes zero (operator splitting, docs/simulator.md).
  std::array<double, 3 * kMaxFeet> accel_ext{};

  double& A(int row, int col) { return mobility[row * 3 * kMaxFeet + col]; }
  double A(int row, int col) const { return mobility[row * 3 * kMaxFeet + col]; }
};

struct GroundResult {
  std::array<double, 3 * kMaxFeet> mean_force{};  // N, impulse-averaged over the step
  std::array<double, 3 * kMaxFeet> end_force{};   // N, at the end of the step
  std::array<FootPointState, kMaxFeet> end_state{};  // the sub-model's foot states at the step's end
  // The splitting's position error per foot, for a caller whose rigid-body
  // step moves each foot by h v_end (ODE's first-order update, with the end
  // velocity the two share): the end height minus (start height + h vz_end),
  // where the ground model integrates the velocity itself. At a landing ODE
  // would leave the foot up to h dv / 2 above the ground the model had it in,
  // and at a lift-off below. Set for an anchored foot and for one that lifted
  // off in the step, else 0; summed over a stance (it carries over in
  // FootContact::height_offset_m) it stays within h / 2 of the foot's change
  // of velocity. m.
  std::array<double, kMaxFeet> height_offset_m{};
};

// CVODE's vector arithmetic: the project's kernels (nvector_kernels.hpp, the
// default: measured faster, docs/simulator.md "Benchmark"), or the serial
// N_Vector's own, with or without its fused operations (for the benchmark).
enum class VectorKernels { Project, SundialsFused, Sundials };

// Stiff integrator. All CVODE memory is made in the constructor, one solver per
// possible number of active feet, so integrate() never allocates.
class GroundForceIntegrator {
 public:
  GroundForceIntegrator(const GroundParams& params, int num_feet, VectorKernels kernels = VectorKernels::Project);
  ~GroundForceIntegrator();
  GroundForceIntegrator(const GroundForceIntegrator&) = delete;
  GroundForceIntegrator& operator=(const GroundForceIntegrator&) = delete;

  // Advances the sub-model over h from `problem`, updating `contacts`
  // (touchdown, lift-off, re-anchoring) and filling `result`.
  void integrate(const GroundProblem& problem, double h, std::array<FootContact, kMaxFeet>& contacts,
                 GroundResult& result);

  const GroundStats& stats() const { return stats_; }
  const GroundParams& params() const { return params_; }
  // The state between two steps, and a restart from it (taken from this
  // integrator or another with the same parameters). Allocate nothing.
  void saveState(GroundIntegratorState& out) const;
  void restore(const GroundIntegratorState& state);

  struct Solver;  // one CVODE instance (implementation detail)
  struct Work;    // the problem as the CVODE callbacks see it

 private:
  // The steps of integrate(), in order.
  // Feet that ODE's step moved across the ground without the sub-model's root
  // finder seeing it: anchored (below) or released (above).
  void catchCrossingsOfTheRigidBodyStep(const GroundProblem& problem, int n,
                                        std::array<FootContact, kMaxFeet>& contacts);
  // The feet CVODE integrates: anchored, or able to reach the ground in the step.
  void selectActiveFeet(const GroundProblem& problem, double h, int n,
                        const std::array<FootContact, kMaxFeet>& contacts);
  // No force, every foot ballistic: what the inactive feet keep.
  void setBallisticResult(const GroundProblem& problem, double h, int n, GroundResult& result);
  // The active feet's mobility block, free acceleration and initial state.
  void loadActiveFeet(const GroundProblem& problem, std::array<FootContact, kMaxFeet>& contacts);
  // CVODE over [0, h], toggling contacts at roots. False if CVODE failed.
  bool integrateActiveFeet(Solver& sv, double h, std::array<FootContact, kMaxFeet>& contacts);
  bool restartSolver(Solver& sv, double t0, double t_stop, double first_step,
                     const std::array<FootContact, kMaxFeet>& contacts);
  bool toggleContactsAtRoots(Solver& sv, std::array<FootContact, kMaxFeet>& contacts);
  void addSolverStats(Solver& sv);
  // The impulse-averaged force and the end state of the active feet.
  bool storeImpulseAndEndState(Solver& sv, double h, GroundResult& result);
  // Coulomb re-anchoring of slipping feet, and each active foot's end force.
  void reanchorSlipsAndSetEndForces(std::array<FootContact, kMaxFeet>& contacts, GroundResult& result);
  // result.height_offset_m (0 where the ground model did not integrate the
  // foot, or failed).
  void setHeightOffsets(const GroundProblem& problem, double h, int n, bool integrated,
                        const std::array<FootContact, kMaxFeet>& contacts, GroundResult& result) const;

  GroundParams params_;
  int num_feet_;
  GroundStats stats_;
  std::unique_ptr<Work> work_;
  std::array<std::unique_ptr<Solver>, kMaxFeet + 1> solvers_;  // index = active feet
  void* sundials_context_ = nullptr;
};

// The explicit alternative: the force at the step's start, held over the step.
// Unstable at Table 2.2's gains and a 1 ms step (the test shows it).
void explicitGroundForce(const GroundParams& params, const GroundProblem& problem,
                         std::array<FootContact, kMaxFeet>& contacts, GroundResult& result);

}  // namespace hexapod::sim
