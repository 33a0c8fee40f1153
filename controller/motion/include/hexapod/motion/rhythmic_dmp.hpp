// Rhythmic DMP (thesis section 3.1): one transformation system per joint,
//   tau zdot = alpha_z (beta_z (g - y) - z) + a f(phase)     Eq 3.3 (g is Eq 3.3's y0)
//   tau ydot = z                                            Eq 3.4
// driven by a phase (the leg's CPG oscillator, Eq 3.5 / 4.10). Modulation
// inputs: tau (temporal scaling: the period is 2 pi tau), a (amplitude: the
// oscillation about g scales by a, exactly, because the system is linear) and
// g (the centre of oscillation: changing it shifts the whole trajectory).
//
// The model (gains, centre, learned forcing term) is immutable; the state is
// the plain struct DmpState.
#pragma once

#include <functional>
#include <memory>

#include "hexapod/motion/function_approximator.hpp"
#include "hexapod/motion/gait_demo.hpp"

namespace hexapod::motion {

struct DmpGains {
  double alpha_z = 25.0;  // Eq 3.3
  double beta_z = 6.25;   // Eq 3.3; alpha_z / 4 is critical damping
};

struct DmpState {
  double y = 0;  // position (rad)
  double z = 0;  // scaled velocity, z = tau ydot
};

// Semi-implicit Euler (section 4.3): z first, then y with the new z.
inline void stepTransformationSystem(const DmpGains& gains, double tau, double goal, double forcing, double dt,
                                     DmpState& state) {
  const double h = dt / tau;
  state.z += h * (gains.alpha_z * (gains.beta_z * (goal - state.y) - state.z) + forcing);  // Eq 3.3
  state.y += h * state.z;                                                                // Eq 3.4
}

inline double dmpVelocity(const DmpState& state, double tau) { return state.z / tau; }

// Eq 3.6 on periodic samples q_k spaced dt apart:
//   f_k = tau^2 qdd_k - alpha_z (beta_z (g - q_k) - tau qd_k)
// with qdd the central second difference and qd the backward difference
// (q_k - q_{k-1}) / dt. That pair is what the semi-implicit Euler step above
// holds in z / tau and in its update, so integrating the exact targets
// reproduces the samples exactly; any error left is the approximator's.
Eigen::VectorXd forcingTarget(const DmpGains& gains, double tau, double goal, double dt,
                              const Eigen::Ref<const Eigen::VectorXd>& q);

class RhythmicDmp {
 public:
  RhythmicDmp(DmpGains gains, double tau_demo, double goal, std::unique_ptr<FunctionApproximator> forcing);
  RhythmicDmp(const RhythmicDmp& other);
  RhythmicDmp& operator=(const RhythmicDmp& other);
  RhythmicDmp(RhythmicDmp&&) = default;
  RhythmicDmp& operator=(RhythmicDmp&&) = default;

  const DmpGains& gains() const { return gains_; }
  double tauDemo() const { return tau_demo_; }  // the tau the demonstration was recorded at
  double goal() const { return goal_; }         // g: the centre the forcing term was learned about
  const FunctionApproximator& forcingTerm() const { return *forcing_; }
  double forcing(double phase) const { return forcing_->predictRealTime(phase); }
  double forcingOnCircle(double cos_phase, double sin_phase) const {
    return forcing_->predictOnCircle(cos_phase, sin_phase);
  }

  // One tick with the modulation inputs; allocates nothing.
  void step(double phase, double tau, double amplitude, double goal, double dt, DmpState& state) const {
    stepTransformationSystem(gains_, tau, goal, amplitude * forcing(phase), dt, state);
  }

 private:
  DmpGains gains_;
  double tau_demo_;
  double goal_;
  std::unique_ptr<FunctionApproximator> forcing_;
};

struct ReproductionError {
  double rms_rad = 0;
  double max_abs_rad = 0;
};

// Integrates the DMP alone with tau phidot = 1 (Eq 3.5) from `start` at
// `start_phase` for `periods` cycles, and compares y after each tick, skipping
// the first `skip_periods`, with demonstrated(phase) at the same phase.
ReproductionError measureReproduction(const RhythmicDmp& dmp, const std::function<double(double)>& demonstrated,
                                      double tau, double dt, double start_phase, DmpState start, int periods,
                                      int skip_periods);

}  // namespace hexapod::motion
