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

#include <cmath>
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

// ---- Sub-steps (docs/motion.md, "Sub-steps per tick") ---------------------------
// One step of phase length h = dt / tau maps (y - g, z) of Eq 3.3-3.4 by
//   M = [[1 - a b h^2, h (1 - a h)], [-a b h, 1 - a h]],  det M = 1 - a h,  tr M = 2 - a h - a b h^2
// (a = alpha_z, b = beta_z). By Jury's test it is stable iff 1 + tr + det > 0, i.e.
// 4 - 2 a h - a b h^2 > 0 (1 - tr + det = a b h^2 > 0 and det < 1 always hold; |det| < 1
// follows), so h < h_stab = (sqrt(a^2 + 4 a b) - a) / (a b): 0.0663 at a = 25, b = 6.25,
// a period of 0.948 s at 100 Hz. At h_stab an eigenvalue is -1, so a forcing that
// alternates from step to step (the highest frequency a sampled f(phase) carries) meets
// |L_h(pi / h)| = 4 / h^2 - 2 a / h - a b -> 0 and is amplified without bound, against a
// largest gain 1 / (a b) of the continuous, critically damped DMP (at frequency 0).
//
// The training's step must keep that gain within kMaxNyquistGain times 1 / (a b):
//   4 - 2 a h - a b (1 + 1 / G) h^2 >= 0,  h <= h_G = (sqrt(a^2 + 4 a b') - a) / (a b'),  b' = b (1 + 1 / G);
// h_G = 0.064 (a h = 1.6) at the defaults with G = 4: one sub-step down to a 0.982 s
// period. The shipped 1 s period has G = 2.55 and spectral radius 0.855.
constexpr double kMaxNyquistGain = 4.0;
double stableStepLimit(const DmpGains& gains);   // h_stab, rad of phase
double maxTrainingStep(const DmpGains& gains);   // h_G, rad of phase

// Steps per demonstration sample the training matches its targets to (Eq 3.6 below):
// the fewest that keep each within h_G. 1 for h_sample = 2 pi dt / period <= h_G.
int trainingSubsteps(const DmpGains& gains, double h_sample);

// The phase step the forcing term of a DMP trained at tau_demo was matched to: the
// demonstration's sample spacing 2 pi / N (N = round(2 pi tau_demo / dt) samples per
// cycle, as sampleDemonstration takes them) over trainingSubsteps.
double trainedStep(const DmpGains& gains, double tau_demo, double dt);

// Steps per control tick of dt at tau: n = ceil((dt / tau) / h_trained), so every step
// is at most the trained step (never coarser than the one the forcing term was matched
// to, so stable), and, when the tick is longer, more than half of it. The reproduction
// error of a step h against the trained h_t is, to first order, (h_t - h) / h_t times
// that of the continuous limit (docs/motion.md), so a faster period errs at most as
// twice the trained one does, never more than that limit. 1 at the trained period; the
// 1e-9 keeps a tau that equals tau_demo up to rounding at 1. kMaxSubsteps only keeps a
// nonsensical tau (callers check the period) from overflowing the count.
constexpr int kMaxSubsteps = 1000;
inline int substepsPerTick(double dt, double tau, double trained_step) {
  const double ratio = dt / (tau * trained_step);
  if (!(ratio > 1.0 + 1e-9)) return 1;
  return ratio >= kMaxSubsteps ? kMaxSubsteps : static_cast<int>(std::ceil(ratio - 1e-9));
}

inline double dmpVelocity(const DmpState& state, double tau) { return state.z / tau; }

// Eq 3.6 on periodic samples q_k spaced dt apart:
//   f_k = tau^2 qdd_k - alpha_z (beta_z (g - q_k) - tau qd_k)
// with qdd the central second difference and qd the backward difference
// (q_k - q_{k-1}) / dt. That pair is what the semi-implicit Euler step above
// holds in z / tau and in its update, so integrating the exact targets
// reproduces the samples exactly; any error left is the approximator's.
// When one sample spacing is more than the training step allows
// (trainingSubsteps n > 1, a period under 0.982 s at the defaults), the
// differences are those of n steps per sample, h = dt / (n tau), taken on the
// samples' trigonometric interpolant: integrating with n steps per sample then
// reproduces the samples up to their Nyquist component (even N; dmp_test.cpp).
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

  // One tick of dt with the modulation inputs, in substepsPerTick steps with the
  // phase advancing dt / (n tau) per step (Eq 3.5), so each samples the forcing
  // term at its own phase; allocates nothing.
  void step(double phase, double tau, double amplitude, double goal, double dt, DmpState& state) const {
    const int n = substepsPerTick(dt, tau, trainedStep(gains_, tau_demo_, dt));
    const double dt_sub = dt / n;
    for (int s = 0; s < n; ++s) {
      const double p = s == 0 ? phase : phase + s * (dt_sub / tau);
      stepTransformationSystem(gains_, tau, goal, amplitude * forcing(p), dt_sub, state);
    }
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
