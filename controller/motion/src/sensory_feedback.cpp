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

bool nearTouchdown(double phase, double duty_factor) {
  return std::abs(wrappedDifference(phase, 0.0)) <= kPi * (1.0 - duty_factor);
}

double resetPhaseAtTouchdown(double phase, double gain, double duty_factor) {
  if (!nearTouchdown(phase, duty_factor)) return phase;
  // Signed distance to touchdown (0): negative in late swing (early contact),
  // positive in early stance (late contact).
  return wrapPhase(phase - gain * wrappedDifference(phase, 0.0));
}

namespace {

// The quintic smoothstep on [0, 1] and its derivative.
double smoothstep5(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double smoothstep5Slope(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }

}  // namespace

bool surfaceMeasurable(double phase, double duty_factor) {
  const double psi = stanceSwingPhase(phase, duty_factor);
  return psi < 0.5 * kPi || psi >= 1.5 * kPi;
}

double surfaceOffsetWeight(double phase, double duty_factor, double release_rad) {
  const double p = wrapPhase(phase);
  const double lift = kTwoPi * duty_factor;
  const double ease_in = 0.5 * (kTwoPi - lift);  // the first half of the swing
  if (p < release_rad) return 1.0 - smoothstep5(p / release_rad);  // after touchdown: eases off
  if (p < lift) return 0.0;                                          // stance, lift-off: the trained path
  if (p < lift + ease_in) return smoothstep5((p - lift) / ease_in);  // early swing: eases in
  return 1.0;                                                        // late swing, touchdown
}

double surfaceOffsetWeightSlope(double phase, double duty_factor, double release_rad) {
  const double p = wrapPhase(phase);
  const double lift = kTwoPi * duty_factor;
  const double ease_in = 0.5 * (kTwoPi - lift);
  if (p < release_rad) return -smoothstep5Slope(p / release_rad) / release_rad;
  if (p < lift) return 0.0;
  if (p < lift + ease_in) return smoothstep5Slope((p - lift) / ease_in) / ease_in;
  return 0.0;
}

bool stancePressWindow(double phase, double duty_factor, double release_stance_fraction) {
  const double p = wrapPhase(phase);
  return p < kTwoPi * duty_factor * (1.0 - release_stance_fraction);
}

double stancePressStep(double press_m, double normalised_load, bool pressing, double below_load_fraction,
                       double speed_m_per_s, double cap_m, double dt_s) {
  const double deficit = pressing ? std::max(0.0, below_load_fraction - normalised_load) : 0.0;
  // Integral, not proportional: the ground's damper turns any fast move of the
  // foot into a load spike, so the press may only creep (header).
  const double rate = deficit > 0.0 ? -speed_m_per_s * deficit / below_load_fraction : speed_m_per_s;
  return std::clamp(press_m + rate * dt_s, -cap_m, 0.0);
}

SensoryFeedback::SensoryFeedback(const FeedbackParams& params, double robot_weight_n, const LegGeometry& leg,
                                 double ground_damper_n_s_per_m)
    : params_(params), weight_n_(robot_weight_n), leg_(leg), ground_damper_n_s_per_m_(ground_damper_n_s_per_m) {}

double SensoryFeedback::meanStanceLoad(double duty_factor) const {
  return weight_n_ / (kNumLegs * std::max(duty_factor, 1e-3));
}

double SensoryFeedback::stancePressSpeed(double duty_factor) const {
  if (ground_damper_n_s_per_m_ <= 0.0) return 0.0;
  return params_.surface_press_speed_damper_loads * meanStanceLoad(duty_factor) / ground_damper_n_s_per_m_;
}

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
    const double mean_stance_load = meanStanceLoad(duty_factor);
    for (int i = 0; i < kNumLegs; ++i) {
      const double n = std::clamp(sensed.normal_force_n[i] / mean_stance_load, 0.0, kMaxNormalisedLoad);
      extra_rate[i] = strength * tegotaeRate(params_.tegotae_sigma_rad_per_s, n, state.phase[i], duty_factor);
    }
  } else if (params_.law == FeedbackLaw::PhaseReset) {  // rising edges only: the first state sets the baseline
    for (int i = 0; i < kNumLegs; ++i) {
      if (memory.have_last && sensed.contact[i] && !memory.last_contact[i]) {
        state.phase[i] = resetPhaseAtTouchdown(state.phase[i], strength * params_.phase_reset_gain, duty_factor);
      }
    }
  } else {  // Surface: a touchdown's foot height in the hip frame is where this leg meets the ground
    for (int i = 0; i < kNumLegs; ++i) {
      if (strength > 0.0 && memory.have_last && sensed.contact[i] && !memory.last_contact[i] &&
          !memory.surface_measured[i] && surfaceMeasurable(state.phase[i], duty_factor)) {
        const double z = forwardKinematics(leg_, {sensed.q[hipIndex(i)], sensed.q[kneeIndex(i)]}).z;
        memory.surface_z_m[i] =
            memory.have_surface[i] ? memory.surface_z_m[i] + params_.surface_gain * (z - memory.surface_z_m[i]) : z;
        memory.have_surface[i] = true;
        memory.surface_measured[i] = true;
        memory.press_armed[i] = true;
      }
    }
  }
  memory.last_contact = sensed.contact;
  memory.have_last = true;
  return params_.law != FeedbackLaw::Surface;
}

}  // namespace hexapod::motion
