// The coupled central pattern generator (thesis section 3.3 and 4.3): one
// phase oscillator per leg, shared by its hip and knee DMPs,
//   phidot_i = 1/tau - k sum_j c_ij sin(phi'_i - phi'_j),  phi' = phi + alpha   Eq 4.9-4.10
// with the coupling matrix of Eq 4.8 (legs on one side in phase, the two sides
// in anti-phase) and the gait offsets alpha of Table 4.1.
//
// At equilibrium phi_i = theta - alpha_i on the left and theta + pi - alpha_i on
// the right. With Table 4.1's alphas a larger alpha means a later phase, so the
// fore leg leads the middle leg, which leads the hind leg: the wave runs from
// front to back (tested in motion_cpg_test).
#pragma once

#include <array>

#include "hexapod/config.hpp"

namespace hexapod::motion {

using LegArray = std::array<double, kNumLegs>;
using CouplingMatrix = std::array<LegArray, kNumLegs>;

// Eq 4.8 (0-based legs: 0..2 left fore/middle/hind, 3..5 right).
const CouplingMatrix& couplingMatrix();

inline bool isLeftLeg(int leg) { return leg < 3; }

// Table 4.1. Stand has none of its own: throws std::invalid_argument.
LegArray gaitPhaseOffsets(Gait gait);

// The gait for five legs when `failed_leg` (0-based) is out of service
// (issue 15, item 4): the wave's order of touchdowns (right fore to hind, then
// left fore to hind, Table 4.1) with the failed leg taken out and the other
// five spaced evenly, 2 pi / 5 apart, as the fault-tolerant wave gaits of
// Yang & Kim (1998) and Chu & Pang (2002) space the legs left. With the wave's
// duty factor 5/6 one leg swings at a time, four or five in stance. The
// failed leg's own oscillator sits halfway between its neighbours (its
// targets drive no joint). Throws std::invalid_argument for a leg outside 0-5.
LegArray fiveLegPhaseOffsets(int failed_leg);

// The phases on the gait's limit cycle with phi_0 = theta (leg 0 touching down at theta = 0).
LegArray equilibriumPhases(const LegArray& alpha, double theta = 0.0);

// Largest |error| over the legs of the lag phi_0 - phi_i against the
// equilibrium lag, in radians.
double maxLagError(const LegArray& phase, const LegArray& alpha);

struct CpgParams {
  double coupling_k = 2.0;  // Eq 4.10, 1/s
  CouplingMatrix coupling = couplingMatrix();
};

struct CpgState {
  LegArray phase{};  // wrapped to [0, 2 pi)
};

// One explicit Euler step of Eq 4.10 over dt; phase_rate receives phidot (rad/s).
void stepCpg(const CpgParams& params, const LegArray& alpha, double tau, double dt, CpgState& state,
             LegArray& phase_rate);
// The same with a feedback term added to each phidot_i (rad/s): the sensory
// feedback of sensory_feedback.hpp. Open loop calls the overload above, so the
// thesis's CPG is the same bit for bit.
void stepCpg(const CpgParams& params, const LegArray& alpha, double tau, double dt, CpgState& state,
             LegArray& phase_rate, const LegArray& feedback_rate);

}  // namespace hexapod::motion
