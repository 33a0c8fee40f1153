#include "hexapod/motion/cpg.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hexapod/motion/gait_demo.hpp"

namespace hexapod::motion {

const CouplingMatrix& couplingMatrix() {
  static const CouplingMatrix c = [] {
    CouplingMatrix m{};
    for (int i = 0; i < kNumLegs; ++i) {
      for (int j = 0; j < kNumLegs; ++j) {
        m[i][j] = i == j ? 0.0 : (isLeftLeg(i) == isLeftLeg(j) ? 1.0 : -1.0);  // Eq 4.8
      }
    }
    return m;
  }();
  return c;
}

LegArray gaitPhaseOffsets(Gait gait) {
  switch (gait) {  // Table 4.1
    case Gait::Wave: return {0, kPi / 3, 2 * kPi / 3, 0, kPi / 3, 2 * kPi / 3};
    case Gait::Ripple: return {0, kPi / 2, kPi, 0, kPi / 2, kPi};
    case Gait::Tripod: return {0, kPi, 0, 0, kPi, 0};
    case Gait::Stand: break;
  }
  throw std::invalid_argument("gaitPhaseOffsets: Stand has no phase offsets");
}

LegArray fiveLegPhaseOffsets(int failed_leg) {
  if (failed_leg < 0 || failed_leg >= kNumLegs) {
    throw std::invalid_argument("fiveLegPhaseOffsets: leg " + std::to_string(failed_leg) + " is not 0 to 5");
  }
  // The wave's phases relative to leg 0, in touchdown order: each leg a sixth
  // of a cycle behind the one before.
  const LegArray wave = equilibriumPhases(gaitPhaseOffsets(Gait::Wave));
  std::array<int, kNumLegs> order{};
  for (int i = 0; i < kNumLegs; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&wave](int a, int b) { return wave[a] > wave[b]; });
  // Spaced 2 pi / 5 apart from the first working leg in that order, the same
  // way round; the failed leg halfway to the next.
  const int at = static_cast<int>(std::find(order.begin(), order.end(), failed_leg) - order.begin());
  LegArray phase{};
  int k = 0;
  for (int n = 1; n <= kNumLegs; ++n) {
    const int leg = order[(at + n) % kNumLegs];
    if (leg == failed_leg) continue;
    phase[leg] = -kTwoPi * k++ / 5.0;
  }
  phase[failed_leg] = kTwoPi / 10.0;  // halfway between the last working leg and the first
  // Eq 4.9 at the limit cycle: phi_i - phi_0 = alpha_0 - alpha_i (+ pi across
  // the sides), with alpha_0 = 0.
  LegArray alpha{};
  for (int i = 0; i < kNumLegs; ++i) {
    alpha[i] = wrapPhase(phase[0] - phase[i] + (isLeftLeg(i) ? 0.0 : kPi));
  }
  return alpha;
}

LegArray equilibriumPhases(const LegArray& alpha, double theta) {
  // phi'_i equal within a side and pi apart across (Eq 4.8 at its minimum),
  // with phi' = phi + alpha (Eq 4.9); measured relative to leg 0.
  LegArray phase{};
  for (int i = 0; i < kNumLegs; ++i) {
    phase[i] = wrapPhase(theta + alpha[0] - alpha[i] + (isLeftLeg(i) ? 0.0 : kPi));
  }
  return phase;
}

double maxLagError(const LegArray& phase, const LegArray& alpha) {
  const LegArray expected = equilibriumPhases(alpha, phase[0]);
  double worst = 0;
  for (int i = 1; i < kNumLegs; ++i) worst = std::max(worst, std::abs(wrappedDifference(phase[i], expected[i])));
  return worst;
}

namespace {

// Eq 4.10's right-hand side into phase_rate.
void cpgRate(const CpgParams& params, const LegArray& alpha, double tau, const CpgState& state,
             LegArray& phase_rate) {
  // sin(phi'_i - phi'_j) = s_i c_j - c_i s_j: six sin/cos pairs instead of 30 sines.
  LegArray s{}, c{};
  for (int i = 0; i < kNumLegs; ++i) {
    const double pseudo = state.phase[i] + alpha[i];  // Eq 4.9
    s[i] = std::sin(pseudo);
    c[i] = std::cos(pseudo);
  }
  for (int i = 0; i < kNumLegs; ++i) {
    double sum_c = 0, sum_s = 0;
    for (int j = 0; j < kNumLegs; ++j) {
      sum_c += params.coupling[i][j] * c[j];
      sum_s += params.coupling[i][j] * s[j];
    }
    phase_rate[i] = 1.0 / tau - params.coupling_k * (s[i] * sum_c - c[i] * sum_s);  // Eq 4.10
  }
}

}  // namespace

void stepCpg(const CpgParams& params, const LegArray& alpha, double tau, double dt, CpgState& state,
             LegArray& phase_rate) {
  cpgRate(params, alpha, tau, state, phase_rate);
  for (int i = 0; i < kNumLegs; ++i) state.phase[i] = wrapPhase(state.phase[i] + dt * phase_rate[i]);
}

void stepCpg(const CpgParams& params, const LegArray& alpha, double tau, double dt, CpgState& state,
             LegArray& phase_rate, const LegArray& feedback_rate) {
  cpgRate(params, alpha, tau, state, phase_rate);
  for (int i = 0; i < kNumLegs; ++i) {
    phase_rate[i] += feedback_rate[i];
    state.phase[i] = wrapPhase(state.phase[i] + dt * phase_rate[i]);
  }
}

}  // namespace hexapod::motion
