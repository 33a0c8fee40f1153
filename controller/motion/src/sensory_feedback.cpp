#include "hexapod/motion/sensory_feedback.hpp"

#include <algorithm>
#include <cmath>

#include "hexapod/motion/gait_demo.hpp"

namespace hexapod::motion {

double stanceSwingPhase(double phase, double duty_factor) {
  const double p = wrapPhase(phase);
  const double lift = kTwoPi * duty_factor;
  if (p < lift) return kPi * p / lift;
  return kPi + kPi * (p - lift) / (kTwoPi - lift);
}

double tegotaeRate(double sigma_rad_per_s, double normalised_load, double phase, double duty_factor) {
  // Owaki et al. 2013, Eq 2.4 -sigma N cos(phi) with phi = psi + pi (header).
  return sigma_rad_per_s * normalised_load * std::cos(stanceSwingPhase(phase, duty_factor));
}

double resetPhaseAtTouchdown(double phase, double gain, double duty_factor) {
  // Signed distance to touchdown (0): negative in late swing (early contact),
  // positive in early stance (late contact).
  const double error = wrappedDifference(phase, 0.0);
  const double half_swing = kPi * (1.0 - duty_factor);
  if (std::abs(error) > half_swing) return phase;  // not near a touchdown of the path
  return wrapPhase(phase - gain * error);
}

SensoryFeedback::SensoryFeedback(const FeedbackParams& params, double robot_weight_n)
    : params_(params), weight_n_(robot_weight_n) {}

void SensoryFeedback::reset() { memory_ = FeedbackMemory{}; }

bool SensoryFeedback::apply(const SensedState& sensed, double duty_factor, double strength, CpgState& state,
                            LegArray& extra_rate) {
  return apply(sensed, duty_factor, strength, memory_, state, extra_rate);
}

bool SensoryFeedback::apply(const SensedState& sensed, double duty_factor, double strength, FeedbackMemory& memory,
                            CpgState& state, LegArray& extra_rate) const {
  if (params_.law == FeedbackLaw::OpenLoop || !sensed.valid) return false;
  extra_rate.fill(0.0);
  if (params_.law == FeedbackLaw::Tegotae) {
    const double mean_stance_load = weight_n_ / (kNumLegs * std::max(duty_factor, 1e-3));
    for (int i = 0; i < kNumLegs; ++i) {
      const double n = std::clamp(sensed.normal_force_n[i] / mean_stance_load, 0.0, kMaxNormalisedLoad);
      extra_rate[i] = strength * tegotaeRate(params_.tegotae_sigma_rad_per_s, n, state.phase[i], duty_factor);
    }
  } else {  // PhaseReset: on the rising edges only, so the first state sets the edges' baseline
    for (int i = 0; i < kNumLegs; ++i) {
      if (memory.have_last && sensed.contact[i] && !memory.last_contact[i]) {
        state.phase[i] = resetPhaseAtTouchdown(state.phase[i], strength * params_.phase_reset_gain, duty_factor);
      }
    }
  }
  memory.last_contact = sensed.contact;
  memory.have_last = true;
  return true;
}

}  // namespace hexapod::motion
