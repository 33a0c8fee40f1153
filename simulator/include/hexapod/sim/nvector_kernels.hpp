// Vector kernels for the ground-force integrator's short CVODE vectors.
//
// CVODE does all its vector arithmetic through the N_Vector's table of
// operations. The serial N_Vector's own kernels, as Debian builds them, are
// out-of-line scalar loops; at the integrator's lengths (6 per active foot, up
// to 36) they were over half of CVODE's instructions per physics step
// (callgrind: N_VLinearSum 9 %, N_VWrmsNorm 6 %, N_VScale 3 % of the whole
// simulator step, CVODE 36 %). These are the same operations, compiled with
// this project's flags (no contraction: -ffp-contract=off), in the serial
// kernels' order of operations: a lock-step run gives the same states bit for
// bit with either.
//
// Kept because they win against SUNDIALS's own with its fused operations on
// (N_VEnableFusedOps_Serial), measured 2026-12-15 on the Intel Xeon (AVX-512,
// 2 cores shared with other engineers' builds, load 4-6), walking tripod at
// the shipped 5 ms, bench_simulator pinned to one core, 3 rounds x 3
// repetitions, median CPU time per physics step: these kernels 32.1 us,
// SUNDIALS fused 45.7 us, SUNDIALS without fused operations 42.7 us (wall:
// 39.4, 49.1, 45.1 us); a second run of 5 rounds: 38.3, 57.0, 58.5 us.
// BM_TripodStep_Sundials*VectorKernels in bench_simulator repeat it.
#pragma once

#include <sundials/sundials_nvector.h>

namespace hexapod::sim {

// Replaces the hot operations of a serial N_Vector `v`. Vectors cloned from it
// afterwards (CVODE clones all its work vectors from the ones it is given)
// inherit them.
void useProjectVectorKernels(N_Vector v);

}  // namespace hexapod::sim
